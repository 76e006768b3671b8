"""Cheap checks of the package's entry points: the scenarios package's lazy names, the paper's claims, the
video marker (the fast subset's path through these modules; the full runs are in test_scenarios, test_animate)."""

from __future__ import annotations

from uneven.reports.video_files import MARKER, written_by_uneven


def test_the_scenarios_package_names_resolve_to_their_modules():
    """``uneven.scenarios.NAME`` is imported on first use from the module that defines it."""
    import importlib

    import uneven.scenarios as scenarios

    for name, module in scenarios._NAMES.items():
        assert getattr(scenarios, name) is getattr(importlib.import_module(f"uneven.scenarios.{module}"), name)


def test_every_claim_of_the_paper_holds_on_the_default_engine():
    """The claims `uneven reproduce` checks, measured on both paper scenarios (compiled where built)."""
    import uneven
    from uneven.studies import paper

    results = {name: uneven.run(name) for name in ("rotating-surface", "jointed-toe")}
    rows = paper.check_claims(results)
    assert {r["scenario"] for r in rows} == set(results) and len(rows) >= 6
    assert all(r["holds"] for r in rows), paper.format_claims(rows)
    assert paper.format_claims(rows).count("\n") == len(rows)


def test_only_a_gif_or_mp4_carrying_the_marker_counts_as_written_by_uneven(tmp_path):
    """A text file holding the marker phrase, a directory and a missing path are not videos uneven wrote."""
    text = tmp_path / "video.mp4"
    text.write_text(f"not a video but {MARKER}")
    gif = tmp_path / "marked.gif"
    gif.write_bytes(b"GIF89a" + MARKER.encode() + b"\x00" * 16)
    plain = tmp_path / "plain.gif"
    plain.write_bytes(b"GIF89a" + b"\x00" * 64)
    assert not written_by_uneven(text)
    assert not written_by_uneven(tmp_path) and not written_by_uneven(tmp_path / "missing.gif")
    assert not written_by_uneven(plain)
    assert written_by_uneven(gif)
