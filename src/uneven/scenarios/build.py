"""Building the objects of a run (model, support, controller, initial state) from a validated scenario."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uneven.controllers.base import Controller, ControllerContext
from uneven.controllers.registry import controller_type
from uneven.core.errors import InputError
from uneven.disturbances import support_motion
from uneven.disturbances.measured import active, controller_robot, pushes, wrap
from uneven.disturbances.push import Push
from uneven.model.planar import NB, PHI, XF, PlanarModel
from uneven.scenarios.schema import Scenario
from uneven.simulation.falls import FallCriteria
from uneven.simulation.simulate import JointLimits
from uneven.supports.base import Mode, Support
from uneven.supports.registry import make_support


@dataclass(frozen=True)
class Setup:
    """Everything :func:`uneven.simulation.simulate.simulate` needs, built from a scenario."""

    model: PlanarModel
    support: Support
    controller: Controller
    q0: np.ndarray
    v0: np.ndarray
    mode0: Mode
    limits: JointLimits
    falls: FallCriteria | None = None
    #: external forces on the links (``push`` disturbances), applied by the plants; None: none
    pushes: tuple[Push, ...] | None = None
    #: the prescribed motion of the support (``support-motion`` disturbances); None: at rest
    support_motion: support_motion.SupportMotion | None = None


def make_controller(resolved: dict[str, Any], context: ControllerContext) -> Controller:
    """The controller object of a resolved ``[controller]`` table (through the registry; its type is canonical).

    Raises:
        InputError: the controller type does not serve the kind of model the scenario has.
    """
    kind = controller_type(resolved["type"])
    model_kind = getattr(context.model, "kind", "planar")
    if model_kind not in kind.models:
        raise InputError(
            "controller.type", "controller.type", resolved["type"], f"a controller for {model_kind} models"
        )
    return kind.make(resolved, context)


def build(scenario: Scenario) -> Setup:
    """Model, support, controller and initial state of a scenario."""
    from uneven.model.planar_posture import solve_posture

    model = PlanarModel(scenario.robot)
    support = make_support(scenario.resolved["support"])
    init = scenario.resolved["initial"]
    q0 = np.zeros(model.nv)
    for i, value in support.pinned_coordinates().items():
        q0[i] = value
    q0[PHI] = math.radians(init["phi_deg"])
    q0[NB:] = np.radians(init["theta_deg"])
    if "solve" in init:
        q0 = solve_posture(model, q0, init["solve"], where=f"{scenario.label}: initial.solve")
    v0 = np.zeros(model.nv)
    v0[PHI] = math.radians(init["dphi_deg_s"])
    v0[NB:] = np.radians(init["dtheta_deg_s"])
    v0[XF] = 0.0
    mode0 = support.initial_mode(model)
    disturbance = scenario.resolved.get("disturbance", [])
    step = scenario.control_period / scenario.resolved["substeps"]
    motion = support_motion.make(active(disturbance), support, step)
    q_start, v_start = (q0, v0) if motion is None else motion.initial(q0, v0, mode0)  # moving with the support
    falls = FallCriteria.from_resolved(
        scenario.resolved["failure"],
        [j.torque_limit for j in scenario.robot.joints],
        [j.name for j in scenario.robot.joints],
    )
    # the controller believes in its own robot (model-error) and sees the measured state (floor frame,
    # sensor noise, delay)
    robot = controller_robot(disturbance, scenario.robot)
    cmodel = model if robot is scenario.robot else PlanarModel(robot)
    context = ControllerContext(robot, cmodel, q0, scenario.resolved["support"], scenario.control_period, falls)
    controller = make_controller(scenario.resolved["controller"], context)
    return Setup(
        model=model,
        support=support,
        controller=wrap(controller, disturbance, robot, model.n_joints, scenario.control_period, motion),
        q0=q_start,
        v0=v_start,
        mode0=mode0,
        limits=JointLimits.from_model(model),
        falls=falls,
        pushes=pushes(disturbance, scenario.robot),
        support_motion=motion,
    )
