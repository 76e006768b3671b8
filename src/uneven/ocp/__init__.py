"""Optimal control on Crocoddyl: the recoverable set (``uneven bound``) and a receding-horizon controller.

One concept per module:

- :mod:`~uneven.ocp.chain`: the chain in one contact mode as a Crocoddyl state, actuation and
  control bounds (the passive coordinate unactuated);
- :mod:`~uneven.ocp.problem`: the balance problem (costs, joint ranges, torque limits) as a
  Crocoddyl shooting problem at the control period;
- :mod:`~uneven.ocp.solve`: box-FDDP over several initial guesses;
- :mod:`~uneven.ocp.policy`: a solution as an ``uneven`` controller (feed-forward plus feedback gains);
- :mod:`~uneven.studies.bound`: one point of ``uneven bound`` (solve, then verify in uneven's simulator);
- :mod:`~uneven.cli.bound`: ``uneven bound``.

Crocoddyl is the optional extra ``ocp`` (``pip install 'uneven[ocp]'``);
:func:`require_crocoddyl` says so in one line when it is missing.
"""

from __future__ import annotations

from uneven.core.errors import UnevenError

INSTALL_HINT = "optimal control needs Crocoddyl: pip install 'uneven[ocp]' (the `ocp` extra)"


class MissingExtraError(UnevenError):
    """An optional dependency is not installed; the message names the extra."""


class IncompatibleVersionsError(UnevenError):
    """Installed packages that are known to compute wrong results together; the message names them."""


#: (package, its versions built against Pinocchio 4.0, the Pinocchio versions they are wrong with)
KNOWN_BAD = (
    ("crocoddyl", (3, 3), (4, 1)),  # Crocoddyl < 3.3 wheels: built against pin 4.0 (ABI), gravity lost with 4.1
    ("mim-solvers", (0, 4), (4, 1)),  # mim-solvers < 0.4 wheels: the same
)


def _version(dist: str) -> tuple[int, ...] | None:
    from importlib import metadata

    try:
        text = metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None
    parts = []
    for piece in text.split("."):
        digits = "".join(c for c in piece if c.isdigit()) if piece[:1].isdigit() else ""
        if not digits:
            break
        parts.append(int(digits))
    return tuple(parts)


def check_versions() -> None:
    """Refuse, in one line, an installed combination known to be silently wrong (:data:`KNOWN_BAD`).

    Raises:
        IncompatibleVersionsError: e.g. Crocoddyl 3.2 next to Pinocchio 4.1.
    """
    pin = _version("pin")
    for dist, below, pin_from in KNOWN_BAD:
        version = _version(dist)
        if version is not None and pin is not None and version < below and pin >= pin_from:
            shown = ".".join(map(str, version))
            raise IncompatibleVersionsError(
                f"{dist} {shown} is built for Pinocchio 4.0 and computes wrong dynamics with the installed pin "
                f"{'.'.join(map(str, pin))}: install the tested series, pip install 'pin>=4.0,<4.1'"
            )


def require_crocoddyl():  # noqa: ANN201 - returns the module
    """Import and return :mod:`crocoddyl`, or raise :class:`MissingExtraError` naming the extra.

    Raises:
        MissingExtraError: Crocoddyl is not installed.
        IncompatibleVersionsError: it is, next to a Pinocchio it computes wrong results with.
    """
    try:
        import crocoddyl
    except ImportError:
        raise MissingExtraError(INSTALL_HINT) from None
    check_versions()
    return crocoddyl
