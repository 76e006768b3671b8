"""What a run's outputs are called: the title of its figures and the columns of its tables, with units."""

from __future__ import annotations

from typing import Any

import numpy as np


def run_title(resolved: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> str:
    """``scenario: controller C, plant P[ (real contact)][, --set K=V ...]``."""
    plant = resolved["plant"]
    if plant == "mujoco":
        plant += f" ({resolved.get('contact', {}).get('model', 'ideal')} contact)"
    text = f"{resolved['name']}: controller {resolved['controller']['type']}, plant {plant}"
    return text + "".join(f", --set {o}" for o in overrides)


#: units of the robot table's fields in ``run.json``
ROBOT_UNITS = {
    "mass": "kg",
    "length": "m",
    "com": "m",
    "com_normal": "m",
    "inertia": "kg m^2",
    "offset": "rad",
    "sign": "-",
    "lower": "rad",
    "upper": "rad",
    "torque_limit": "N m",
}


def columns(n: int, extra: list[tuple[str, str, str]] | None = None) -> list[tuple[str, str, str]]:
    """``timeseries.csv`` columns: (name, unit, meaning); ``extra`` (a disturbance's) go last."""
    cols = [
        ("t", "s", "time at the start of the control period"),
        ("x_g", "m", "CoM horizontal position"),
        ("dx_g", "m/s", "CoM horizontal velocity"),
        ("phi", "rad", "foot angle from +x (contact -> ankle)"),
        ("dphi", "rad/s", "foot angular velocity"),
    ]
    cols += [(f"theta{i + 1}", "rad", f"angle of joint {i + 1}, relative") for i in range(n)]
    cols += [(f"dtheta{i + 1}", "rad/s", f"velocity of joint {i + 1}") for i in range(n)]
    cols += [(f"tau{i + 1}", "N m", f"torque of joint {i + 1} applied over the period") for i in range(n)]
    cols += [("mode", "-", "contact mode during the row (support-specific)")]
    cols += [(f"tau_cmd{i + 1}", "N m", f"torque of joint {i + 1} commanded (before saturation)") for i in range(n)]
    return cols + list(extra or [])


def disturbance_columns(result: Any) -> tuple[list[tuple[str, str, str]], np.ndarray | None]:
    """The columns a run's disturbances add (measured minus true; push forces; support motion), and their values."""
    from uneven.disturbances import push
    from uneven.disturbances.measured import MeasuredController, error_columns

    traj = result.trajectory
    k, n = len(traj.t), traj.tau.shape[1]
    cols: list[tuple[str, str, str]] = []
    values: list[np.ndarray] = []
    controller = result.setup.controller
    if isinstance(controller, MeasuredController) and controller.logs_errors:
        cols += error_columns(n)
        values.append(np.array(controller.errors[:k]).reshape(k, 4 + 2 * n))
    pushes = getattr(result.setup, "pushes", None)
    if pushes:
        cols += push.COLUMNS
        values.append(push.applied(pushes, traj.t))
    motion = getattr(result.setup, "support_motion", None)
    if motion is not None:
        more, vals = motion.columns(traj.t)
        cols += more
        values.append(vals)
    return cols, (np.column_stack(values) if values else None)
