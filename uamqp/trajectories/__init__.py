"""End-effector reference trajectories of the paper (Sec. 3 and Sec. 7.2), x-z plane, z up."""

from uamqp.trajectories.base import Trajectory, TrajectorySample
from uamqp.trajectories.circle import CircleTrajectory
from uamqp.trajectories.line import LineTrajectory
from uamqp.trajectories.load_picking import LoadPickingTrajectory
from uamqp.trajectories.profiles import (
    smooth_ramp,
    smooth_ramp_many,
    smooth_trapezoid,
    smooth_trapezoid_many,
)

__all__ = [
    "CircleTrajectory",
    "LineTrajectory",
    "LoadPickingTrajectory",
    "Trajectory",
    "TrajectorySample",
    "smooth_ramp",
    "smooth_ramp_many",
    "smooth_trapezoid",
    "smooth_trapezoid_many",
]
