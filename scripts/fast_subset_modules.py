"""Which modules of src/uneven the fast subset (``pytest -m "not slow"``) touches: every one must be.

Runs the fast subset under coverage (subprocesses included: the CLI tests start ``uneven`` in
children), then checks each ``.py`` file under ``src/uneven``:

- *imported*: some line of it ran (its top level at least);
- *ran code*: some line inside one of its function bodies ran, not only its definitions
  (modules with no function body, such as a package's ``__init__`` of re-exports, need only be imported).

Prints one line per module (executed/statement lines, the two checks) and exits 1 if a module is
not imported or ran no code, naming it. Usage (from the repository root, with the ``test`` extra)::

    python scripts/fast_subset_modules.py [extra pytest arguments, e.g. -n 2]
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the uneven that the tests import (src/uneven in an editable install, site-packages after `pip install .`)
PACKAGE = Path(importlib.util.find_spec("uneven").origin).parent


@dataclass(frozen=True)
class ModuleTouch:
    """What the fast subset ran of one module."""

    module: str  # dotted name, e.g. ``uneven.simulation.integrate``
    statements: int  # lines coverage counts as statements
    executed: int  # of which ran
    body_lines: int  # statement lines inside function bodies
    body_executed: int  # of which ran
    empty: bool  # nothing but a docstring: nothing to run

    @property
    def imported(self) -> bool:
        """Some line of the module ran (or it has none)."""
        return self.empty or self.executed > 0

    @property
    def ran_code(self) -> bool:
        """Some line inside a function body ran (or the module has no function body)."""
        return self.body_lines == 0 or self.body_executed > 0


def function_body_lines(source: str) -> set[int]:
    """Line numbers of the statements inside every function body (nested ones included)."""
    lines: set[int] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                body = body[1:]  # the docstring
            for stmt in body:
                lines.update(range(stmt.lineno, (stmt.end_lineno or stmt.lineno) + 1))
    return lines


def is_empty(source: str) -> bool:
    """Whether the module has no statement but its docstring."""
    body = ast.parse(source).body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    return not body


def module_name(path: Path, package: Path = PACKAGE) -> str:
    """The dotted name of the module at ``path`` inside ``package``."""
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def touches(package: Path, covered: dict[str, dict]) -> list[ModuleTouch]:
    """One ModuleTouch per ``.py`` file under ``package``, from coverage's JSON ``files`` table."""
    by_path = {str(Path(name).resolve()): info for name, info in covered.items()}
    out = []
    for path in sorted(package.rglob("*.py")):
        info = by_path.get(str(path.resolve()))
        executed = set(info["executed_lines"]) if info else set()
        statements = executed | (set(info["missing_lines"]) if info else set())
        source = path.read_text()
        body = function_body_lines(source)
        if info:
            body &= statements  # the lines coverage counts
        name = module_name(path, package)
        out.append(ModuleTouch(name, len(statements), len(executed), len(body), len(body & executed), is_empty(source)))
    return out


def run_fast_subset(work: Path, pytest_args: list[str]) -> dict[str, dict]:
    """Run ``pytest -m "not slow"`` under coverage in ``work``; coverage's JSON ``files`` table."""
    rc = work / "coveragerc"
    rc.write_text(f"[run]\nsource = {PACKAGE}\npatch = subprocess\nparallel = true\ndata_file = {work / '.coverage'}\n")
    env = {**os.environ, "COVERAGE_RCFILE": str(rc)}
    cmd = [sys.executable, "-m", "coverage", "run", "-m", "pytest", "-m", "not slow", "-q", "-p", "no:cacheprovider"]
    status = subprocess.run([*cmd, *pytest_args], cwd=ROOT, env=env).returncode
    if status not in (0, 1):  # 1: some test failed; the coverage of the others still counts
        raise SystemExit(f"fast_subset_modules: pytest exited with {status}")
    subprocess.run([sys.executable, "-m", "coverage", "combine", "-q"], cwd=work, env=env, check=True)
    report = work / "coverage.json"
    subprocess.run([sys.executable, "-m", "coverage", "json", "-q", "-o", str(report)], cwd=work, env=env, check=True)
    return json.loads(report.read_text())["files"]


def main(argv: list[str]) -> int:
    """Run the fast subset under coverage, print the table; 1 if a module is not touched."""
    with tempfile.TemporaryDirectory(prefix="uneven-fast-cov.") as tmp:
        covered = run_fast_subset(Path(tmp), argv)
    rows = touches(PACKAGE, covered)
    width = max(len(r.module) for r in rows)
    for r in rows:
        flags = "empty" if r.empty else ("imported" if r.imported else "NOT IMPORTED")
        flags += "" if r.ran_code else ", ran no code"
        print(f"{r.module:<{width}}  {r.executed:5d}/{r.statements:<5d}  {flags}")
    missing = [r.module for r in rows if not (r.imported and r.ran_code)]
    print(f"{len(rows)} modules, {len(rows) - len(missing)} touched by the fast subset", end="")
    print(f"; not touched: {', '.join(missing)}" if missing else "")
    return 1 if missing else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
