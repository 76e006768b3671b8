"""The scenario key registry: every section's keys with units, defaults and ranges.

Keys in SI units are bare; angle keys for people carry ``_deg`` (or ``_deg_s``
for angular velocities). Every key, its unit and its default is listed in
:data:`SCHEMA` (``uneven keys`` prints it).
"""

from __future__ import annotations

from uneven.controllers.registry import CONTROLLER_TYPES
from uneven.controllers.spatial_registry import SPATIAL_CONTROLLER_TYPES
from uneven.core.fields import N_JOINTS, N_JOINTS_MINUS_1, NONNEG, POSITIVE, REQUIRED, Field, FieldProblem  # noqa: F401
from uneven.core.list_fields import ListField, TableField
from uneven.disturbances.registry import DISTURBANCE_TYPES
from uneven.simulation.engine import ENGINES
from uneven.simulation.metrics import RECOVERY_DEFAULTS
from uneven.supports.registry import SUPPORT_TYPES

#: defaults of the size guards max_samples and max_steps [-]
MAX_SAMPLES = 250_000


MAX_STEPS = 10_000_000


PLANTS = ["pinocchio", "mujoco"]


TOP = {
    "name": Field("scenario name", "text"),
    "model": Field(
        "the robot model: planar (a sagittal chain on one contact, the paper's) or spatial (a whole URDF robot "
        "with a floating base on a board, its toes or a deck)",
        "choice",
        default="planar",
        options=("planar", "spatial"),
    ),
    "description": Field("one line on what the scenario shows", "string", default=""),
    "robot": Field(
        "built-in robot name, path to a robot TOML file, or a URDF table "
        "{ urdf = PATH or 'example-robot-data:NAME', contact = FRAME, joints = [J1, ...], lock = { J = rad }, "
        "name = NAME } (paths relative to the scenario file)",
        "robot",
    ),
    "duration": Field("simulated time [s]; a whole number of control periods", **POSITIVE),
    "control_period": Field("control period; the torque is held over it [s]", default=0.002, **POSITIVE),
    "substeps": Field(
        "RK4 steps per control period [-] (10: states within 3e-10 of 64 steps on the built-in scenarios)",
        "integer",
        default=10,
        low=1,
    ),
    "plant": Field("engine that integrates the robot", "choice", default="pinocchio", options=tuple(PLANTS)),
    "engine": Field(
        "closed loop of the pinocchio plant: compiled (C++) or python (reference) "
        "(default: compiled where it is built and can run the scenario)",
        "choice",
        default=None,
        options=ENGINES,
    ),
    "max_samples": Field(
        "size guard: most control samples a run may have, duration / control_period + 1 [-] "
        "(each takes about 1 kB of memory and 0.3 kB of timeseries.csv)",
        "integer",
        default=MAX_SAMPLES,
        low=1,
    ),
    "max_steps": Field(
        "size guard: most integration steps a run may take, periods x substeps "
        "(x control_period / contact.timestep on MuJoCo's real contact) [-] (about 1e5 per second of wall time)",
        "integer",
        default=MAX_STEPS,
        low=1,
    ),
}


ROBOT_OPTIONS = {
    "foot_massless": Field("neglect the foot's mass and inertia (default: the robot file's)", "bool", default=None),
    "torque_limits": Field(
        "per-joint torque limit [N m]; inf = unlimited (default: the robot file's)",
        "joints",
        default=None,
        allow_inf=True,
        **POSITIVE,
    ),
    "angle_lower_deg": Field(
        "per-joint lower angle limit [deg]; -inf = none (default: the robot file's)",
        "joints",
        default=None,
        allow_inf=True,
    ),
    "angle_upper_deg": Field(
        "per-joint upper angle limit [deg]; inf = none (default: the robot file's)",
        "joints",
        default=None,
        allow_inf=True,
    ),
}


SUPPORTS: dict[str, dict[str, Field]] = {name: t.keys for name, t in SUPPORT_TYPES.items() if t.model == "planar"}
#: the spatial supports (model = "spatial")
SPATIAL_SUPPORTS: dict[str, dict[str, Field]] = {
    name: t.keys for name, t in SUPPORT_TYPES.items() if t.model == "spatial"
}


CONTROLLERS: dict[str, dict[str, Field]] = {name: t.keys for name, t in CONTROLLER_TYPES.items()}


#: [[disturbance]] tables (any number), by type
DISTURBANCES: dict[str, dict[str, Field]] = {name: t.keys for name, t in DISTURBANCE_TYPES.items()}


INITIAL = {
    "phi_deg": Field("initial foot angle phi [deg]"),
    "theta_deg": Field("initial joint angles (guesses for the solved ones) [deg]", "joints"),
    "dphi_deg_s": Field("initial foot angular velocity [deg/s]", default=0.0),
    "dtheta_deg_s": Field("initial joint velocities [deg/s] (default: zeros)", "joints", default=None),
}


SOLVE_KEYS = {"free", "com_x", "link_angles_deg"}


#: [contact]: MuJoCo's real-contact scene (plant = "mujoco", model = "real"); ignored by the ideal supports
CONTACT = {
    "model": Field(
        "support on the mujoco plant: ideal joints/locks, or real contact",
        "choice",
        default="ideal",
        options=("ideal", "real"),
    ),
    "friction": Field("Coulomb friction coefficient of every contact pair [-]", default=0.8, **POSITIVE),
    "solref_timeconst": Field(
        "contact softness: MuJoCo solref time constant [s]; >= 2 timestep", default=0.005, **POSITIVE
    ),
    "solref_dampratio": Field("contact damping: MuJoCo solref damping ratio [-]", default=1.0, **POSITIVE),
    "timestep": Field("mj_step time step [s]; a whole fraction of control_period", default=0.0002, **POSITIVE),
    "integrator": Field(
        "MuJoCo integrator of the real-contact scene",
        "choice",
        default="implicitfast",
        options=("implicitfast", "Euler", "RK4"),
    ),
    "sole_thickness": Field("rigid sole thickness [m]", default=0.005, **POSITIVE),
    "sole_length": Field("rocking board: sole length, centred on the contact [m]", default=0.1, **POSITIVE),
    "board_length": Field("rocking board: board length, hinged at its top-face centre [m]", default=0.4, **POSITIVE),
    "board_thickness": Field("rocking board: board thickness [m]", default=0.02, **POSITIVE),
    "board_mass": Field("rocking board: board mass [kg]", default=0.2, **POSITIVE),
    "step_height": Field(
        "step edge: ground under the heel below the step top, = heel block height [m]", default=0.02, **NONNEG
    ),
    "toe_to_edge": Field("step edge: step top behind the toe, toe to the step's edge [m]", default=0.01, **NONNEG),
    "heel_block_length": Field("step edge: length of the heel block along the sole [m]", default=0.02, **POSITIVE),
}


#: [failure]: physical failure criteria checked at every control sample (uneven.simulation.falls)
FAILURE = {
    "enabled": Field("check the failure criteria below at every control sample", "bool", default=True),
    "phi_min_deg": Field(
        "fell when the foot angle phi < this [deg] (0: the ankle at the contact's level); -inf: never",
        default=0.0,
        allow_inf=True,
    ),
    "phi_max_deg": Field("fell when the foot angle phi > this [deg]; inf: never", default=180.0, allow_inf=True),
    "com_height_fraction": Field(
        "fell when the CoM height above the contact < this x its initial height [-] (0: only below the contact)",
        default=0.5,
        low=0.0,
        high=1.0,
    ),
    "max_joint_speed": Field(
        "fell when some |joint velocity| > this [rad/s]; inf: never", default=50.0, allow_inf=True, **POSITIVE
    ),
    "max_torque": Field(
        "fell when |torque| > this on a joint with no torque limit [N m]; inf: never "
        "(default: 10 M g L, M the robot's mass, L its links' lengths summed, g = 9.81 m/s^2)",
        default=None,
        allow_inf=True,
        **POSITIVE,
    ),
    "min_normal_force": Field(
        "fell when a passive contact's normal force (pivot, toe, or the flat foot's toe or heel) < this [N]: "
        "the ideal contact would pull; -inf: never",
        default=0.0,
        allow_inf=True,
    ),
    "mu": Field(
        "friction coefficient of the passive contacts: fell when |F_t| > mu F_n (the contact would slip) [-]; "
        "inf: never",
        default=1.0,
        allow_inf=True,
        **NONNEG,
    ),
    "sole_cop": Field(
        "on the flat foot, also fell when the toe's or the heel's own normal force < min_normal_force (the centre "
        "of pressure leaves the sole, the foot would tip); off: the foot lock holds an unloaded heel",
        "bool",
        default=False,
    ),
}


#: [recovery]: what "recovered" requires of a completed run (uneven.simulation.metrics)
RECOVERY = {
    "x_g_tolerance": Field(
        "final |x_g - x_gd| at most this [m]", default=RECOVERY_DEFAULTS["x_g_tolerance"], allow_inf=True, **NONNEG
    ),
    "phi_tolerance_deg": Field(
        "final |phi - phi_d| at most this, if the controller has a foot-angle target [deg]",
        default=RECOVERY_DEFAULTS["phi_tolerance_deg"],
        allow_inf=True,
        **NONNEG,
    ),
    "joint_speed": Field(
        "final max |joint velocity| at most this [rad/s]",
        default=RECOVERY_DEFAULTS["joint_speed"],
        allow_inf=True,
        **NONNEG,
    ),
    "torque_change": Field(
        "max over joints of (max - min applied torque over the last window) at most this [N m]",
        default=RECOVERY_DEFAULTS["torque_change"],
        allow_inf=True,
        **NONNEG,
    ),
    "window": Field(
        "the end of the run over which torque_change (and steady torques) are taken [s]",
        default=RECOVERY_DEFAULTS["window"],
        **POSITIVE,
    ),
    "com_height_fraction": Field(
        "final CoM height above the contact within this fraction of its initial height [-] (standing, not crouched)",
        default=RECOVERY_DEFAULTS["com_height_fraction"],
        allow_inf=True,
        **NONNEG,
    ),
    "limit_margin_deg": Field(
        "no final joint angle within this of its range limit [deg] (0: only a joint beyond its range fails)",
        default=RECOVERY_DEFAULTS["limit_margin_deg"],
        **NONNEG,
    ),
    "posture_tolerance_deg": Field(
        "every final joint angle within this of the controller's nominal posture [deg] (the initial joint angles; "
        "the knee at its target for com-knee)",
        default=RECOVERY_DEFAULTS["posture_tolerance_deg"],
        allow_inf=True,
        **NONNEG,
    ),
}


#: model = "spatial": [robot], a whole URDF with a floating base (uneven.model.spatial)
SPATIAL_ROBOT = {
    "urdf": Field(
        "URDF file (relative to the scenario file) or 'example-robot-data:NAME' (talos, g1, icub, romeo...)", "string"
    ),
    "feet": TableField(
        "the sole frames { left = FRAME, right = FRAME }: z normal out of the sole, origin on it "
        "(default for talos, g1, icub, romeo)",
        default=None,
    ),
    "soles": TableField(
        "per sole frame its rectangle [x_min, x_max, y_min, y_max] [m] (default: the URDF's collision boxes "
        "or spheres under it, or the robot's known footprint)",
        default=None,
    ),
    "lock": TableField(
        "joints removed from the model: a list (held at the posture's values) or { JOINT = rad }",
        default=[],
        lists=True,
    ),
    "posture": Field(
        "reference posture: an SRDF group state (default: the robot's, e.g. half_sitting) or { JOINT = rad }",
        "robot",
        default=None,
    ),
    "name": Field("label for outputs (default: the URDF's robot name)", "string", default=None),
}
#: model = "spatial": [controller] types and their keys
SPATIAL_CONTROLLERS: dict[str, dict[str, Field]] = {name: dict(t.keys) for name, t in SPATIAL_CONTROLLER_TYPES.items()}
#: model = "spatial": [initial]
SPATIAL_INITIAL = {
    "com": ListField(
        "the CoM's x, y in the support's top frame to solve the posture for [m] (default: over the feet's "
        "midpoint; toes: over the middle of the toe lines)",
        default=None,
    ),
}
#: model = "spatial": [failure]
SPATIAL_FAILURE = {
    "enabled": Field("check the failure criteria below at every control sample", "bool", default=True),
    "normal_force": Field("fell when a foot's normal force < 0 N (it lifts)", "bool", default=True),
    "friction": Field("fell when a foot's tangential force > mu x its normal force (it slips)", "bool", default=True),
    "cop": Field("fell when a foot's centre of pressure leaves its sole (it tips)", "bool", default=True),
    "com_height_fraction": Field(
        "fell when the CoM height above the support's top < this x its initial height [-]",
        default=0.5,
        low=0.0,
        high=1.0,
    ),
    "max_joint_speed": Field(
        "fell when some |joint velocity| > this [rad/s]; inf: never", default=50.0, allow_inf=True, **POSITIVE
    ),
    "max_torque": Field(
        "fell when |torque| > this on any joint [N m]; inf: never (default: 10 M g h, M the robot's mass, h its "
        "initial CoM height above the support's top, g = 9.81 m/s^2)",
        default=None,
        allow_inf=True,
        **POSITIVE,
    ),
}
#: model = "spatial": a [[disturbance]] table with type = "push"
SPATIAL_PUSH = {
    "frame": Field("the frame of the robot the force acts at (its origin), e.g. base_link or left_sole", "string"),
    "force": ListField("the force in world axes [N]", count=3),
    "start": Field("when it starts [s]", default=0.0, **NONNEG),
    "duration": Field("how long it lasts [s]", **POSITIVE),
}
#: model = "spatial": a deck motion table (support.x, .y, .roll_deg, .pitch_deg)
DECK_MOTION = {
    "shape": Field("'sine', 'ramp' or 'csv'", "choice", default=REQUIRED, options=("sine", "ramp", "csv")),
    "amplitude": Field("sine amplitude [m, or deg for roll_deg / pitch_deg]", default=None),
    "frequency": Field("sine frequency [Hz]; s(t) = A [sin(2 pi f t + phase) - sin(phase)]", default=None, **NONNEG),
    "phase_deg": Field("sine phase [deg]", default=0.0),
    "rate": Field("ramp rate [m/s or deg/s]; s(t) = rate t", default=None),
    "file": Field(
        "csv: header t,value; t [s] increasing, value [m or deg]; relative to the scenario file", "string", default=None
    ),
}

#: every section: (dotted prefix, fields); the per-type sections are listed by type
SCHEMA: dict[str, dict[str, Field]] = {
    "": TOP,
    "robot_options": ROBOT_OPTIONS,
    **{f"support (type = {k!r})": v for k, v in SUPPORTS.items()},
    **{f"controller (type = {k!r})": v for k, v in CONTROLLERS.items()},
    **{f"disturbance (type = {k!r})": v for k, v in DISTURBANCES.items()},
    "initial": INITIAL,
    "contact": CONTACT,
    "failure": FAILURE,
    "recovery": RECOVERY,
    "robot (model = 'spatial')": SPATIAL_ROBOT,
    **{f"support (model = 'spatial', type = {k!r})": v for k, v in SPATIAL_SUPPORTS.items()},
    "support.x | .y | .roll_deg | .pitch_deg (type = 'deck')": DECK_MOTION,
    **{f"controller (model = 'spatial', type = {k!r})": v for k, v in SPATIAL_CONTROLLERS.items()},
    "disturbance (model = 'spatial', type = 'push')": SPATIAL_PUSH,
    "initial (model = 'spatial')": SPATIAL_INITIAL,
    "failure (model = 'spatial')": SPATIAL_FAILURE,
}
