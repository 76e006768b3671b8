"""Progress on stderr: a tqdm bar on a terminal, periodic one-line reports otherwise (logs, pipes, CI).

A bar redraws itself with carriage returns, which fills a log file with
thousands of partial lines; so when stderr is not a terminal, :class:`LineProgress`
prints one plain line at most every :data:`LINE_EVERY` seconds, at each further
:data:`LINE_STEP` of the work once :data:`LINE_MIN_GAP` seconds have passed,
and once at the end.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

from uneven.core import textsafe

#: longest time between two progress lines when stderr is not a terminal [s]
LINE_EVERY = 10.0
#: fraction of the work between two progress lines (if at least LINE_MIN_GAP apart) [-]
LINE_STEP = 0.1
#: shortest time between two progress lines [s]
LINE_MIN_GAP = 1.0


class LineProgress:
    """Periodic one-line progress reports (the part of tqdm's interface ``uneven`` uses).

    Args:
        desc: what is being done, e.g. ``sweep rotating-surface``.
        total: units of work in all.
        unit: name of one unit, e.g. ``run``.
        initial: units already done (``--resume``).
        file: where lines go (default stderr).
        clock: monotonic clock [s] (tests pass a fake one).
    """

    def __init__(
        self,
        desc: str,
        total: int,
        unit: str,
        initial: int = 0,
        file: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.desc, self.total, self.unit, self.n = desc, max(int(total), 0), unit, int(initial)
        self.file = file if file is not None else sys.stderr
        self.clock = clock
        self.start = self.last = clock()
        self.postfix = ""
        self._step = self._steps()
        self._closed = False

    def _steps(self) -> int:
        return (self.n * round(1.0 / LINE_STEP)) // self.total if self.total else 0  # exact for whole percents

    def set_postfix_str(self, text: str, refresh: bool = False) -> None:
        """Text appended to each line, e.g. counts by status."""
        self.postfix = text

    def update(self, n: int = 1) -> None:
        """``n`` more units done; print a line if one is due."""
        self.n += n
        now = self.clock()
        step = self._steps()
        if now - self.last >= LINE_EVERY or (step > self._step and now - self.last >= LINE_MIN_GAP):
            self._print(now)
        self._step = max(self._step, step)

    def _print(self, now: float) -> None:
        pct = f" ({100.0 * self.n / self.total:.0f}%)" if self.total else ""
        extra = f", {self.postfix}" if self.postfix else ""
        line = f"{self.desc}: {self.n}/{self.total} {self.unit}s{pct}, {now - self.start:.1f} s{extra}"
        try:
            print(line, file=self.file, flush=True)
        except (OSError, ValueError):  # stderr closed or gone: progress is not worth failing for
            pass
        self.last = now

    def close(self) -> None:
        """Print the final line (once)."""
        if not self._closed:
            self._closed = True
            self._print(self.clock())


def progress(
    desc: str, total: int, unit: str, initial: int = 0, file: TextIO | None = None, leave: bool = False
) -> Any:
    """A tqdm bar if ``file`` (default stderr) is a terminal, else a :class:`LineProgress`.

    Args:
        desc: what is being done.
        total: units of work in all.
        unit: name of one unit.
        initial: units already done.
        file: the stream (default stderr).
        leave: keep the bar on the terminal when done.
    """
    file = file if file is not None else sys.stderr
    desc = textsafe.short(desc, 80)  # a scenario's name is input: one line, no terminal control sequence
    try:
        tty = file.isatty()
    except (AttributeError, ValueError):
        tty = False
    if tty:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=initial, desc=desc, unit=unit, file=file, dynamic_ncols=True, leave=leave)
        bar.smoothing = 0.05
        return bar
    return LineProgress(desc, total, unit, initial, file)
