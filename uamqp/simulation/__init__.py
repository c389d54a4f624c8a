"""Independent dynamic validation of joint trajectories (the role ADAMS plays in the paper):
the planar simulator and the 3-D one (any RobotModel, free flyer or planar base)."""

from uamqp.simulation.result import SimulationResult
from uamqp.simulation.spatial import SpatialValidationSimulator
from uamqp.simulation.spatial_result import SpatialSimulationResult
from uamqp.simulation.validation import SimulationSettings, ValidationSimulator

__all__ = ["SimulationResult", "SimulationSettings", "SpatialSimulationResult",
           "SpatialValidationSimulator", "ValidationSimulator"]
