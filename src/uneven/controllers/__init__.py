"""Balance controllers: each maps a state sample to joint torques.

What a controller of your own needs (:mod:`uneven.controllers.plugins`) is
here: :class:`ControlInput`, :class:`ControlOutput`, :class:`ControllerContext`,
:class:`ControllerType` and :class:`Field` for its keys.
"""

from uneven.controllers.base import ControlInput, Controller, ControllerContext, ControllerType, ControlOutput
from uneven.controllers.com_knee import ComKneeController, ComKneeGains
from uneven.controllers.inertial_coupling import InertialCouplingController, InertialCouplingGains
from uneven.core.fields import Field

__all__ = [
    "ComKneeController",
    "ComKneeGains",
    "ControlInput",
    "ControlOutput",
    "Controller",
    "ControllerContext",
    "ControllerType",
    "Field",
    "InertialCouplingController",
    "InertialCouplingGains",
]
