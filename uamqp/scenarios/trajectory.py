"""The ``trajectory`` section: the paper's line and circle (Sec. 3) and load picking (Sec.
7.2), each spec building its 3-D path (:meth:`LineSpec.build` ...).
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

import numpy as np
from pydantic import (
    Field,
    model_validator,
)

from uamqp.errors import ParameterError
from uamqp.payload import PayloadParams
from uamqp.scenarios.values import (
    Displacement,
    Duration,
    Length,
    Vec3,
    problems_error,
)
from uamqp.scenarios.values import Spec as _Spec
from uamqp.trajectories.spatial import SpatialTrajectory, circle_3d, line_3d, load_picking_3d

# ---------------------------------------------------------------------------------------------
# trajectories


def _eq13_timing(duration_key: str, duration: float, t_a: float) -> list[tuple[str, str]]:
    if 2.0 * t_a > duration:
        return [("accel_time_s",
                 f"accel_time_s = {t_a!r} s is too long for {duration_key} = {duration!r} s: "
                 f"Eq. 13 needs 2 accel_time_s <= {duration_key}")]
    return []


class LineSpec(_Spec):
    """Sec. 3 task 1: out by ``displacement_m`` in ``half_duration_s``, then back."""

    type: Literal["line"]
    displacement_m: Displacement = (0.10, 0.06)
    half_duration_s: Duration = 2.5
    accel_time_s: Duration = 0.4

    @model_validator(mode="after")
    def _timing(self) -> LineSpec:
        p = _eq13_timing("half_duration_s", self.half_duration_s, self.accel_time_s)
        if p:
            raise problems_error(p)
        return self

    @property
    def duration_s(self) -> float:
        return 2.0 * self.half_duration_s

    def build(self, start: np.ndarray, payload: PayloadParams | None = None,
              gravity_mps2: float = 9.81) -> SpatialTrajectory:
        """The path from the initial EE position ``start`` (3,), m."""
        return line_3d(start, self.displacement_m, T_half=self.half_duration_s,
                       t_a=self.accel_time_s)


class CircleSpec(_Spec):
    """Sec. 3 task 2: one turn of a circle whose top point is the initial EE position."""

    type: Literal["circle"]
    diameter_m: Length = 0.10
    normal: Vec3 = (0.0, -1.0, 0.0)
    direction: Vec3 = (1.0, 0.0, 0.0)
    duration_s: Duration = 5.0
    accel_time_s: Duration = 0.4

    @model_validator(mode="after")
    def _timing(self) -> CircleSpec:
        p = _eq13_timing("duration_s", self.duration_s, self.accel_time_s)
        if p:
            raise problems_error(p)
        return self

    def build(self, start: np.ndarray, payload: PayloadParams | None = None,
              gravity_mps2: float = 9.81) -> SpatialTrajectory:
        """The circle through the initial EE position ``start`` (3,), m."""
        return circle_3d(start, self.normal, self.direction, diameter=self.diameter_m,
                         T=self.duration_s, t_a=self.accel_time_s)


class LoadPickingSpec(_Spec):
    """Sec. 7.2 load picking: reach, rest and grasp, lift slowly, return fast."""

    type: Literal["load_picking"]
    displacement_m: Displacement = (0.08, -0.12)
    forward_duration_s: Duration = 1.5
    rest_until_s: Duration = 2.0
    contact_free_s: Duration = 7.0
    end_s: Duration = 12.0
    accel_time_s: Duration = 0.4

    @model_validator(mode="after")
    def _timing(self) -> LoadPickingSpec:
        t_a = self.accel_time_s
        p = _eq13_timing("forward_duration_s", self.forward_duration_s, t_a)
        if not self.displacement_m[-1] < 0.0:
            p.append(("displacement_m",
                      f"{list(self.displacement_m)} has dz >= 0: the grasp point must be below "
                      f"the start (dz < 0) so that the return leg lifts the load"))
        if self.rest_until_s < self.forward_duration_s:
            p.append(("rest_until_s", f"{self.rest_until_s!r} s must be >= forward_duration_s "
                      f"= {self.forward_duration_s!r} s"))
        if self.contact_free_s < self.rest_until_s + t_a:
            p.append(("contact_free_s", f"{self.contact_free_s!r} s must be >= rest_until_s + "
                      f"accel_time_s = {self.rest_until_s + t_a!r} s"))
        if self.end_s < self.contact_free_s + 2.0 * t_a:
            p.append(("end_s", f"{self.end_s!r} s must be >= contact_free_s + 2 accel_time_s "
                      f"= {self.contact_free_s + 2.0 * t_a!r} s"))
        if p:
            raise problems_error(p)
        return self

    @property
    def duration_s(self) -> float:
        return self.end_s

    def build(self, start: np.ndarray, payload: PayloadParams | None = None,
              gravity_mps2: float = 9.81) -> SpatialTrajectory:
        """The path from the initial EE position ``start`` (3,), m: grasp at
        ``payload.grasp_time_s``, lift by the support spring's deflection m_c g / k_S."""
        if payload is None:  # excluded by the scenario's validation
            raise ParameterError("payload", None, "a payload for trajectory 'load_picking'")
        return load_picking_3d(
            start, self.displacement_m, T_forward=self.forward_duration_s,
            t_rest_end=self.rest_until_s, t_grasp=payload.grasp_time_s,
            t_contact_free=self.contact_free_s, t_fast_end=self.end_s, t_a=self.accel_time_s,
            lift_m=payload.spring_deflection_m(gravity_mps2))


TrajectorySpec = Annotated[
    Union[LineSpec, CircleSpec, LoadPickingSpec],  # noqa: UP007 (discriminated union)
    Field(discriminator="type"),
]
TRAJECTORY_TYPES: dict[str, type[_Spec]] = {
    "line": LineSpec, "circle": CircleSpec, "load_picking": LoadPickingSpec,
}
