"""What ``uneven`` knows about the spatial robots of ``example-robot-data``: their sole frames and rectangles.

A scenario's ``[robot]`` table may leave ``feet`` and ``soles`` out for these
robots. Where the URDF's foot collision is a mesh, the rectangle is the
footprint of that mesh (its vertices within 2 mm of its lowest point, in the
sole frame), measured once from the mesh ``example-robot-data`` 5.0 ships:
Talos ``talos_data/meshes/v2/ankle_X_collision.stl`` (x -0.1077 .. 0.0965 m,
y -0.0620 .. 0.0621 m, rounded inwards to the millimetre); iCub
``icub_simple_collision_l_foot.dae`` (Y-up, x -0.0293 .. 0.1272 m,
y -0.0299 .. 0.0310 m). G1's feet carry four collision spheres each, from
which :mod:`uneven.model.spatial.feet` reads the sole. Romeo's foot meshes
have node transforms this reader does not apply: give its ``soles``.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Preset:
    """Defaults for one robot.

    Attributes:
        feet: left and right sole frames.
        soles: per sole frame, ``[x_min, x_max, y_min, y_max]`` [m] where the URDF has no boxes or spheres.
        posture: the reference posture: an SRDF name, or ``{joint: rad}`` over the neutral configuration.
    """

    feet: tuple[str, str]
    soles: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)
    posture: str | dict[str, float] | None = None


TALOS_SOLE = (-0.107, 0.096, -0.062, 0.062)
ICUB_SOLE = (-0.029, 0.127, -0.029, 0.031)

PRESETS: dict[str, Preset] = {
    "example-robot-data:talos": Preset(
        ("left_sole_link", "right_sole_link"), {"left_sole_link": TALOS_SOLE, "right_sole_link": TALOS_SOLE}
    ),
    "example-robot-data:g1": Preset(
        ("left_ankle_roll_link", "right_ankle_roll_link"),
        posture={
            "left_hip_pitch_joint": -0.2,
            "left_knee_joint": 0.4,
            "left_ankle_pitch_joint": -0.2,
            "right_hip_pitch_joint": -0.2,
            "right_knee_joint": 0.4,
            "right_ankle_pitch_joint": -0.2,
        },
    ),
    "example-robot-data:icub": Preset(
        ("l_sole", "r_sole"), {"l_sole": ICUB_SOLE, "r_sole": (ICUB_SOLE[0], ICUB_SOLE[1], -0.031, 0.029)}
    ),
    "example-robot-data:romeo": Preset(("l_sole", "r_sole")),
}
