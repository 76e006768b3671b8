"""Jointed toe (paper Fig. 5): a passive toe pivot, then the heel lands and the foot locks.

Foot geometry: the foot vector runs from the toe (at the origin) to the ankle.
When the heel is down the foot vector points ``phi_flat`` from ``+x``
(default 120°: 60° above the ground, behind the toe). The heel is on the sole,
``heel_length`` behind the toe; in the foot frame it sits at angle
``180° - phi_flat`` from the foot vector, so it touches the ground exactly
when ``phi = phi_flat``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uneven.core.fields import POSITIVE, Field
from uneven.model.planar import PHI, XF, PlanarModel
from uneven.supports.base import Event, Mode, Reset, SupportType
from uneven.supports.contact import Contact
from uneven.supports.impact import inelastic_impact


@dataclass(frozen=True)
class JointedToe:
    """Toe pivot at the origin; heel strike at ``phi = phi_flat`` locks the foot.

    Attributes:
        phi_flat: foot angle with the heel down [rad].
        heel_length: toe-to-heel distance along the sole [m]; it sets the
            heel impulse but not the velocities after the impact.
    """

    phi_flat: float = math.radians(120.0)
    heel_length: float = 0.1
    name: str = "jointed-toe"
    #: the coordinates some mode locks (``phi``: the foot lock of ``flat``)
    lockable: ClassVar[tuple[int, ...]] = (XF, PHI)

    def heel_in_foot(self) -> np.ndarray:
        """Heel position in the foot frame [m] (along, normal to the foot vector)."""
        a = math.pi - self.phi_flat
        return self.heel_length * np.array([math.cos(a), math.sin(a)])

    def heel_height(self, q: np.ndarray) -> float:
        """Height of the heel above the ground [m] (the toe is at z = 0)."""
        return self.heel_length * math.sin(q[PHI] + math.pi - self.phi_flat)

    def initial_mode(self, model: PlanarModel) -> Mode:
        """``toe``: ``x_f`` locked, ``phi`` passive, waiting for the heel strike."""

        def impact(q: np.ndarray, v: np.ndarray) -> Reset:
            return self.impact(model, q, v)

        strike = Event(name="heel_strike", function=self._guard, direction=+1, reset=impact)
        return Mode(name="toe", locked=(XF,), events=(strike,), contact=Contact("toe"))

    def flat_mode(self) -> Mode:
        """``flat``: heel down, foot locked; fixed-base dynamics of the joints."""
        return Mode(name="flat", locked=(XF, PHI), contact=Contact("sole", heel_length=self.heel_length))

    def pinned_coordinates(self) -> dict[int, float]:
        """The toe sits at ``x_f = 0`` [m]."""
        return {XF: 0.0}

    def _guard(self, q: np.ndarray, v: np.ndarray) -> float:
        return float(q[PHI] - self.phi_flat)

    def impact(self, model: PlanarModel, q: np.ndarray, v: np.ndarray) -> Reset:
        """Inelastic heel impact with the toe pin holding: rows ``x_f`` and heel ``z``."""
        q = q.copy()
        q[PHI] = self.phi_flat  # the lock holds the foot on its guard surface
        J_heel = model.foot_point_jacobian(q, self.heel_in_foot())
        J = np.vstack([np.eye(model.nv)[XF], J_heel[1]])
        result = inelastic_impact(model.mass_matrix(q), J, v)
        info = {
            "impulse": {"toe_x": float(result.impulse[0]), "heel_z": float(result.impulse[1])},
            "impulse_unit": "N s",
        }
        return Reset(q=q, v=result.v_plus, mode=self.flat_mode(), info=info)


def _make(resolved: dict) -> JointedToe:
    return JointedToe(phi_flat=math.radians(resolved["phi_flat_deg"]), heel_length=resolved["heel_length"])


#: the registry entry (:mod:`uneven.supports.registry`)
TYPE = SupportType(
    name="jointed-toe",
    summary="the paper's jointed toe: a passive toe pivot until the heel lands, then the foot flat",
    keys={
        "phi_flat_deg": Field("foot angle with the heel down [deg]", default=120.0),
        "heel_length": Field("toe-to-heel distance along the sole [m]", default=0.1, **POSITIVE),
    },
    make=_make,
)
