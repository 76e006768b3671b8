"""Balance controllers: each maps a state sample to joint torques."""

from uneven.controllers.base import ControlInput, Controller, ControlOutput
from uneven.controllers.com_knee import ComKneeController, ComKneeGains
from uneven.controllers.inertial_coupling import InertialCouplingController, InertialCouplingGains

__all__ = [
    "ComKneeController",
    "ComKneeGains",
    "ControlInput",
    "ControlOutput",
    "Controller",
    "InertialCouplingController",
    "InertialCouplingGains",
]
