"""The README's and the documentation's commands, example, figures and layout stay true to the code.

The README is short (set-up, one minute of use, features, citing, layout); the rest of what it
used to hold is in docs/ (the pages named below), and these tests read it there.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from test_layers import LAYERS  # the layers, bottom to top

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
DOCS = ROOT / "docs"
#: the pages that hold what the README used to: set-up and the paper; the Python API; outputs and exit codes
GETTING_STARTED = (DOCS / "getting-started.md").read_text()
PYTHON_API = (DOCS / "guide" / "python-api.md").read_text()
OUTPUTS = (DOCS / "guide" / "outputs.md").read_text()
MAX_README_LINES = 250


def code_blocks(text: str, lang: str = "") -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def figures_of(page: Path) -> list[Path]:
    """The images a Markdown page shows, resolved against the page's directory."""
    return [page.parent / link for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", page.read_text())]


def test_ci_runs_exactly_the_readme_test_command():
    test_command = "bash scripts/test.sh"
    assert f"```\n{test_command}\n```" in README
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if line and not line.startswith("#")]
    assert ci[-1] == test_command


def test_readme_is_short_and_has_the_two_set_up_commands():
    assert len(README.splitlines()) <= MAX_README_LINES
    assert "```\npython -m pip install . && uneven reproduce --out paper\n```" in README
    assert "```\nbash scripts/test.sh\n```" in README
    # the same two commands open the getting-started page
    assert "```\npython -m pip install . && uneven reproduce --out paper\n```" in GETTING_STARTED
    assert "```\nbash scripts/test.sh\n```" in GETTING_STARTED
    assert "mkdocs serve" in README


def test_readme_and_doc_figures_exist():
    pages = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
    figures = [fig for page in pages for fig in figures_of(page)]
    assert len(figures_of(ROOT / "README.md")) == 2  # one minute of use, one figure; the 3D viewer, its screenshot
    assert len(figures) >= 6
    for fig in figures:
        assert fig.is_file(), fig
    # every figure that make-doc-figures.sh makes is shown on some page
    shown = {fig.resolve() for fig in figures}
    for made in sorted((DOCS / "figures").iterdir()):
        assert made.resolve() in shown, f"{made.name} is shown on no page"
    assert "bash scripts/make-doc-figures.sh" in GETTING_STARTED
    script = (ROOT / "scripts" / "make-doc-figures.sh").read_text()
    for command in ("uneven reproduce", "uneven validate", "uneven sweep"):
        assert command in script


def test_readme_links_point_into_the_repository():
    for link in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README):
        if link.startswith(("http://", "https://")):
            continue
        assert (ROOT / link).exists(), link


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
    (example,) = code_blocks(PYTHON_API, "python")
    namespace: dict = {}
    exec(compile(example, "docs/guide/python-api.md example", "exec"), namespace)
    tr = namespace["tr"]
    assert tr.t[-1] == pytest.approx(3.0)
    assert namespace["result"].summary["recovered"] is True


@pytest.mark.slow
def test_reproduce_prints_the_table_shown_in_the_readme_and_the_docs(tmp_path, capsys):
    from uneven.cli import main

    assert main(["reproduce", "--out", str(tmp_path / "paper"), "--quiet"]) == 0
    printed = capsys.readouterr().out
    table = printed[printed.index("scenario          holds") :].replace(str(tmp_path / "paper"), "paper").strip()
    assert table in README
    assert table in GETTING_STARTED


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


def test_layout_section_names_each_package_with_its_layer():
    rows = re.findall(r"^\| (\d+) \| `uneven\.(\w+)` \|", README.split("## Layout", 1)[1], flags=re.M)
    assert [(int(n), name) for n, name in rows] == list(enumerate(LAYERS))
    package = ROOT / "src" / "uneven"
    on_disk = {p.name for p in package.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert on_disk == set(LAYERS), f"packages on disk {sorted(on_disk)}, in the README {list(LAYERS)}"
    # every dotted module the section names exists (e.g. the long modules and their reasons)
    layout = README.split("## Layout", 1)[1]
    for dotted in set(re.findall(r"\buneven(?:\.\w+)+", layout)):
        if dotted.split(".")[1] not in LAYERS:
            continue  # a name of the facade (uneven.run, uneven.plots, ...), not a module path
        path = package.joinpath(*dotted.split(".")[1:])
        if dotted.endswith("._engine"):
            continue  # the compiled extension, built by CMakeLists.txt
        assert path.with_suffix(".py").is_file() or (path / "__init__.py").is_file(), dotted
