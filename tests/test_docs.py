"""The documentation site stays true to the code.

- ``mkdocs build --strict`` passes (no broken link, anchor or API reference);
- every tutorial's commands run and print what the page shows: a ```` ```console ````
  block right after a ``<!-- run -->`` line is executed command by command (``$ `` lines,
  ``\\`` continues a line) in a fresh directory holding a copy of ``examples/``, and every
  other line of the block must be a line of the command's output (``...`` stands for lines
  left out); a command must exit with 0 (a page that shows a failure says ``|| echo "exit code $?"``);
- the CLI and scenario-key references are generated from the parser and the key registry;
- ``uneven --version`` is the package's version from ``pyproject.toml``.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
TUTORIALS = sorted((DOCS / "tutorials").glob("*.md"))
#: tutorial pages that wait for their model (no command yet); each says so on the page
NOT_YET: set[str] = set()
RUN_MARK = "<!-- run -->"
RUN_BLOCK = re.compile(r"^<!-- run -->\n```console\n(.*?)^```$", re.S | re.M)
CONSOLE_BLOCK = re.compile(r"^```(console|bash|sh|shell)\n", re.M)
#: every page with commands to run: the tutorials, and any other page that marks a block
RUN_PAGES = sorted(p for p in DOCS.rglob("*.md") if RUN_MARK in p.read_text())


def parse_console(block: str) -> list[tuple[str, list[str]]]:
    """``[(command, expected output lines)]`` of a console block."""
    steps: list[tuple[str, list[str]]] = []
    lines = block.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            command = line[2:]
            while command.endswith("\\") and i + 1 < len(lines):
                i += 1
                command += "\n" + lines[i]
            steps.append((command, []))
        elif steps and line.strip() and line.strip() != "...":
            steps[-1][1].append(line.rstrip())
        elif not steps and line.strip():
            raise AssertionError(f"output before the first command: {line!r}")
        i += 1
    return steps


def run_blocks(page: Path) -> list[str]:
    return RUN_BLOCK.findall(page.read_text())


def environment() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["OMP_NUM_THREADS"] = "1"
    env["NO_MKDOCS_2_WARNING"] = "1"  # Material's banner about MkDocs 2 (not a build warning)
    env.pop("COLUMNS", None)
    return env


def test_console_blocks_are_parsed_with_their_output():
    block = "$ uneven run a \\\n  --out b\nline one\n...\n  line two\n$ true\n"
    assert parse_console(block) == [("uneven run a \\\n  --out b", ["line one", "  line two"]), ("true", [])]


def test_every_command_block_of_a_tutorial_is_run():
    assert {p.name for p in TUTORIALS} >= {"own-robot.md", "compare.md", "bound.md", "disturbances.md"} | NOT_YET
    assert set(TUTORIALS) - {DOCS / "tutorials" / n for n in NOT_YET} <= set(RUN_PAGES)
    for page in TUTORIALS:
        text = page.read_text()
        for match in CONSOLE_BLOCK.finditer(text):
            before = text[: match.start()].rstrip("\n").rsplit("\n", 1)[-1]
            assert before == RUN_MARK, f"{page.name}: a command block not marked {RUN_MARK} (it would not be tested)"
        if page.name in NOT_YET:
            assert not run_blocks(page)
        else:
            assert len(run_blocks(page)) >= 2, page.name


@pytest.mark.parametrize(
    "page",
    [
        # a tutorial runs several full commands (5-10 s of CPU each: imports, figures): slow, in the whole suite
        pytest.param(p, id=str(p.relative_to(DOCS)), marks=[pytest.mark.slow] if p.parent.name == "tutorials" else [])
        for p in RUN_PAGES
    ],
)
def test_page_commands_print_what_the_page_shows(page: Path, tmp_path: Path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    env = environment()
    for block in run_blocks(page):
        for command, expected in parse_console(block):
            done = subprocess.run(
                ["bash", "-c", command],
                cwd=tmp_path,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                timeout=300,
            )
            printed = [line.rstrip() for line in done.stdout.splitlines()]
            assert done.returncode == 0, f"{page.name}: `{command}` exited with {done.returncode}:\n{done.stdout}"
            for line in expected:
                assert line in printed, f"{page.name}: `{command}` did not print\n{line}\nit printed:\n{done.stdout}"


def _hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "scripts" / "docs_hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_key_reference_is_generated_from_uneven_keys():
    hooks = _hooks()
    printed = hooks.keys_output()
    page = hooks.keys_markdown()
    sections = [line for line in printed.splitlines() if line and not line.startswith(" ")]
    keys = [line.split()[0] for line in printed.splitlines() if line.startswith("  ")]
    assert len(sections) > 10 and len(keys) > 80
    for section in sections:
        assert f"## `{section}`" in page
    rows = re.findall(r"^\| `([^`]+)` \|", page, flags=re.M)
    assert rows == keys  # every key, in the order `uneven keys` prints them


def test_cli_reference_is_generated_from_the_parser():
    from uneven.cli import build_parser

    hooks = _hooks()
    page = hooks.cli_markdown()
    names = [name for name, _, _ in hooks._subcommands(build_parser())]
    assert {"run", "reproduce", "sweep", "compare", "bound", "keys", "import-urdf"} <= set(names)
    for name in names:
        assert f"## uneven {name}\n" in page
        assert f"usage: uneven {name}" in page
    assert "--overwrite" in page and "exit codes:" in page


@pytest.mark.slow
def test_mkdocs_build_strict(tmp_path: Path):
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        pytest.importorskip(module)
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        env=environment(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout
    site = tmp_path / "site"
    for page in ("reference/cli/index.html", "reference/keys/index.html", "reference/api/index.html"):
        assert (site / page).is_file(), page
    cli = (site / "reference/cli/index.html").read_text()
    assert "usage: uneven sweep" in cli
    api = (site / "reference/api/index.html").read_text()
    assert "overrides" in api  # uneven.run's docstring, read by mkdocstrings


def test_version_matches_pyproject_and_citation():
    import yaml

    import uneven

    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert re.fullmatch(r"\d+\.\d+\.\d+", version)  # the tag is v + this (docs/citing.md)
    assert uneven.__version__ == version
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["version"] == version
    done = subprocess.run(["uneven", "--version"], stdout=subprocess.PIPE, text=True, env=environment())
    assert done.returncode == 0
    assert done.stdout.strip() == f"uneven {version}"


def test_citation_names_the_software_and_the_paper():
    import yaml

    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    # the keys the Citation File Format 1.2.0 requires, for the file and for a reference
    assert citation["cff-version"] == "1.2.0"
    assert citation["type"] == "software" and citation["title"].startswith("uneven")
    assert citation["message"] and citation["authors"] and citation["license"] == "BSD-3-Clause"
    paper = citation["preferred-citation"]
    assert paper["type"] and "Balance Control of Humanoid Robot on Uneven Ground" in paper["title"]
    assert [a["family-names"] for a in paper["authors"]] == ["Tamegaya", "Kanamiya", "Sato"]
    # docs/method.md: the paper prints no venue or year; the file must not make them up
    method = (DOCS / "method.md").read_text()
    assert "does not print\nthe venue or the year" in method
    assert "year" not in paper and "conference" not in paper and "journal" not in paper


def test_docs_point_nowhere_outside_the_repository():
    for path in [*DOCS.rglob("*.md"), ROOT / "README.md", ROOT / "mkdocs.yml", ROOT / "CITATION.cff"]:
        text = path.read_text()
        assert ".." + "/shared" not in text and "NOTES" + ".md" not in text, path  # split: this file is checked too
