"""Reading an input file: only a bounded regular file, checked before it is read.

The rule: every file ``uneven`` reads (a scenario, a robot file, a URDF, a
support-motion CSV, an output read back by ``animate`` or ``sweep --resume``)
is read by :func:`read_input`, which opens it without blocking (a FIFO does
not hang), refuses anything but a regular file (a directory, a FIFO, a
device, a socket, also behind a symbolic link), and refuses a file larger
than its kind's limit (:data:`LIMITS`) before reading a byte; a file that
holds more than its size says (``/proc``, ``/sys``) is refused too. The error
names the file and what is wrong with it, never its contents.

:func:`check_output_kind` refuses an output path that is a FIFO, a device or
a socket (also behind a link): ``uneven`` writes only regular files and
directories.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import stat
from pathlib import Path

from uneven.core.errors import InputError, OutputExistsError

MIB = 1 << 20
#: largest file of each kind [bytes]
LIMITS = {
    "scenario": 1 * MIB,
    "robot": 1 * MIB,
    "urdf": 16 * MIB,
    "csv": 4 * MIB,
    "sweep spec": 1 * MIB,
    "run.json": 64 * MIB,
    "timeseries.csv": 256 * MIB,
    "viewer3d.html": 64 * MIB,
    "sweep.json": 64 * MIB,
    "rows.jsonl": 1024 * MIB,
    "results.parquet": 1024 * MIB,
    "manifest": 16 * MIB,
    "output": 64 * MIB,  # a single output file checked before it is replaced
}


def file_type(mode: int) -> str:
    """What a ``stat`` mode is, in words."""
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISREG, "a regular file"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def _size(n: int) -> str:
    return f"{n / MIB:.3g} MiB" if n >= MIB else f"{n} bytes"


def read_input(path: str | os.PathLike, kind: str, *, source: str | None = None, key: str = "<file>") -> bytes:
    """The bytes of ``path``, a regular file of at most ``LIMITS[kind]`` bytes.

    Args:
        path: the file.
        kind: one of :data:`LIMITS`, also named in the error.
        source: where the file was named (a scenario file, ``--set ...``); default: the file itself.
        key: the key that named the file.

    Raises:
        InputError: missing, unreadable, not a regular file, or too large; names the file, never its contents.
    """
    limit = LIMITS[kind]
    where = str(path) if source is None else source
    shown = str(path)

    def refuse(what: str) -> InputError:
        return InputError(where, key, shown, f"a {kind} file: {what}")

    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise refuse(f"cannot open it ({exc.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            link = " (behind a symbolic link)" if os.path.islink(path) else ""
            raise refuse(f"this is {file_type(st.st_mode)}{link}, not a regular file")
        if st.st_size > limit:
            raise refuse(f"{_size(st.st_size)}, more than the limit of {_size(limit)} for this kind")
        chunks, total = [], 0
        while total <= st.st_size:
            try:
                chunk = os.read(fd, min(limit + 1 - total, 1 << 20) or 1)
            except OSError as exc:
                raise refuse(f"cannot read it ({exc.strerror})") from None
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise refuse(f"more than the limit of {_size(limit)} for this kind")
        if total > st.st_size:
            raise refuse("it holds more than its size says (a /proc or /sys file?), so it is not read")
        return b"".join(chunks)
    finally:
        os.close(fd)


def read_input_text(path: str | os.PathLike, kind: str, *, source: str | None = None, key: str = "<file>") -> str:
    """:func:`read_input` decoded as UTF-8 (a leading byte-order mark is dropped).

    Raises:
        InputError: as :func:`read_input`, or not UTF-8 text (names the line and byte).
    """
    raw = read_input(path, kind, source=source, key=key)
    try:
        return raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise InputError(
            str(path) if source is None else source,
            key,
            str(path),
            f"a {kind} file of UTF-8 text (line {line} has byte {raw[exc.start]:#04x})",
        ) from None


def is_special(path: str | os.PathLike) -> str | None:
    """What ``path`` is if it exists and is neither a regular file nor a directory (following links), else None."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    if stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode):
        return None
    return file_type(st.st_mode)


def check_output_kind(path: str | os.PathLike, flag: str = "--out") -> None:
    """Refuse an output path that is a FIFO, a device or a socket (also behind a symbolic link).

    Raises:
        OutputExistsError: naming the path and what it is.
    """
    what = is_special(path)
    if what is not None:
        raise OutputExistsError(
            f"{flag} {path}".strip(),
            f"this is {what}",
            "give a path to a regular file or directory (nothing was written)",
        )


def check_not_root(path: str | os.PathLike, flag: str = "--out") -> None:
    """Refuse an output directory that is ``/``, the current directory or one of its parents.

    Replacing it as a whole would mean writing its temporary twin inside itself
    (or walking the file system), so it is refused before any work.

    Raises:
        OutputExistsError: naming the path.
    """
    target = Path(os.path.abspath(path))
    cwd = Path(os.path.abspath(os.curdir))
    if target == Path(target.anchor) or target == cwd or target in cwd.parents:
        what = "the root directory" if target == Path(target.anchor) else "the current directory or a parent of it"
        raise OutputExistsError(
            f"{flag} {path}",
            f"this is {what}, which an output cannot replace",
            "give a new directory name, e.g. --out results/run1 (nothing was written)",
        )


# --- single output files that prove they are uneven's ------------------------------------
_SIGNATURE = re.compile(r"sha256=([0-9a-f]{64})")


def signed_text(first_line: str, body: str) -> str:
    """``first_line`` (a comment holding ``{sha256}``) filled with the SHA-256 of ``body``, then ``body``.

    A file written so can be shown to be unchanged since ``uneven`` wrote it
    (:func:`is_signed`): a hand edit, or a user's file that merely contains
    the marker phrase, no longer matches.
    """
    digest = hashlib.sha256(body.encode("utf-8")).hexdigest()
    return first_line.format(sha256=f"sha256={digest}") + "\n" + body


def is_signed(path: str | os.PathLike, marker: str) -> bool:
    """Whether ``path`` is a regular file whose first line holds ``marker`` and the SHA-256 of the rest (unchanged)."""
    try:
        raw = read_input(path, "output")
    except InputError:
        return False
    first, sep, rest = raw.partition(b"\n")
    text = first.decode("utf-8", errors="replace")
    match = _SIGNATURE.search(text)
    return bool(sep) and marker in text and match is not None and hashlib.sha256(rest).hexdigest() == match[1]


def read_head(path: str | os.PathLike, size: int) -> bytes | None:
    """The first ``size`` bytes of ``path`` if it is a regular file (opened without blocking), else None."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        return os.read(fd, size)
    except OSError:
        return None
    finally:
        os.close(fd)


# --- a table of times and values (support motion) ------------------------------------------
#: most data rows of a ``t,value`` csv [-]
MAX_CSV_ROWS = 100_000


def read_time_table(path: str | os.PathLike):  # noqa: ANN201 - two numpy arrays
    """Times [s] and values of a ``t,value`` csv (a support's prescribed motion), checked as input.

    The file is read by :func:`read_input` (a regular file of at most ``LIMITS["csv"]`` bytes), once
    per process while unchanged; errors name the file and the row, and quote at most a short,
    escaped excerpt of the offending cell, never a whole line.

    Raises:
        InputError: not such a table (header, two numbers per row, finite, times increasing, 2 rows or more).
    """
    try:
        st = os.stat(path)
        stamp = (st.st_mtime_ns, st.st_size)
    except OSError:
        stamp = (0, 0)
    return _time_table(str(path), *stamp)


@functools.lru_cache(maxsize=8)
def _time_table(path: str, mtime_ns: int, size: int):  # noqa: ANN202
    import csv
    import io
    import math

    import numpy as np

    from uneven.core import textsafe

    where = path
    text = read_input_text(path, "csv")
    rows = [r for r in csv.reader(io.StringIO(text, newline="")) if any(c.strip() for c in r)]
    if len(rows) > MAX_CSV_ROWS + 1:
        raise InputError(where, "<file>", f"{len(rows) - 1} data rows", f"at most {MAX_CSV_ROWS} rows of t,value")
    header = [c.strip() for c in rows[0]] if rows else []
    if header != ["t", "value"]:  # not quoted: the file may be anything (never echo its first line)
        raise InputError(where, "row 1", "<not the header>", "the header t,value (time [s], value [m or deg])")
    t: list[float] = []
    value: list[float] = []
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != 2:
            raise InputError(where, f"row {i}", f"{len(row)} cells", "two numbers: t [s], value [m or deg]")
        numbers = []
        for cell in row:
            try:
                x = float(cell) if len(cell) < 64 else None
            except ValueError:
                x = None
            if x is None:
                raise InputError(where, f"row {i}", textsafe.short(cell, 16), "two numbers: t [s], value [m or deg]")
            if not math.isfinite(x):
                raise InputError(where, f"row {i}", textsafe.short(cell, 16), "finite numbers")
            numbers.append(x)
        a, b = numbers
        if t and a <= t[-1]:
            raise InputError(where, f"row {i}", a, f"a time after the previous row's ({t[-1]:g} s)")
        t.append(a)
        value.append(b)
    if len(t) < 2:
        raise InputError(where, "<file>", f"{len(t)} data rows", "at least 2 rows of t,value")
    times, values = np.array(t), np.array(value)
    times.setflags(write=False)
    values.setflags(write=False)
    return times, values
