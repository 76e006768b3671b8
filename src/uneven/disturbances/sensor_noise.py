"""``sensor-noise``: seeded Gaussian noise on what the controller measures; the plant is unaffected.

At every control sample one vector of standard normal draws (numpy's
``default_rng(seed)``, in the order foot angle, joint angles, foot angular
velocity, joint velocities, CoM position, CoM velocity) is scaled by the
standard deviations and added to the measured state; the controller's CoM
estimate is its model's CoM at the noisy state plus the CoM noise. The
generator restarts at ``t = 0``, so the same seed gives the same run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uneven.core.fields import NONNEG, Field
from uneven.disturbances.base import DisturbanceType, Measurement
from uneven.model.planar import NB, PHI

STD_KEYS = ("std_phi_deg", "std_theta_deg", "std_dphi_deg_s", "std_dtheta_deg_s", "std_com_x", "std_com_xdot")

KEYS = {
    "std_phi_deg": Field("standard deviation of the measured foot angle [deg]", default=0.0, **NONNEG),
    "std_theta_deg": Field("standard deviation of each measured joint angle [deg]", default=0.0, **NONNEG),
    "std_dphi_deg_s": Field("standard deviation of the measured foot angular velocity [deg/s]", default=0.0, **NONNEG),
    "std_dtheta_deg_s": Field("standard deviation of each measured joint velocity [deg/s]", default=0.0, **NONNEG),
    "std_com_x": Field("standard deviation of the CoM position estimate x_g [m]", default=0.0, **NONNEG),
    "std_com_xdot": Field("standard deviation of the CoM velocity estimate [m/s]", default=0.0, **NONNEG),
    "seed": Field("seed of the noise generator (numpy default_rng) [-]", "integer", default=0, low=0),
}


class SensorNoise:
    """The noise stage.

    Args:
        std: standard deviations ``[phi, theta_1..n, dphi, dtheta_1..n, x_g, xdot_g]`` [rad, rad/s, m, m/s].
        seed: generator seed.
    """

    def __init__(self, std: np.ndarray, seed: int) -> None:
        self.std = std
        self.seed = seed
        self.n = (len(std) - 4) // 2
        self.reset()

    def reset(self) -> None:
        """Restart the generator."""
        self.rng = np.random.default_rng(self.seed)

    def measure(self, meas: Measurement, k: int) -> Measurement:
        """The measurement with this sample's noise added."""
        n = self.n
        z = self.rng.standard_normal(len(self.std)) * self.std
        q, v = meas.q.copy(), meas.v.copy()
        q[PHI] += z[0]
        q[NB:] += z[1 : 1 + n]
        v[PHI] += z[1 + n]
        v[NB:] += z[2 + n : 2 + 2 * n]
        return Measurement(q, v, meas.mode, meas.com_error + z[-2:])


def make_stage(d: dict[str, Any], n: int, period: float) -> SensorNoise:
    """The stage of a resolved ``sensor-noise`` table."""
    deg = math.pi / 180.0
    std = np.concatenate(
        [
            [d["std_phi_deg"] * deg],
            np.full(n, d["std_theta_deg"] * deg),
            [d["std_dphi_deg_s"] * deg],
            np.full(n, d["std_dtheta_deg_s"] * deg),
            [d["std_com_x"], d["std_com_xdot"]],
        ]
    )
    return SensorNoise(std, d["seed"])


TYPE = DisturbanceType(
    name="sensor-noise",
    summary="seeded Gaussian noise on the measured state (the plant unaffected)",
    keys=KEYS,
    identity=lambda d: all(d[k] == 0.0 for k in STD_KEYS),
    stage=make_stage,
)
