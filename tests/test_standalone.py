"""The repository stands on its own: no references outside it, a licence, a version, a changelog."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from importlib.metadata import version
from pathlib import Path

import pytest

import uneven
from uneven.cli import main

ROOT = Path(__file__).resolve().parents[1]

# Built from pieces so that this file does not match itself.
OUTSIDE = [
    re.compile(re.escape(".." + "/shared")),
    re.compile(r"\bNOTES" + r"\.md\b"),
    re.compile(re.escape("/wo" + "rk/")),
    re.compile(re.escape("shared" + "/paper")),
    re.compile(r"000_f6e2e59e" + r"9f1d8989"),
]


def tracked_files() -> list[Path]:
    """Files git tracks here; every file under the root when this is not a git checkout."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=30
        ).stdout.decode()
        files = [ROOT / name for name in out.split("\0") if name]
    except (OSError, subprocess.SubprocessError):
        files = []
    if not files:
        skip = {".git", "__pycache__", ".venv", "build", "dist"}
        files = [p for p in ROOT.rglob("*") if p.is_file() and not skip & set(p.relative_to(ROOT).parts)]
    return files


def outside_references(files: list[Path]) -> list[str]:
    """``path:line: text`` of every line that refers to a file outside the repository."""
    hits = []
    for path in files:
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue  # binary (figures) or deleted in the work tree
        for number, line in enumerate(text.splitlines(), 1):
            if any(p.search(line) for p in OUTSIDE):
                hits.append(f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}:{number}: {line.strip()}")
    return hits


def test_no_tracked_file_refers_outside_the_repository():
    files = tracked_files()
    assert any(p.name == "method.md" for p in files)
    assert outside_references(files) == []


def test_the_reference_check_finds_a_planted_reference(tmp_path):
    clean = tmp_path / "clean.md"
    clean.write_text("see docs/method.md\n")
    planted = tmp_path / "planted.py"
    notes, shared = "NOTES" + ".md", ".." + "/sha" + "red/pa" + "per"
    planted.write_text(f'"""Eq. 18 as corrected in {notes}."""\nx = "{shared}"\n')
    hits = outside_references([clean, planted])
    assert len(hits) == 2
    assert all("planted.py" in h for h in hits)


def test_license_matches_pyproject():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["license"]["text"] == "BSD-3-Clause"
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License")
    assert "Copyright (c)" in text and "the uneven authors" in text
    assert "Neither the name of the copyright holder" in text


def test_version_flag_prints_the_installed_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"uneven {version('uneven')}\n"


def test_versions_agree():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert version("uneven") == declared == uneven.__version__


def test_version_of_the_installed_command():
    out = subprocess.run([sys.executable, "-m", "uneven.cli", "--version"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"uneven {version('uneven')}"


def test_changelog_has_unreleased_and_the_current_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in text
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert f"## [{declared}]" in text


def test_method_doc_cites_the_paper_and_shows_the_printed_eq18_run():
    text = (ROOT / "docs" / "method.md").read_text()
    for needle in ("Tamegaya", "Kanamiya", "Sato", "Balance Control of Humanoid", "Japanese"):
        assert needle in text
    assert "uneven run jointed-toe --set controller.sign=paper" in text
    figure = re.search(r"!\[[^\]]*\]\((figures/eq18[^)]+)\)", text)
    assert figure and (ROOT / "docs" / figure.group(1)).is_file()
    script = (ROOT / "scripts" / "make-doc-figures.sh").read_text()
    assert Path(figure.group(1)).name in script
    for eq in range(1, 20):  # the paper's equations (1)-(19), each stated as "(N)" or "eq. N"
        assert re.search(rf"\({eq}[,)]|\beq\. {eq}\b", text, flags=re.I), f"eq. {eq} not stated"
