r"""A controller of your own: the paper's law, with a posture task in the null space of the coupling inertia.

The CoM and the foot angle are driven as in the paper (eq. 12, 14-16), the
self-motion damped by its damper; what is left of the joint accelerations, the
null space of the coupling inertia :math:`H_{fl}`, also pulls the joints back
to a posture, without moving the base:

.. math::

    \ddot\theta_{ref} = -H_{fl}^+(\tilde H_g \dot\nu_{g,ref} + c_f + g_f) - k_d\dot\theta
        + (I - H_{fl}^+ H_{fl})\,(k_p(\theta_d - \theta) - k_{dp}\dot\theta)

With ``kp_posture = kd_posture = 0`` it is the built-in ``inertial-coupling`` (the paper's
unprojected damper, ``kdtheta = kd_damper`` on every joint).
Named in a scenario as ``controller.type = "my_controller.py:NullSpacePosture"``.
"""

from __future__ import annotations

import math

import numpy as np

from uneven.controllers import ControlInput, ControllerContext, ControlOutput, Field
from uneven.controllers.base import checked_pinv

NB = 2  # the base coordinates [x_f, phi] come first; the joints follow


class NullSpacePosture:
    """Inertial coupling (eq. 12-16) with a joint posture held in the null space of H_fl."""

    KEYS = {
        "kpx": Field("CoM stiffness [s^-2]", default=1500.0, low=0.0),
        "kdx": Field("CoM damping [s^-1]", default=200.0, low=0.0),
        "kpphi": Field("foot-angle stiffness [s^-2]", default=900.0, low=0.0),
        "kdphi": Field("foot-angle damping [s^-1]", default=450.0, low=0.0),
        "kd_damper": Field("self-motion damper, every joint [s^-1]", default=1.0, low=0.0),
        "kp_posture": Field("posture stiffness in the null space of H_fl [s^-2]", default=16.0, low=0.0),
        "kd_posture": Field("posture damping in the null space of H_fl [s^-1]", default=8.0, low=0.0),
        "theta_d_deg": Field("posture held [deg] (default: the initial joint angles)", "joints", default=None),
        "x_gd": Field("CoM target x_gd [m]", default=0.0),
        "phi_d_deg": Field("foot-angle target phi_d [deg]", default=90.0),
    }

    @staticmethod
    def resolve(keys: dict, context: ControllerContext) -> dict:
        """Fill the posture from the initial joint angles (what run.json then records)."""
        if keys["theta_d_deg"] is None:
            keys = {**keys, "theta_d_deg": [math.degrees(x) for x in context.q0[NB:]]}
        return keys

    def __init__(self, keys: dict, context: ControllerContext) -> None:
        self.k = keys
        self.theta_d = np.radians(keys["theta_d_deg"])
        self.phi_d = math.radians(keys["phi_d_deg"])

    def compute(self, inp: ControlInput) -> ControlOutput:
        """Joint torques for the next control period [N m]."""
        k, T = self.k, inp.terms
        nu_ref = np.array(  # eq. 12: CoM and foot-angle PD [m/s^2, rad/s^2]
            [
                k["kpx"] * (k["x_gd"] - inp.com_x) - k["kdx"] * inp.com_xdot,
                k["kpphi"] * (self.phi_d - inp.q[1]) - k["kdphi"] * inp.v[1],
            ]
        )
        H_pinv = checked_pinv(T.H_fl, 1e-6, inp.t, "H_fl")
        null = np.eye(len(self.theta_d)) - H_pinv @ T.H_fl
        posture = null @ (k["kp_posture"] * (self.theta_d - inp.q[NB:]) - k["kd_posture"] * inp.v[NB:])
        Ht_g = np.diag([-T.H_f[0, 0], T.H_f[1, 1]])  # eq. 15
        thdd_ref = -H_pinv @ (Ht_g @ nu_ref + T.c_f + T.g_f) - k["kd_damper"] * inp.v[NB:] + posture  # eq. 14 + posture
        tau = T.H_fl[1] * nu_ref[1] + T.H_l @ thdd_ref + T.c_l + T.g_l  # eq. 16 (as corrected in docs/method.md)
        return ControlOutput(tau=tau, thdd_ref=thdd_ref, base_ref=nu_ref)
