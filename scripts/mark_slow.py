"""Mark the suite's long tests ``@pytest.mark.slow`` from measured durations (the fast subset is the rest).

Reads pytest's ``--durations=0`` report (setup + call + teardown of each test, summed over its
parameters), and adds ``@pytest.mark.slow`` to every test function whose total is at least
``--threshold`` seconds and that is not marked yet. Run it on a full run's report, then check with
``scripts/fast_subset_modules.py`` that the fast subset still touches every module (unmark a short
test of a module it names). Usage::

    python -m pytest -n 2 --durations=0 -q > durations.txt
    python scripts/mark_slow.py durations.txt --threshold 0.5 [--dry-run]
"""

from __future__ import annotations

import argparse
import ast
import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINE = re.compile(r"^(\d+(?:\.\d+)?)s (call|setup|teardown)\s+(tests/[\w/]+\.py)::(\w+)")


def durations(report: Path) -> dict[tuple[str, str], float]:
    """Seconds per ``(file, test function)``, every phase and parameter summed."""
    total: dict[tuple[str, str], float] = defaultdict(float)
    for line in report.read_text().splitlines():
        m = LINE.match(line)
        if m:
            total[(m.group(3), m.group(4))] += float(m.group(1))
    return dict(total)


def mark(path: Path, names: set[str], dry_run: bool) -> list[str]:
    """Add the marker above each named top-level test function of ``path``; the names marked."""
    source = path.read_text()
    tree = ast.parse(source)
    lines = source.splitlines(keepends=True)
    done = []
    for node in sorted(tree.body, key=lambda n: -n.lineno):
        if not isinstance(node, ast.FunctionDef) or node.name not in names:
            continue
        if any("slow" in ast.unparse(d) for d in node.decorator_list):
            continue
        first = min([d.lineno for d in node.decorator_list] + [node.lineno]) - 1
        lines.insert(first, "@pytest.mark.slow\n")
        done.append(node.name)
    if done and not dry_run:
        path.write_text("".join(lines))
    return done


def main() -> None:
    """Mark the functions of the report at or above the threshold."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path, help="pytest --durations=0 output")
    parser.add_argument("--threshold", type=float, default=0.5, help="seconds per test function (all parameters)")
    parser.add_argument("--dry-run", action="store_true")
    args = parser.parse_args()
    by_file: dict[str, set[str]] = defaultdict(set)
    for (file, name), seconds in durations(args.report).items():
        if seconds >= args.threshold:
            by_file[file].add(name)
    for file, names in sorted(by_file.items()):
        done = mark(ROOT / file, names, args.dry_run)
        if done:
            print(f"{file}: {', '.join(sorted(done))}")


if __name__ == "__main__":
    main()
