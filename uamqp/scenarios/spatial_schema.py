"""Scenario sections of the spatial core: robot models from URDF, from a UAV plus an arm,
from example-robot-data or from a parametric 3-D arm; the EE task; joint-limit overrides.

These specs only describe and range-check the file; :mod:`uamqp.scenarios.robots` builds the
:class:`~uamqp.robot.model.RobotModel` from them.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from uamqp.scenarios.values import (
    Inertia3,
    Mass,
    NonNegative,
    Offset,
    Rate,
    Spec,
    Vec3,
    diagonal,
    problems_error,
)

AXES = ("roll", "pitch", "yaw")


class MountSpec(Spec):
    """Pose of the arm's base on the UAV's root link: translation (m) and roll-pitch-yaw (rad)."""

    xyz_m: Vec3 = (0.0, 0.0, 0.0)
    rpy_rad: Vec3 = (0.0, 0.0, 0.0)


class JointLimitSpec(Spec):
    """Override of one arm joint's limits (rad or m; rad/s or m/s). Omitted keys keep the
    model's value."""

    q_min: Offset | None = None
    q_max: Offset | None = None
    dq_max: Rate | None = None

    def overrides(self) -> dict[str, float]:
        return {k: v for k, v in self.model_dump().items() if v is not None}


class ArmLinkSpec(Spec):
    """One link of a parametric 3-D arm (see :class:`~uamqp.robot.parametric.LinkSpec3D`)."""

    joint_type: Literal["revolute", "prismatic"] = "revolute"
    axis: Vec3 = (0.0, -1.0, 0.0)
    offset_xyz_m: Vec3 = (0.0, 0.0, 0.0)
    offset_rpy_rad: Vec3 = (0.0, 0.0, 0.0)
    mass_kg: Mass = 1.0
    com_xyz_m: Vec3 = (0.0, 0.0, -0.065)
    inertia_kgm2: Inertia3 = diagonal(6e-4, 6e-4, 6e-4)
    q_min: Offset = -2.9
    q_max: Offset = 2.9
    dq_max: Rate = 4.0

    @model_validator(mode="before")
    @classmethod
    def _prismatic_limits(cls, data):
        """A prismatic joint's limits are lengths: the revolute defaults do not apply."""
        if isinstance(data, dict) and data.get("joint_type") == "prismatic":
            missing = [k for k in ("q_min", "q_max", "dq_max") if k not in data]
            if missing:
                raise problems_error([("", f"a prismatic joint needs explicit limits "
                                       f"q_min, q_max (m) and dq_max (m/s); missing: "
                                       f"{', '.join(missing)} (the defaults +-2.9, 4 are "
                                       "for revolute joints, rad and rad/s)")])
        return data

    @model_validator(mode="after")
    def _limits(self) -> ArmLinkSpec:
        if not self.q_min < self.q_max:
            raise problems_error([("q_min", f"q_min = {self.q_min!r} must be < q_max = "
                                   f"{self.q_max!r}")])
        if all(a == 0.0 for a in self.axis):
            raise problems_error([("axis", "the joint axis must be a non-zero 3-vector")])
        return self


class CounterweightSpec(Spec):
    """A moving counterweight hung from the UAV body (Sec. 8): by default a 1 kg mass on a
    prismatic rail along the body x axis through the UAV CoG, +-0.2 m, 1 m/s. It becomes the
    last arm coordinate (m), starts at 0 (``initial.q_rad`` lists the arm joints only) and can
    shift the system CoG without moving the EE."""

    joint_type: Literal["revolute", "prismatic"] = "prismatic"
    axis: Vec3 = (1.0, 0.0, 0.0)
    offset_xyz_m: Vec3 = (0.0, 0.0, 0.0)
    mass_kg: Mass = 1.0
    com_xyz_m: Vec3 = (0.0, 0.0, 0.0)
    inertia_kgm2: Inertia3 = diagonal(1e-4, 1e-4, 1e-4)
    q_min: Offset = -0.2
    q_max: Offset = 0.2
    dq_max: Rate = 1.0

    @model_validator(mode="after")
    def _limits(self) -> CounterweightSpec:
        if not self.q_min < self.q_max:
            raise problems_error([("q_min", f"q_min = {self.q_min!r} must be < q_max = "
                                   f"{self.q_max!r}")])
        return self


class TaskSpec(Spec):
    """The EE task and the zero-reaction-torque rows of the spatial core.

    position_axes: world axes of the EE position task (any non-empty subset of "xyz");
    orientation: also hold the EE orientation at its initial value (3 angular rows);
    zero_torque_axes: UAV body axes of the zero-reaction-torque rows (egj, QP).
    """

    position_axes: Annotated[str, Field(pattern=r"^[xyz]{0,3}$")] = "xyz"
    orientation: bool = False
    zero_torque_axes: tuple[Literal["roll", "pitch", "yaw"], ...] = AXES

    @model_validator(mode="after")
    def _unique(self) -> TaskSpec:
        ax = self.position_axes
        if len(set(ax)) != len(ax):
            raise problems_error([("position_axes", f"{ax!r} repeats an axis")])
        if not ax and not self.orientation:
            raise problems_error([("position_axes", "'' leaves no EE task: give axes among "
                                   "x, y, z or set orientation: true")])
        if len(set(self.zero_torque_axes)) != len(self.zero_torque_axes):
            raise problems_error([("zero_torque_axes", f"{list(self.zero_torque_axes)} "
                                   "repeats an axis")])
        return self


__all__ = ["AXES", "ArmLinkSpec", "CounterweightSpec", "JointLimitSpec", "MountSpec",
           "NonNegative", "TaskSpec"]
