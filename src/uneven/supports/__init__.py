"""Ground models: which base coordinates are locked or passive, and their events."""

from uneven.supports.base import Event, Mode, Reset, Support
from uneven.supports.jointed_toe import JointedToe
from uneven.supports.rotating_surface import RotatingSurface

__all__ = ["Event", "JointedToe", "Mode", "Reset", "RotatingSurface", "Support"]
