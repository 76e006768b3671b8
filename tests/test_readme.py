"""The README's commands, example, figures and layout stay true to the code."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def code_blocks(lang: str = "") -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_ci_runs_exactly_the_readme_test_command():
    test_command = "bash scripts/test.sh"
    assert f"```\n{test_command}\n```" in README
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if line and not line.startswith("#")]
    assert ci[-1] == test_command


def test_readme_figures_exist():
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README)
    assert len(figures) >= 6
    for fig in figures:
        assert (ROOT / fig).is_file(), fig
    assert "bash scripts/make-doc-figures.sh" in README
    script = (ROOT / "scripts" / "make-doc-figures.sh").read_text()
    for command in ("uneven reproduce", "uneven validate", "uneven sweep"):
        assert command in script


def layout_rows() -> dict[str, str]:
    """The README layout table's rows by package: ``uneven.X`` -> the row's text."""
    layout = README.split("## Layout", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| \d+ \| `(uneven\.\w+)` \| (.*) \|$", layout, flags=re.M)
    return dict(rows)


def test_layout_section_names_existing_paths():
    rows = layout_rows()
    assert len(rows) >= 10
    for package, text in rows.items():
        root = ROOT / "src" / package.replace(".", "/")
        assert (root / "__init__.py").is_file(), package
        for name in re.findall(r"`([\w-]+\.py|[\w-]+/|\*\.toml|[\w-]+/\*\.toml)`", text):
            if name.endswith("*.toml"):
                assert list(root.rglob("*.toml")), f"{package}: no {name}"
            elif name.endswith("/"):
                assert any(p.is_dir() for p in root.rglob(name.rstrip("/"))), f"{package}: no {name}"
            else:
                assert list(root.rglob(name)), f"{package}: no {name}"
    other = README.split("## Layout", 1)[1]
    for path in re.findall(r"`((?:cpp|tests|benchmarks|scripts|examples|docs)/[^`]*)`", other):
        assert (ROOT / path).exists(), path


def test_python_api_example_runs():
    (example,) = code_blocks("python")
    namespace: dict = {}
    exec(compile(example, "README example", "exec"), namespace)
    tr = namespace["tr"]
    assert tr.t[-1] == pytest.approx(3.0)
    assert namespace["result"].summary["recovered"] is True


@pytest.mark.slow
def test_reproduce_prints_the_table_shown_in_the_readme(tmp_path, capsys):
    from uneven.cli import main

    assert main(["reproduce", "--out", str(tmp_path / "paper"), "--quiet"]) == 0
    printed = capsys.readouterr().out
    table = printed[printed.index("scenario          holds") :].replace(str(tmp_path / "paper"), "paper").strip()
    assert table in README


def test_layout_section_covers_every_module():
    rows = layout_rows()
    package = ROOT / "src" / "uneven"
    for path in sorted(package.rglob("*.py")):
        if path.name == "__init__.py" and path.parent != package:
            continue
        rel = path.relative_to(package)
        if len(rel.parts) == 1:
            assert rel.name == "__init__.py" or f"`{rel.name}`" in README.split("## Layout", 1)[1], (
                f"{rel}: a module outside the layer packages, not named in the layout section"
            )
            continue
        row = rows.get(f"uneven.{rel.parts[0]}")
        assert row is not None, f"uneven.{rel.parts[0]} has no row in the README's layout section"
        named = path.name if len(rel.parts) == 2 else f"{rel.parts[1]}/"
        assert f"`{named}`" in row or f"`{path.name}`" in row, f"{rel} is not in the README's layout section"
