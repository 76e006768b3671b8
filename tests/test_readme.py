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


def test_layout_section_names_existing_paths():
    layout = README.split("## Layout", 1)[1]
    paths = re.findall(r"`((?:src/uneven|tests|benchmarks|scripts)[^`]*)`", layout)
    assert len(paths) > 10
    for path in paths:
        for part in path.split(", "):
            part = part.strip()
            if part.endswith("*.toml"):
                assert list((ROOT / Path(part).parent).glob("*.toml")), part
            elif "/" in part or part.endswith(".py"):
                base = (
                    ROOT / part
                    if part.startswith(("src", "tests", "benchmarks", "scripts"))
                    else ROOT / "src/uneven" / part
                )
                assert base.exists(), part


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
    layout = README.split("## Layout", 1)[1]
    named = set(re.findall(r"([\w-]+\.py|[\w-]+/)`?", layout))
    package = ROOT / "src" / "uneven"
    for path in sorted(package.iterdir()):
        if path.name.startswith("__") or path.suffix not in (".py", ""):
            continue
        label = path.name if path.suffix == ".py" else f"{path.name}/"
        assert label in named or f"{path.name}/*.toml" in layout, f"{label} is not in the README's layout section"
