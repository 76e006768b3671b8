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


def require_crocoddyl():  # noqa: ANN201 - returns the module
    """Import and return :mod:`crocoddyl`, or raise :class:`MissingExtraError` naming the extra."""
    try:
        import crocoddyl
    except ImportError:
        raise MissingExtraError(INSTALL_HINT) from None
    return crocoddyl
