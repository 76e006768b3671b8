"""The controller as the disturbances make it see the robot: a wrapper implementing the Controller protocol.

At each sample the true state goes through the measurement stages in the
order of the ``[[disturbance]]`` tables; the controller then gets the
measured state with its own model's terms and CoM computed there (the
controller's model: the plant's robot, or the ``model-error`` one). The
wrapper logs measured minus true at every sample (``timeseries.csv``).
Both engines call it once per control period (the compiled one through its
Python-controller callback).

On a moving support (``support-motion``) the true state is first taken to the
floor's frame (:meth:`MeasuredController.floor_frame`): ``x_f - s_x(t)``,
``dx_f - s_x'(t)`` (the pinned value and 0 where ``x_f`` is locked), so the
CoM is relative to the floor too; the foot angle stays absolute. The stages
act on that, and the logged errors are relative to it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uneven.controllers.base import ControlInput, Controller, ControlOutput
from uneven.disturbances.base import Measurement, Stage
from uneven.disturbances.registry import DISTURBANCE_TYPES
from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.model.robot import Robot


def active(resolved: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The disturbances that change the run (not zero noise, zero delay or unit scales), in order."""
    return [d for d in resolved if not DISTURBANCE_TYPES[d["type"]].identity(d)]


def controller_robot(resolved: list[dict[str, Any]], robot: Robot) -> Robot:
    """The robot the controller is built from: ``robot`` with every active model error applied in order."""
    for d in active(resolved):
        make = DISTURBANCE_TYPES[d["type"]].controller_robot
        if make is not None:
            robot = make(d, robot)
    return robot


def pushes(resolved: list[dict[str, Any]], robot: Robot) -> tuple[Any, ...] | None:
    """The forces the plants apply (:class:`~uneven.disturbances.push.Push`), or ``None`` when there are none."""
    out = []
    for d in active(resolved):
        make = DISTURBANCE_TYPES[d["type"]].push
        if make is not None:
            out.append(make(d, robot))
    return tuple(out) or None


class MeasuredController:
    """A controller fed the measured state.

    Args:
        inner: the controller.
        model: the controller's model (terms and CoM at the measured state).
        stages: measurement stages, applied in order.
        period: control period [s] (sample index ``k = round(t / period)``).
        floor: the support's prescribed motion (:class:`~uneven.disturbances.support_motion.SupportMotion`), or None.
        logs_errors: whether measured minus true is a disturbance of its own (noise, delay, model error) to
            write to ``timeseries.csv``.
    """

    def __init__(
        self,
        inner: Controller,
        model: PlanarModel,
        stages: list[Stage],
        period: float,
        floor: Any = None,
        logs_errors: bool = True,
    ) -> None:
        self.inner = inner
        self.name = getattr(inner, "name", type(inner).__name__)  # a plug-in need not name itself
        self.model = model
        self.stages = stages
        self.period = period
        self.floor = floor
        self.logs_errors = logs_errors
        self.errors: list[np.ndarray] = []

    def __getattr__(self, name: str) -> Any:
        # the inner controller's attributes (gains, targets) for whoever reports on it
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def floor_frame(self, inp: ControlInput) -> ControlInput:
        """The true sample in the moving floor's frame (``x_f``, its velocity and the CoM relative to the floor)."""
        s, ds = self.floor.values(inp.t).get(XF, (0.0, 0.0))
        q, v = np.array(inp.q, dtype=float), np.array(inp.v, dtype=float)
        if XF in inp.mode.locked:  # the controller believes the lock at rest at its pinned value
            q[XF], v[XF] = self.floor.origin[XF], 0.0
        else:
            q[XF] -= s
            v[XF] -= ds
        return ControlInput(inp.t, q, v, inp.mode, inp.terms, inp.com_x - s, inp.com_xdot - ds)

    def compute(self, inp: ControlInput) -> ControlOutput:
        """The inner controller's torques at the measured state."""
        if self.floor is not None:
            inp = self.floor_frame(inp)
        k = round(inp.t / self.period)
        if k == 0:
            for s in self.stages:
                s.reset()
            self.errors = []
        meas = Measurement(np.array(inp.q, dtype=float), np.array(inp.v, dtype=float), inp.mode, np.zeros(2))
        for s in self.stages:
            meas = s.measure(meas, k)
        com, vcom = self.model.com(meas.q, meas.v)
        com_x, com_xdot = float(com[0] + meas.com_error[0]), float(vcom[0] + meas.com_error[1])
        q, v = meas.q, meas.v
        self.errors.append(
            np.concatenate(
                [
                    [com_x - inp.com_x, com_xdot - inp.com_xdot, q[PHI] - inp.q[PHI], v[PHI] - inp.v[PHI]],
                    q[NB:] - inp.q[NB:],
                    v[NB:] - inp.v[NB:],
                ]
            )
        )
        terms = self.model.terms(q, v)
        return self.inner.compute(ControlInput(inp.t, q, v, meas.mode, terms, com_x, com_xdot))


def error_columns(n: int) -> list[tuple[str, str, str]]:
    """``timeseries.csv`` columns of a run with a :class:`MeasuredController`: (name, unit, meaning)."""
    what = "what the controller used minus the true value (sensor noise, delay, model error)"
    cols = [
        ("meas_err_x_g", "m", f"CoM position x_g: {what}"),
        ("meas_err_dx_g", "m/s", f"CoM velocity: {what}"),
        ("meas_err_phi", "rad", f"foot angle: {what}"),
        ("meas_err_dphi", "rad/s", f"foot angular velocity: {what}"),
    ]
    cols += [(f"meas_err_theta{i + 1}", "rad", f"angle of joint {i + 1}: {what}") for i in range(n)]
    cols += [(f"meas_err_dtheta{i + 1}", "rad/s", f"velocity of joint {i + 1}: {what}") for i in range(n)]
    return cols


def wrap(
    controller: Controller,
    resolved: list[dict[str, Any]],
    robot: Robot,
    n: int,
    period: float,
    floor: Any = None,
) -> Controller:
    """``controller`` fed through the active disturbances, or itself when none acts on what it sees.

    Args:
        controller: the controller (built from ``robot``).
        resolved: the resolved ``[[disturbance]]`` tables.
        robot: the controller's robot (:func:`controller_robot`).
        n: number of joints.
        period: control period [s].
        floor: the support's prescribed motion, or None.
    """
    todo = active(resolved)
    stages = []
    for d in todo:
        make = DISTURBANCE_TYPES[d["type"]].stage
        if make is not None:
            stages.append(make(d, n, period))
    model_error = any(DISTURBANCE_TYPES[d["type"]].controller_robot is not None for d in todo)
    if not stages and not model_error and floor is None:
        return controller  # nothing acts on what it sees (no table, or only pushes on the plant)
    # measured minus true is written only for a disturbance of what the controller measures (noise, delay,
    # model error); the floor's frame and pushes are none
    logs = bool(stages) or model_error
    return MeasuredController(controller, PlanarModel(robot), stages, period, floor, logs)
