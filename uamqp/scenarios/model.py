"""The ``model`` section of a scenario: the Table 1 robot (``n_joints``, ``links``), a URDF,
a UAV URDF plus an arm URDF, an example robot or a parametric 3-D ``arm``; joint-limit
overrides; a counterweight. :meth:`ModelSpec.build` makes the
:class:`~uamqp.robot.model.RobotModel`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import (
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from uamqp.robot.table1 import LinkParams, UamParams
from uamqp.scenarios.values import (
    MAX_JOINTS,
    Angle,
    Finite,
    Gravity,
    Inertia,
    Inertia3,
    Int,
    Length,
    Mass,
    Offset,
    Rate,
    Spec,
    Vec3,
    diagonal,
    problems_error,
)
from uamqp.scenarios.values import Spec as _Spec

if TYPE_CHECKING:  # the schema needs no Pinocchio; building the robot does
    from uamqp.robot.model import RobotModel


class MountSpec(Spec):
    """Pose of the arm's base on the UAV's root link: translation (m) and roll-pitch-yaw (rad)."""

    xyz_m: Vec3 = (0.0, 0.0, 0.0)
    rpy_rad: Vec3 = (0.0, 0.0, 0.0)


class JointLimitSpec(Spec):
    """Override of one arm joint's limits (rad or m; rad/s or m/s; effort N m or N). Omitted
    keys keep the model's value."""

    q_min: Offset | None = None
    q_max: Offset | None = None
    dq_max: Rate | None = None
    effort_Nm: Annotated[Finite, Field(gt=0.0, le=1e5)] | None = None  # N m (N: prismatic)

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
    def _prismatic_limits(cls, data: Any) -> Any:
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




# Table 1 defaults live in uamqp.robot.table1 only; the schema reads them from there.
_LINK = LinkParams()
_UAM = UamParams()


# ---------------------------------------------------------------------------------------------
# model


class LinkSpec(_Spec):
    """One arm link (Table 1 defaults), see :class:`~uamqp.robot.table1.LinkParams`."""

    mass_kg: Mass = _LINK.mass_kg
    inertia_kgm2: Inertia = _LINK.inertia_kgm2
    length_m: Length = _LINK.length_m
    com_m: Offset = _LINK.com_m
    q_min_rad: Angle = _LINK.q_min_rad
    q_max_rad: Angle = _LINK.q_max_rad
    dq_max_rad_s: Rate = _LINK.dq_max_rad_s

    @model_validator(mode="after")
    def _limits(self) -> LinkSpec:
        if self.q_min_rad >= self.q_max_rad:
            raise problems_error([(
                "q_min_rad",
                f"q_min_rad = {self.q_min_rad!r} must be < q_max_rad = {self.q_max_rad!r}",
            )])
        return self

    def params(self) -> LinkParams:
        return LinkParams(**self.model_dump())


SPATIAL_SOURCES = ("urdf", "uav_urdf", "example_robot", "arm")
TABLE1_KEYS = ("n_joints", "links", "mount_x_m", "mount_z_m")
TABLE1_FIELDS = ("n_joints", "links", "uav_mass_kg", "uav_inertia_kgm2", "mount_x_m",
                  "mount_z_m", "gravity_mps2")


class ModelSpec(_Spec):
    """The robot. Either the paper's Table 1 UAM (``n_joints``, ``links``: planar links, on a
    ``planar`` base or a ``free_flyer``) or a spatial model from exactly one source:
    ``urdf`` (+ ``ee_frame``), ``uav_urdf`` + ``arm_urdf`` + ``mount`` (+ ``ee_frame``),
    ``example_robot`` (a robot of the example-robot-data wheel) or ``arm`` (a parametric 3-D
    chain). ``links`` defaults to ``n_joints`` Table 1 links. Relative paths are relative to
    the scenario file."""

    n_joints: Annotated[Int | None, Field(ge=1, le=MAX_JOINTS)] = 3
    links: Annotated[tuple[LinkSpec, ...] | None,
                     Field(validate_default=True, max_length=MAX_JOINTS)] = None
    uav_mass_kg: Mass = _UAM.uav_mass_kg
    uav_inertia_kgm2: Inertia = _UAM.uav_inertia_kgm2
    uav_inertia_matrix_kgm2: Inertia3 | None = None
    mount_x_m: Offset = _UAM.mount_x_m
    mount_z_m: Offset = _UAM.mount_z_m
    gravity_mps2: Gravity = _UAM.gravity_mps2
    base: Literal["planar", "free_flyer"] | None = None
    urdf: Annotated[str, Field(min_length=1)] | None = None
    uav_urdf: Annotated[str, Field(min_length=1)] | None = None
    arm_urdf: Annotated[str, Field(min_length=1)] | None = None
    mount: MountSpec | None = None
    example_robot: Annotated[str, Field(min_length=1)] | None = None
    arm: Annotated[tuple[ArmLinkSpec, ...],
                   Field(min_length=1, max_length=MAX_JOINTS)] | None = None
    ee_xyz_m: Vec3 | None = None
    ee_frame: Annotated[str, Field(min_length=1)] | None = None
    joint_limits: dict[str, JointLimitSpec] | None = None
    counterweight: CounterweightSpec | None = None

    @model_validator(mode="before")
    @classmethod
    def _one_source(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        given = [k for k in SPATIAL_SOURCES if data.get(k) is not None]
        if not given:
            return data
        p = []
        if len(given) > 1:
            p.append(("", f"give exactly one model source, not {', '.join(given)}"))
        for k in TABLE1_KEYS:
            if k in data:
                p.append((k, f"{k!r} describes the Table 1 model; a model from {given[0]!r} "
                          "takes its arm from there"))
        if p:
            raise problems_error(p)
        return {**data, "n_joints": None}

    @field_validator("links", mode="after")
    @classmethod
    def _fill_links(cls, links: tuple[LinkSpec, ...] | None, info: ValidationInfo
                    ) -> tuple[LinkSpec, ...] | None:
        n = info.data.get("n_joints")
        if n is None:  # a spatial source, or n_joints itself is invalid and reported
            return links
        if links is None:
            return (LinkSpec(),) * n
        if len(links) != n:
            raise problems_error([(
                "",
                f"{len(links)} links given but n_joints = {n}: give exactly n_joints links "
                f"or omit 'links' for {n} Table 1 links",
            )])
        return links

    @model_validator(mode="after")
    def _consistent(self) -> ModelSpec:
        p: list[tuple[str, str]] = []
        src = self.source
        if src in ("urdf", "uav_urdf", "example_robot") and self.base == "planar":
            p.append(("base", f"a model from {src!r} has a free-flying base; remove "
                      "'base: planar'"))
        if src == "uav_urdf" and (self.arm_urdf is None or self.mount is None):
            p.append(("arm_urdf" if self.arm_urdf is None else "mount",
                      "a UAV URDF needs arm_urdf and mount: {xyz_m, rpy_rad}"))
        if src != "uav_urdf" and self.arm_urdf is not None:
            p.append(("arm_urdf", "only used with uav_urdf"))
        if src not in ("uav_urdf", "arm") and self.mount is not None:
            p.append(("mount", "only used with uav_urdf or a parametric arm (the Table 1 "
                      "model takes mount_x_m and mount_z_m)"))
        if src in ("urdf", "uav_urdf") and self.ee_frame is None:
            p.append(("ee_frame", f"a model from {src!r} needs the name of its EE frame"))
        if src in ("table1", "arm") and self.ee_frame is not None:
            p.append(("ee_frame", "only used with urdf, uav_urdf or example_robot"))
        if src != "arm" and self.ee_xyz_m is not None:
            p.append(("ee_xyz_m", "only used with a parametric 'arm'"))
        for name, lim in (self.joint_limits or {}).items() if src == "table1" else ():
            if set(lim.overrides()) - {"effort_Nm"}:  # efforts only: Table 1 has none
                p.append((f"joint_limits.{name}", "the Table 1 model takes its position and "
                          "rate limits from links; only effort_Nm here"))
        if src in ("urdf", "uav_urdf", "example_robot"):
            for k in ("uav_mass_kg", "uav_inertia_kgm2", "uav_inertia_matrix_kgm2"):
                if k in self.model_fields_set:
                    p.append((k, f"a model from {src!r} takes the UAV's mass and inertia from "
                              "its URDF; remove it"))
        if self.counterweight is not None and src not in ("table1", "arm"):
            p.append(("counterweight", "a counterweight is added to a Table 1 or parametric "
                      "'arm' model; put it into the URDF otherwise"))
        if src != "arm" and self.uav_inertia_matrix_kgm2 is not None:
            p.append(("uav_inertia_matrix_kgm2", "only used with a parametric 'arm' (the Table 1 "
                      "model takes uav_inertia_kgm2 about the plane normal; URDFs carry their "
                      "own)"))
        if p:
            raise problems_error(p)
        return self

    @property
    def source(self) -> str:
        """``table1``, ``urdf``, ``uav_urdf``, ``example_robot`` or ``arm``."""
        for k in SPATIAL_SOURCES:
            if getattr(self, k) is not None:
                return k
        return "table1"

    @property
    def base_kind(self) -> str:
        """The base: as given, else planar for the Table 1 model, free_flyer otherwise."""
        if self.base is not None:
            return self.base
        return "planar" if self.source == "table1" else "free_flyer"

    @property
    def is_spatial(self) -> bool:
        """True when the spatial core runs this model (anything but the plain Table 1 model on
        a planar base)."""
        return not (self.source == "table1" and self.base_kind == "planar"
                    and self.counterweight is None)

    def table1_params(self) -> UamParams:
        """The Table 1 model's :class:`~uamqp.robot.table1.UamParams` (``n_joints``, ``links``,
        UAV, mount, gravity)."""
        links = self.links or (LinkSpec(),) * self.n_joints
        return UamParams(uav_mass_kg=self.uav_mass_kg, uav_inertia_kgm2=self.uav_inertia_kgm2,
                         mount_x_m=self.mount_x_m, mount_z_m=self.mount_z_m,
                         links=tuple(link.params() for link in links),
                         gravity_mps2=self.gravity_mps2)

    def build(self, name: str, base_dir: str | None = None, params: UamParams | None = None
              ) -> RobotModel:
        """The :class:`~uamqp.robot.model.RobotModel` of this section (any source), with its
        joint-limit overrides; relative URDF paths are read from ``base_dir`` (the scenario
        file's folder); ``params`` replaces the Table 1 model's own (the simulated robot of
        a mismatch, :mod:`uamqp.scenarios.mismatch`).

        Raises:
            ModelError: a URDF or robot package problem; ParameterError: a bad value.
        """
        from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_spec

        m = self
        src = m.source
        cw = None if m.counterweight is None else LinkSpec3D(**m.counterweight.model_dump(),
                                                              parent=-1)
        if src == "table1":
            params = params or self.table1_params()
            keys = [f"model.links.{i}" for i in range(len(params.links))] + [
                "model.counterweight"]
            robot = build_parametric(paper_spec(params, cw), m.base_kind, keys)
        elif src == "arm":
            inertia = (m.uav_inertia_matrix_kgm2 if m.uav_inertia_matrix_kgm2 is not None
                       else (m.uav_inertia_kgm2,) * 3)
            links = tuple(LinkSpec3D(**lk.model_dump()) for lk in m.arm) + ((cw,) if cw else ())
            spec = ParametricUam(
                links=links, ee_xyz_m=m.ee_xyz_m or (0.0, 0.0, 0.0), uav_mass_kg=m.uav_mass_kg,
                uav_inertia_kgm2=inertia,
                mount_xyz_m=(m.mount.xyz_m if m.mount else (0.0, 0.0, 0.0)),
                mount_rpy_rad=(m.mount.rpy_rad if m.mount else (0.0, 0.0, 0.0)),
                gravity_mps2=m.gravity_mps2, name=name, ee_link=len(m.arm) - 1)
            keys = [f"model.arm.{i}" for i in range(len(m.arm))] + ["model.counterweight"]
            robot = build_parametric(spec, m.base_kind, keys)
        elif src == "urdf":
            from uamqp.robot.urdf import load_urdf

            robot = load_urdf(_resolve(base_dir, m.urdf), m.ee_frame, name=name)
        elif src == "uav_urdf":
            from uamqp.robot.urdf import load_urdf_pair

            robot = load_urdf_pair(_resolve(base_dir, m.uav_urdf), _resolve(base_dir, m.arm_urdf),
                                   mount_xyz_m=m.mount.xyz_m, mount_rpy_rad=m.mount.rpy_rad,
                                   ee_frame=m.ee_frame, name=name)
        else:
            from uamqp.robot.library import example_robot

            robot = example_robot(m.example_robot)
        if src != "table1" and src != "arm":
            robot = _with_gravity(robot, m.gravity_mps2)
        if m.joint_limits:
            robot = robot.with_limits({k: v.overrides() for k, v in m.joint_limits.items()})
        return robot


def _resolve(base_dir: str | None, p: str) -> str:
    """``p`` with ``~`` expanded, relative to ``base_dir`` when not absolute."""
    path = Path(p).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return str(path)


def _with_gravity(robot: RobotModel, g: float) -> RobotModel:
    import pinocchio as pin

    robot.model.gravity = pin.Motion(np.array([0.0, 0.0, -g]), np.zeros(3))
    return robot
