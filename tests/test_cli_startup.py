"""The command starts at once: importing it loads no numerical library (the wall time is a benchmark's job).

``benchmarks/bench_cli_startup.py`` measures ``uneven --version``, ``--help`` and ``keys``.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: libraries a subcommand imports when it runs, never the command itself
HEAVY = ("numpy", "scipy", "matplotlib", "pinocchio", "mujoco", "pyarrow", "ray", "crocoddyl", "qpsolvers", "proxsuite")


def loaded_after(code: str) -> set[str]:
    """Top-level packages in ``sys.modules`` after ``code`` in a fresh interpreter (lazy ones not yet used left out)."""
    probe = (
        "import json, sys\n"
        f"{code}\n"
        "def executed(m):  # type(): any attribute access would execute a lazy module\n"
        "    return type(m).__name__ != '_LazyModule'\n"
        "print(json.dumps(sorted({n.split('.')[0] for n, m in list(sys.modules.items()) if executed(m)})))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def test_importing_the_cli_loads_no_numerical_library():
    loaded = loaded_after("import uneven.cli")
    assert not loaded & set(HEAVY), f"import uneven.cli loads {sorted(loaded & set(HEAVY))}"


def test_building_the_parser_loads_no_numerical_library():
    loaded = loaded_after("import uneven.cli\nuneven.cli.build_parser()")
    assert not loaded & set(HEAVY), f"build_parser() loads {sorted(loaded & set(HEAVY))}"


@pytest.mark.parametrize("argv", [["--version"], ["--help"]])
def test_version_and_help_load_no_numerical_library(argv):
    loaded = loaded_after(f"from uneven.cli import main\ntry:\n    main({argv!r})\nexcept SystemExit:\n    pass")
    assert not loaded & set(HEAVY), f"uneven {' '.join(argv)} loads {sorted(loaded & set(HEAVY))}"


def test_keys_loads_only_numpy():
    loaded = loaded_after(
        "from uneven.cli import main\nimport contextlib, io\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n    main(['keys'])"
    )
    assert not loaded & (set(HEAVY) - {"numpy"}), f"uneven keys loads {sorted(loaded & (set(HEAVY) - {'numpy'}))}"


def test_the_probe_sees_a_heavy_import():
    assert "numpy" in loaded_after("import numpy")
    # a lazily imported module that was never used is not counted, one that was used is
    assert "pinocchio" not in loaded_after("from uneven.core.lazy import lazy_module\npin = lazy_module('pinocchio')")
    assert "pinocchio" in loaded_after(
        "from uneven.core.lazy import lazy_module\npin = lazy_module('pinocchio')\npin.Model"
    )


def test_the_version_is_the_one_in_pyproject():
    import tomllib
    from pathlib import Path

    from uneven.cli import main
    from uneven.core.version import VERSION

    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert VERSION == pyproject["project"]["version"]
    out = subprocess.run([sys.executable, "-m", "uneven.cli", "--version"], capture_output=True, text=True)
    assert out.stdout.strip() == f"uneven {VERSION}"
    assert callable(main)
