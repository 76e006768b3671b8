"""Progress: a bar on a terminal; plain periodic lines (no carriage returns) in logs and pipes."""

from __future__ import annotations

import io

import pytest
from tqdm import tqdm

from uneven.cli import main
from uneven.core.progress import LINE_EVERY, LineProgress, progress


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_a_bar_anything_else_lines() -> None:
    assert isinstance(progress("x", 10, "run", file=Terminal()), tqdm)
    assert isinstance(progress("x", 10, "run", file=io.StringIO()), LineProgress)


def test_lines_every_ten_percent_at_most_every_second_and_every_ten_seconds() -> None:
    out, clock = io.StringIO(), Clock()
    bar = LineProgress("sweep s", 200, "run", file=out, clock=clock)
    for _ in range(100):  # fast work: 0.005 s per unit; 10 % steps come faster than one a second
        clock.now += 0.005
        bar.update()
    assert out.getvalue() == ""
    for _ in range(5):  # slow work: 30 s per unit; a line each update (every 10 s at most)
        clock.now += 30.0
        bar.update()
    bar.set_postfix_str("recovered 3")
    bar.close()
    bar.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 6
    assert lines[0] == "sweep s: 101/200 runs (50%), 30.5 s"
    assert lines[-1] == "sweep s: 105/200 runs (52%), 150.5 s, recovered 3"


def test_ten_percent_steps_once_a_second_apart() -> None:
    out, clock = io.StringIO(), Clock()
    bar = LineProgress("run r", 10, "period", initial=0, file=out, clock=clock)
    for _ in range(10):
        clock.now += 2.0  # 10 % per 2 s
        bar.update()
    assert len(out.getvalue().splitlines()) == 10
    assert LINE_EVERY == 10.0


@pytest.mark.slow
@pytest.mark.parametrize("argv", [["run", "rotating-surface", "--set", "duration=0.2"]])
def test_run_off_a_terminal_prints_lines_not_a_bar(tmp_path, capsys, argv) -> None:
    assert main([*argv, "--out", str(tmp_path / "d")]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err
    assert err.splitlines()[-1].startswith("rotating-surface: 101/101 periods (100%), ")
