"""scripts/fast_subset_modules.py: which modules a coverage table says were imported, and which ran code."""

from __future__ import annotations

import importlib.util
import sys
import textwrap
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "fast_subset_modules.py"
spec = importlib.util.spec_from_file_location("fast_subset_modules", SCRIPT)
fsm = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = fsm  # (its dataclass looks its module up)
spec.loader.exec_module(fsm)

MODULE = textwrap.dedent(
    '''\
    """A module."""
    import math


    def f(x):
        """Doc."""
        y = math.sqrt(x)
        return y


    class A:
        def g(self):
            return 1
    '''
)


def test_function_body_lines_are_the_statements_inside_functions_without_docstrings() -> None:
    assert fsm.function_body_lines(MODULE) == {7, 8, 13}
    assert fsm.is_empty('"""Only a docstring."""\n') and not fsm.is_empty(MODULE)


def test_imported_ran_code_empty_and_not_imported(tmp_path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text('"""The package."""\n')
    (pkg / "sub" / "__init__.py").write_text("X = 1\n")
    for name in ("ran", "defined", "never"):
        (pkg / f"{name}.py").write_text(MODULE)
    covered = {
        str(pkg / "sub" / "__init__.py"): {"executed_lines": [1], "missing_lines": []},
        str(pkg / "ran.py"): {"executed_lines": [1, 2, 5, 7, 8, 11, 12], "missing_lines": [13]},
        str(pkg / "defined.py"): {"executed_lines": [1, 2, 5, 11, 12], "missing_lines": [7, 8, 13]},
    }
    rows = {r.module: r for r in fsm.touches(pkg, covered)}
    assert set(rows) == {"pkg", "pkg.sub", "pkg.ran", "pkg.defined", "pkg.never"}
    assert rows["pkg"].empty and rows["pkg"].imported and rows["pkg"].ran_code  # nothing to run
    assert rows["pkg.sub"].imported and rows["pkg.sub"].ran_code  # no function body: imported is enough
    assert rows["pkg.ran"].imported and rows["pkg.ran"].ran_code and rows["pkg.ran"].body_executed == 2
    assert rows["pkg.defined"].imported and not rows["pkg.defined"].ran_code  # only its definitions ran
    assert not rows["pkg.never"].imported and not rows["pkg.never"].ran_code
    assert (rows["pkg.ran"].statements, rows["pkg.ran"].executed, rows["pkg.ran"].body_lines) == (8, 7, 3)
