"""Plants: the engines the controller is run against."""

from uneven.simulation.plants.base import Plant, PlantState
from uneven.simulation.plants.pinocchio_plant import PinocchioPlant

__all__ = ["PinocchioPlant", "Plant", "PlantState"]
