"""Independent dynamic validation of joint trajectories (the role ADAMS plays in the paper),
for any robot model, free flyer or planar base (:mod:`uamqp.simulation.validation`)."""

from uamqp.simulation.result import SimulationResult
from uamqp.simulation.validation import SimulationSettings, ValidationSimulator

__all__ = ["SimulationResult", "SimulationSettings", "ValidationSimulator"]
