"""Exceptions raised by ``uneven``.

Every error a user can provoke is an :class:`UnevenError`. Input errors name
where the bad value came from (a file, a ``--set`` option), the key, the value
and what would be valid; simulation errors say when and where the run stopped.
"""

from __future__ import annotations

from typing import Any


class UnevenError(Exception):
    """Root of all errors raised by ``uneven``."""


class InputError(UnevenError):
    """A robot, scenario or command-line value is not valid.

    Args:
        source: where the value came from: a file path, ``--set KEY=VALUE`` or
            ``scenario name``.
        key: dotted key of the offending entry, e.g. ``controller.kpx``.
        value: the offending value as given.
        expected: what would be valid, in words.
    """

    def __init__(self, source: str, key: str, value: Any, expected: str) -> None:
        self.source = source
        self.key = key
        self.value = value
        self.expected = expected
        super().__init__(f"{source}: key '{key}': value {value!r} is invalid: {expected}")


class FileSyntaxError(InputError):
    """A robot or scenario file is not valid TOML (or not UTF-8 text).

    Args:
        path: the file.
        line: line of the error, from 1 (None: at the end of the file).
        column: column of the error, from 1 (None if unknown).
        problem: what the parser says is wrong.
    """

    def __init__(self, path: str, line: int | None, column: int | None, problem: str) -> None:
        self.line = line
        self.column = column
        self.problem = problem
        self.source, self.key, self.value, self.expected = path, "<file>", "<unparsable>", f"valid TOML ({problem})"
        if line is None:
            where = f"{path}: at the end of the file"
        else:
            where = f"{path}: line {line}" + (f", column {column}" if column is not None else "")
        UnevenError.__init__(self, f"{where}: not valid TOML: {problem}")


class ArgumentError(UnevenError, TypeError):
    """A Python API function was called with an argument it does not accept (also a :class:`TypeError`).

    Args:
        function: the function, e.g. ``uneven.run``.
        argument: the argument's name, e.g. ``overrides`` or ``overrides[1]``.
        value: the value given.
        accepted: what it accepts, in words.
    """

    def __init__(self, function: str, argument: str, value: Any, accepted: str) -> None:
        self.function = function
        self.argument = argument
        self.value = value
        self.accepted = accepted
        shown = repr(value)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        super().__init__(f"{function}: argument '{argument}' is {shown} ({type(value).__name__}); accepted: {accepted}")


class UnknownNameError(UnevenError):
    """A built-in robot or scenario name that does not exist (and is no file)."""

    def __init__(self, kind: str, name: str, known: list[str]) -> None:
        self.kind = kind
        self.name = name
        self.known = known
        super().__init__(
            f"unknown {kind} {name!r}: not a built-in {kind} and no such file; built-in {kind}s are: {', '.join(known)}"
        )


class PostureError(UnevenError):
    """The posture solver found no joint angles that meet the request."""


class SimulationError(UnevenError):
    """A run stopped because the simulation cannot go on.

    Args:
        time: simulated time at which the problem was detected [s].
        quantity: what went wrong, e.g. ``state``, ``torque``, ``coupling inertia``.
        where: the coordinate or joint concerned.
        detail: one sentence of explanation.
    """

    reason = "diverged"

    def __init__(self, time: float, quantity: str, where: str, detail: str) -> None:
        self.time = float(time)
        self.quantity = quantity
        self.where = where
        self.detail = detail
        super().__init__(f"simulation stopped at t = {self.time:.6f} s: {quantity} at {where}: {detail}")

    def as_dict(self) -> dict[str, Any]:
        """Structured form for ``run.json`` and sweep tables."""
        return {
            "reason": self.reason,
            "time": self.time,
            "quantity": self.quantity,
            "where": self.where,
            "detail": self.detail,
        }


class DivergenceError(SimulationError):
    """A state, acceleration or torque became NaN or infinite."""

    reason = "diverged"


class SingularCouplingError(SimulationError):
    """The coupling inertia ``H_fl`` lost rank, so its pseudo-inverse is meaningless."""

    reason = "singular_coupling"


class LimitViolationError(SimulationError):
    """A joint left its angle range."""

    reason = "joint_limit"


class QPError(SimulationError):
    """A controller's quadratic program has no solution (infeasible) or the solver failed."""

    reason = "qp_failed"


class OutputExistsError(UnevenError):
    """An output path holds something ``uneven`` may not replace (user files, a running sweep).

    Args:
        path: the output file or directory.
        contents: what is there, in words (e.g. the first file names).
        remedy: what the user can do, naming the flag (``--overwrite``, ``--resume``).
    """

    def __init__(self, path: str, contents: str, remedy: str) -> None:
        self.path = path
        self.contents = contents
        self.remedy = remedy
        super().__init__(f"{path}: {contents}; {remedy}")


class FileSystemError(UnevenError):
    """The file system refused an operation (parent is a file, read-only, disk full, ...).

    Args:
        path: the file or directory concerned.
        action: what ``uneven`` was doing, e.g. ``create the output directory``.
        reason: the operating system's reason (``strerror``), e.g. ``No space left on device``.
    """

    def __init__(self, path: str, action: str, reason: str) -> None:
        self.path = path
        self.action = action
        self.reason = reason
        super().__init__(f"cannot {action} {path}: {reason}")

    @classmethod
    def from_os(cls, exc: OSError, action: str, path: str | None = None) -> FileSystemError:
        """Wrap an :class:`OSError`, naming the path it concerns (its ``filename`` if it has one)."""
        where = exc.filename if exc.filename is not None else path
        return cls(str(where) if where is not None else "?", action, exc.strerror or str(exc))
