"""Plants: the engines the controller is run against."""

from uneven.plants.base import Plant, PlantState
from uneven.plants.pinocchio_plant import PinocchioPlant

__all__ = ["PinocchioPlant", "Plant", "PlantState"]
