r"""Automatic gains of the spatial balance controllers: the planar rule (:mod:`uneven.controllers.gains`) carried over.

The robot, frozen in its initial posture on its support, is an inverted pendulum about the support's axis:
with :math:`M` the robot's mass, :math:`h` its CoM's height above the axis (a board's hinge, pivot or
floor contact; on toes and a deck: above the soles) and :math:`J` the inertia of robot and board, frozen,
about that axis — :math:`H_{\sigma\sigma}` of the reduction (:mod:`uneven.controllers.spatial_tasks`),
its smallest eigenvalue on a ball; :math:`M h^2` where the support has no tilt (toes, a deck) — it falls
at the rate

.. math::

    \lambda = \sqrt{M g h / J}

Then, as in the planar rule, :math:`\omega_n = \min(2\lambda, 0.1/\Delta t)` (``natural_frequency``),
:math:`\zeta` = ``damping_ratio`` (default 1), :math:`k_{p\phi} = k_{p,t} = \omega_n^2`,
:math:`k_{d\phi} = k_{d,t} = 2\zeta\omega_n`; the CoM loop, which also feeds back the momentum about the
axis (third order, as the planar QP controllers'), :math:`k_{px} = (1 + 2\zeta)\omega_n^2`,
:math:`k_{dx} = (1 + 2\zeta)\omega_n`, :math:`k_{Lx} = \omega_n^3`; and the posture and self-motion loop at
:math:`\omega_p = \omega_n / 2`: :math:`k_{p,post} = \omega_p^2`, :math:`k_{d,post} = 2\zeta\omega_p`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from uneven.controllers.gains import FREQUENCY_FACTOR, MAX_SAMPLING_PRODUCT, POSTURE_FACTOR
from uneven.controllers.spatial_tasks import com_terms, reduce, support_axis
from uneven.core.fields import POSITIVE, Field
from uneven.model.spatial.robot import GRAVITY


class AxisScales(NamedTuple):
    """The frozen robot about the support's axis: ``M`` [kg], ``h`` [m], ``J`` [kg m^2], ``lambda`` [rad/s]."""

    mass: float
    height: float
    inertia: float
    fall_rate: float


def axis_scales(setup: Any) -> AxisScales:
    """:class:`AxisScales` at the setup's initial state."""
    model, q0 = setup.model, setup.q0
    axis = support_axis(setup)
    red = reduce(model, setup.support, axis, q0, np.zeros(model.nv), setup.mode0, 0.0)
    c = com_terms(model, q0, np.zeros(model.nv))[0]
    if axis.kind == "feet":
        import pinocchio as pin

        pin.framesForwardKinematics(model.model, model.data, q0)
        soles = model.scene.sole_frames
        z0 = 0.5 * (model.data.oMf[soles[0]].translation[2] + model.data.oMf[soles[1]].translation[2])
    else:
        z0 = float(axis.origin[2])
    h = float(c[2] - z0)
    M = float(model.robot_mass)
    J = float(np.linalg.eigvalsh(red.H_ss).min()) if red.tilt_task else M * h * h
    return AxisScales(M, h, J, math.sqrt(M * GRAVITY * h / J))


def natural_frequency(setup: Any, period: float) -> float:
    """``min(2 lambda, 0.1 / period)`` [rad/s]."""
    return min(FREQUENCY_FACTOR * axis_scales(setup).fall_rate, MAX_SAMPLING_PRODUCT / period)


#: key -> rule: ``kp`` = wn^2, ``kd`` = 2 zeta wn, ``kp_post`` = wp^2, ``kd_post`` = 2 zeta wp; the CoM loop with
#: the momentum feedback is third order: ``kp3`` = (1 + 2 zeta) wn^2, ``kd3`` = (1 + 2 zeta) wn, ``kL3`` = wn^3
RULES = {
    "kpx": "kp3",
    "kdx": "kd3",
    "kLx": "kL3",
    "kpphi": "kp",
    "kdphi": "kd",
    "kp_torso": "kp",
    "kd_torso": "kd",
    "kp_posture": "kp_post",
    "kd_posture": "kd_post",
}


def fill(c: dict[str, Any], setup: Any, period: float, rules: dict[str, str] = RULES) -> dict[str, Any]:
    """The keys of ``c`` that are ``None`` by :data:`RULES` (``natural_frequency`` filled first)."""
    out = dict(c)
    if all(out.get(k) is not None for k in rules):
        return out
    if out.get("natural_frequency") is None:
        out["natural_frequency"] = natural_frequency(setup, period)
    wn, zeta = float(out["natural_frequency"]), float(out["damping_ratio"])
    wp = POSTURE_FACTOR * wn
    values = {
        "kp": wn * wn,
        "kd": 2.0 * zeta * wn,
        "kp3": (1.0 + 2.0 * zeta) * wn * wn,
        "kd3": (1.0 + 2.0 * zeta) * wn,
        "kL3": wn**3,
        "kp_post": wp * wp,
        "kd_post": 2.0 * zeta * wp,
    }
    for key, rule in rules.items():
        if out.get(key) is None:
            out[key] = values[rule]
    return out


def rule_keys() -> dict[str, Field]:
    """``natural_frequency`` and ``damping_ratio`` of the spatial rule."""
    return {
        "natural_frequency": Field(
            "closed-loop natural frequency omega_n of the automatic gains [rad/s] "
            f"(default: {FREQUENCY_FACTOR:g} x the fall rate sqrt(M g h / J) of the robot frozen on its "
            f"support about the support's axis, at most {MAX_SAMPLING_PRODUCT:g} / control_period)",
            default=None,
            **POSITIVE,
        ),
        "damping_ratio": Field("damping ratio zeta of the automatic gains [-]", default=1.0, **POSITIVE),
    }
