"""``delay``: the controller acts on the state measured ``periods`` control periods earlier.

Before ``t = periods x control_period`` it acts on the initial state. The
delayed measurement is the whole sample (state, contact mode, and the noise
of any ``sensor-noise`` table listed before this one).
"""

from __future__ import annotations

from collections import deque

from uneven.core.fields import Field
from uneven.disturbances.base import DisturbanceType, Measurement

KEYS = {
    "periods": Field("measurement delay, in whole control periods [-]", "integer", low=0),
}


class Delay:
    """The delay stage.

    Args:
        periods: the delay ``k`` in control periods (>= 0).
    """

    def __init__(self, periods: int) -> None:
        self.periods = periods
        self.reset()

    def reset(self) -> None:
        """Forget the measurements of an earlier run."""
        self.history: deque[Measurement] = deque(maxlen=self.periods + 1)
        self.count = 0

    def measure(self, meas: Measurement, k: int) -> Measurement:
        """The measurement of sample ``max(0, k - periods)``."""
        if k != self.count:
            raise RuntimeError(f"delay: sample {k} after {self.count} samples (the loop must call once per period)")
        self.count += 1
        self.history.append(meas)
        return self.history[0]


TYPE = DisturbanceType(
    name="delay",
    summary="the controller acts on the state measured k control periods earlier",
    keys=KEYS,
    identity=lambda d: d["periods"] == 0,
    stage=lambda d, n, period: Delay(d["periods"]),
)
