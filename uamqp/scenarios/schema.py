"""Strict pydantic schema of a scenario file (one paper experiment or a variant of it).

Every section except ``name``, ``initial``, ``trajectory`` and ``method`` is optional; the
defaults are the paper's Table 1 (UAM) and Table 2 (hover PID) values, the Sec. 3 line and
circle tasks and the Sec. 7.2 load-picking task. Unknown keys are rejected at every level.

The schema only describes and range-checks the file; the ``Scenario`` methods build the
library objects (:class:`~uamqp.robot.table1.UamParams`, trajectories, options) from it.
Use :func:`uamqp.scenarios.load_scenario` to read a file: it turns every validation problem
into one :class:`~uamqp.errors.ScenarioError` with dotted key paths.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Annotated, Any, Literal, Union

from pydantic import (
    Field,
    JsonValue,
    PrivateAttr,
    ValidationInfo,
    field_validator,
    model_validator,
)

from uamqp.core.methods import ExactOptions
from uamqp.core.planner import PlanOptions
from uamqp.hover_pid import HoverPidParams, PidGains
from uamqp.payload import PayloadParams
from uamqp.robot.table1 import LinkParams, UamParams
from uamqp.scenarios.spatial_schema import (
    ArmLinkSpec,
    CounterweightSpec,
    JointLimitSpec,
    MountSpec,
    TaskSpec,
)
from uamqp.scenarios.values import (
    MAX_IK_STEPS,
    MAX_JOINTS,
    MAX_SIM_STEPS,
    Angle,
    Displacement,
    Duration,
    Finite,
    Gain,
    Gravity,
    Inertia,
    Inertia3,
    Int,
    Length,
    Mass,
    NonNegative,
    Offset,
    Rate,
    Stiffness,
    Vec3,
    problems_error,
)
from uamqp.scenarios.values import Spec as _Spec
from uamqp.simulation.validation import SimulationSettings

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


_SPATIAL_SOURCES = ("urdf", "uav_urdf", "example_robot", "arm")
_TABLE1_KEYS = ("n_joints", "links", "mount_x_m", "mount_z_m")
_TABLE1_FIELDS = ("n_joints", "links", "uav_mass_kg", "uav_inertia_kgm2", "mount_x_m",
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
        given = [k for k in _SPATIAL_SOURCES if data.get(k) is not None]
        if not given:
            return data
        p = []
        if len(given) > 1:
            p.append(("", f"give exactly one model source, not {', '.join(given)}"))
        for k in _TABLE1_KEYS:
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
        if src == "table1" and self.joint_limits is not None:
            p.append(("joint_limits", "the Table 1 model takes its limits from links"))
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
        for k in _SPATIAL_SOURCES:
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


# ---------------------------------------------------------------------------------------------
# initial configuration


class InitialSpec(_Spec):
    """Initial arm coordinates (rad, or m for prismatic joints). With
    ``solve_last_for_balance`` (Table 1 models; the default there) the last angle is solved so
    the arm CoG hangs below the UAV CoG (Sec. 3) and ``q_rad`` holds the first n - 1 angles.
    Spatial models take all n coordinates (``solve_last_for_balance`` defaults to false) and
    may name up to two ``balance_joints`` (1-based indices) that are solved, from the given
    values, so that the arm CoG lies on the vertical through the UAV CoG (the 3-D form of
    Sec. 3's balanced start). ``base_rpy_rad`` tilts the UAV's start attitude (free flyer)."""

    q_rad: Annotated[tuple[Angle, ...], Field(max_length=MAX_JOINTS)]
    solve_last_for_balance: bool = True
    balance_joints: Annotated[tuple[Annotated[Int, Field(ge=1)], ...], Field(max_length=2)] = ()

    @model_validator(mode="after")
    def _distinct(self) -> InitialSpec:
        b = self.balance_joints
        if len(set(b)) != len(b):
            raise problems_error([("balance_joints", f"{list(b)} repeats a joint: name two "
                                   "different joints (1-based) or one")])
        return self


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


TrajectorySpec = Annotated[
    Union[LineSpec, CircleSpec, LoadPickingSpec],  # noqa: UP007 (discriminated union)
    Field(discriminator="type"),
]
TRAJECTORY_TYPES: dict[str, type[_Spec]] = {
    "line": LineSpec, "circle": CircleSpec, "load_picking": LoadPickingSpec,
}


# ---------------------------------------------------------------------------------------------
# method, IK, payload, controller, validation, paper, output


class MethodSpec(_Spec):
    """IK method; ``name`` is checked against the method registry by the loader."""

    name: Annotated[str, Field(min_length=1)]
    singular_condition: Annotated[Finite, Field(gt=1.0, le=1e16)] = 1e8
    options: dict[str, JsonValue] = Field(default_factory=dict)

    @field_validator("options", mode="after")
    @classmethod
    def _finite_options(cls, options: dict[str, Any]) -> dict[str, Any]:
        bad: list[tuple[str, str]] = []

        def walk(value: Any, key: str) -> None:
            if isinstance(value, float) and not math.isfinite(value):
                bad.append((key, f"{value!r} is not allowed: numbers must be finite"))
            elif isinstance(value, dict):
                for k, v in value.items():
                    walk(v, f"{key}.{k}")
            elif isinstance(value, list):
                for i, v in enumerate(value):
                    walk(v, f"{key}.{i}")

        for k, v in options.items():
            walk(v, str(k))
        if bad:
            raise problems_error(bad)
        return options


class IkSpec(_Spec):
    """Open-loop IK integration (Sec. 5.1): dt = 1 ms explicit Euler reproduces the paper."""

    dt_s: Annotated[Finite, Field(gt=0.0, le=0.1)] = 1e-3
    integrator: Literal["euler", "heun"] = "euler"
    ee_feedback_gain_per_s: NonNegative = 0.0
    loop: Literal["open", "closed"] = "open"

    @model_validator(mode="after")
    def _gain(self) -> IkSpec:
        g_max = 0.5 / self.dt_s
        if self.ee_feedback_gain_per_s > g_max:
            raise problems_error([(
                "ee_feedback_gain_per_s",
                f"{self.ee_feedback_gain_per_s!r} 1/s is too large for dt_s = {self.dt_s!r}: "
                f"allowed [0, 0.5/dt_s] = [0, {g_max:g}] 1/s",
            )])
        return self


class PayloadSpec(_Spec):
    """Sec. 7.2 load: 0.2 kg on a 200 N/m support, grasped at 1.6 s."""

    mass_kg: Mass = 0.2
    spring_stiffness_N_per_m: Stiffness = 200.0
    grasp_time_s: Duration = 1.6


class _Gains(_Spec):
    kp: Gain
    kd: Gain
    ki: Gain

    def gains(self) -> PidGains:
        return PidGains(kp=self.kp, kd=self.kd, ki=self.ki)


class ZGains(_Gains):
    """Altitude gains (Table 2): N/m, N s/m, N/(m s)."""

    kp: Gain = 37.0
    kd: Gain = 18.0
    ki: Gain = 8.0


class PhiGains(_Gains):
    """Attitude gains (Table 2): N m/rad, N m s/rad, N m/(rad s)."""

    kp: Gain = 40.0
    kd: Gain = 3.0
    ki: Gain = 35.0


class HoverPidSpec(_Spec):
    """Eq. 2 hover controller with Table 2 gains."""

    z: ZGains = Field(default_factory=ZGains)
    phi: PhiGains = Field(default_factory=PhiGains)
    gravity_feedforward: bool = True
    roll: PhiGains | None = None
    pitch: PhiGains | None = None
    yaw: PhiGains | None = None
    trim_initial_moment: bool = False


Scale = Annotated[Finite, Field(gt=0.0, le=100.0)]  # dimensionless factor
LinkIndex = Annotated[Int, Field(ge=0, lt=MAX_JOINTS)]  # 0-based, as model.links.<i>


class LinkMismatchSpec(_Spec):
    """One Table 1 link of the simulated robot: each given field replaces the nominal one
    (kg, kg m^2, m, m, as :class:`LinkSpec`)."""

    mass_kg: Mass | None = None
    inertia_kgm2: Inertia | None = None
    length_m: Length | None = None
    com_m: Offset | None = None


TABLE1_MISMATCH = ("uav_inertia_kgm2", "mount_x_m", "mount_z_m", "links")
"""``validation.model`` fields that only the Table 1 model has (a URDF or 3-D arm takes a
scale or an offset per link instead)."""


class ModelMismatchSpec(_Spec):
    """Model mismatch: how the *simulated* robot differs from the nominal model the IK uses
    (every field left out is as nominal; all of them out is no mismatch).

    Absolute values (Table 1 model): ``uav_mass_kg`` (any model: the UAV body's mass, its
    rotational inertia scaled with it), ``uav_inertia_kgm2``, ``mount_x_m``, ``mount_z_m``
    and per-link ``links: {<i>: {mass_kg, inertia_kgm2, length_m, com_m}}`` (0-based ``i``,
    as ``model.links.<i>``). Relative (any model): ``arm_mass_scale`` multiplies the mass and
    rotational inertia of every arm link, ``link_mass_scale: {<i>: factor}`` of link ``i``
    (both apply, after ``links``); ``link_com_offset_m: {<i>: [dx, dy, dz]}`` moves link
    ``i``'s CoM in its joint frame (spatial models; the Table 1 model on a planar base takes
    ``links.<i>.com_m``); ``ee_payload_kg`` is a point mass at the EE the IK does not know.
    """

    uav_mass_kg: Mass | None = None
    uav_inertia_kgm2: Inertia | None = None
    mount_x_m: Offset | None = None
    mount_z_m: Offset | None = None
    links: dict[LinkIndex, LinkMismatchSpec] | None = None
    arm_mass_scale: Scale | None = None
    link_mass_scale: dict[LinkIndex, Scale] | None = None
    link_com_offset_m: dict[LinkIndex, Vec3] | None = None
    ee_payload_kg: Annotated[Finite, Field(ge=0.0, le=1000.0)] | None = None

    @property
    def is_nominal(self) -> bool:
        """True when no field changes the simulated robot (scales 1, payload 0, offsets 0
        and absolute values left out)."""
        return (all(getattr(self, k) is None for k in ("uav_mass_kg", *TABLE1_MISMATCH))
                and self.arm_mass_scale in (None, 1.0)
                and all(v == 1.0 for v in (self.link_mass_scale or {}).values())
                and all(tuple(v) == (0.0, 0.0, 0.0)
                        for v in (self.link_com_offset_m or {}).values())
                and self.ee_payload_kg in (None, 0.0))


class ValidationSpec(_Spec):
    """Dynamic validation simulator (the paper's ADAMS run).

    ``mode`` is the UAV's controller, for the IK's momentum model and the simulator alike:
    ``pid`` the hover PID (Eq. 2), ``free`` none (U1 = U2 = 0: free floating, gravity 0 by
    default), ``ideal`` z and phi locked (the trolley model of Sec. 4, method ``trolley``).
    ``model`` makes the simulated robot differ from the IK's (:class:`ModelMismatchSpec`).
    """

    mode: Literal["pid", "ideal", "free"] = "pid"
    dt_s: Annotated[Finite, Field(gt=0.0, le=0.01)] = 1e-3
    model: ModelMismatchSpec | None = None


class PaperSpec(_Spec):
    """What the paper reports for this experiment (bounds are "smaller than" values)."""

    section: str | None = None
    figures: str | None = None
    max_ee_error_m: NonNegative | None = None
    max_base_dx_m: NonNegative | None = None
    max_base_dz_m: NonNegative | None = None
    max_base_phi_rad: NonNegative | None = None
    max_reaction_torque_Nm: NonNegative | None = None
    computation_time_s: NonNegative | None = None
    notes: str = ""


class OutputSpec(_Spec):
    plots: bool = True
    strobe_frames: Annotated[Int, Field(ge=2, le=100)] = 10


# ---------------------------------------------------------------------------------------------
# root


class Scenario(_Spec):
    """One scenario file, validated. Build the library objects with the methods below."""

    name: Annotated[str, Field(pattern=r"^[a-z0-9_-]+$")]
    description: str = ""
    model: ModelSpec = Field(default_factory=ModelSpec)
    initial: InitialSpec
    trajectory: TrajectorySpec
    method: MethodSpec
    ik: IkSpec = Field(default_factory=IkSpec)
    payload: PayloadSpec | None = None
    hover_pid: HoverPidSpec = Field(default_factory=HoverPidSpec)
    validation: ValidationSpec = Field(default_factory=ValidationSpec)
    paper: PaperSpec | None = None
    output: OutputSpec = Field(default_factory=OutputSpec)
    task: TaskSpec | None = None
    _base_dir: str | None = PrivateAttr(default=None)

    @model_validator(mode="before")
    @classmethod
    def _spatial_initial_default(cls, data: Any) -> Any:
        """A model from URDF or a 3-D arm takes every initial coordinate as given unless told
        otherwise (the one-angle balance of Sec. 3 is the Table 1 model's)."""
        if not isinstance(data, dict):
            return data
        model, initial = data.get("model"), data.get("initial")
        if (isinstance(model, dict) and isinstance(initial, dict)
                and any(model.get(k) is not None for k in _SPATIAL_SOURCES)
                and "solve_last_for_balance" not in initial):
            return {**data, "initial": {**initial, "solve_last_for_balance": False}}
        return data

    def __eq__(self, other: object) -> bool:
        """Equal when the resolved contents are (where the file was read from does not count)."""
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.resolved() == other.resolved()

    def __hash__(self) -> int:
        return hash(self.digest())

    @model_validator(mode="after")
    def _remember_base_dir(self, info: ValidationInfo) -> Scenario:
        if info.context and info.context.get("base_dir"):
            self._base_dir = str(info.context["base_dir"])
        return self

    @model_validator(mode="before")
    @classmethod
    def _free_floating_gravity(cls, data: Any) -> Any:
        """``validation: {mode: free}`` alone is the free-floating case: no thrust, so the
        default gravity is 0 (an explicit non-zero gravity is reported by the cross checks)."""
        if not isinstance(data, dict):
            return data
        v, m = data.get("validation"), data.get("model", {})
        if (isinstance(v, dict) and v.get("mode") == "free" and isinstance(m, dict)
                and "gravity_mps2" not in m):
            data = {**data, "model": {**m, "gravity_mps2": 0.0}}
        return data

    def _controller_checks(self) -> list[tuple[str, str]]:
        """One setting, ``validation.mode``, is the UAV controller of both the IK's model
        and the simulator: what contradicts it is an error naming the setting to change."""
        p: list[tuple[str, str]] = []
        mode, g = self.validation.mode, self.model.gravity_mps2
        if mode == "free" and g != 0.0:
            p.append(("model.gravity_mps2", f"{g!r} m/s^2 with validation.mode 'free': without "
                      f"thrust the UAM falls and no EE task can be tracked; free floating has "
                      f"gravity 0 (omit model.gravity_mps2), or set validation.mode: pid"))
        if mode != "pid" and "hover_pid" in self.model_fields_set:
            p.append(("hover_pid", f"the hover PID is not used with validation.mode {mode!r} "
                      f"(no UAV controller in 'free', z and phi locked in 'ideal'); remove "
                      f"hover_pid or set validation.mode: pid"))
        return p

    @model_validator(mode="after")
    def _cross_checks(self) -> Scenario:
        p = (self._controller_checks() + self._planar_only_problems()
             + self._initial_problems() + self._step_counts() + self._mismatch_problems())
        picking = isinstance(self.trajectory, LoadPickingSpec)
        if self.payload is not None and not picking:
            p.append(("payload", f"a payload is only allowed with trajectory type "
                      f"'load_picking', not {self.trajectory.type!r}; remove 'payload'"))
        if picking and self.payload is None:
            p.append(("payload", "trajectory type 'load_picking' needs a payload section "
                      "(use 'payload: {}' for the paper's 0.2 kg / 200 N/m / 1.6 s)"))
        if picking and self.payload is not None:
            tr, t_g = self.trajectory, self.payload.grasp_time_s
            if not tr.forward_duration_s <= t_g <= tr.rest_until_s:
                p.append(("payload.grasp_time_s",
                          f"{t_g!r} s must lie in [trajectory.forward_duration_s, "
                          f"trajectory.rest_until_s] = [{tr.forward_duration_s!r}, "
                          f"{tr.rest_until_s!r}] s, while the EE rests at the grasp point"))
        if p:
            raise problems_error(p)
        return self

    def _planar_only_problems(self) -> list[tuple[str, str]]:
        """Spatial settings given to the planar (Table 1, planar base) model."""
        if self.model.is_spatial:
            return []
        hint = "needs a spatial model (e.g. model.base: free_flyer)"
        p = []
        tr = self.trajectory
        if len(getattr(tr, "displacement_m", ())) == 3:
            p.append(("trajectory.displacement_m", f"a 3-D displacement {hint}"))
        if isinstance(tr, CircleSpec) and (tuple(tr.normal) != (0.0, -1.0, 0.0)
                                           or tuple(tr.direction) != (1.0, 0.0, 0.0)):
            p.append(("trajectory.normal", f"a circle outside the x-z plane {hint}"))
        if self.task is not None:
            p.append(("task", f"a task section {hint}; the planar model tracks x and z"))
        if self.initial.balance_joints:
            p.append(("initial.balance_joints", f"the 3-D balance {hint}"))
        if self.hover_pid.trim_initial_moment:
            p.append(("hover_pid.trim_initial_moment", f"the attitude trim {hint}; the planar "
                      "model starts balanced"))
        for axis in ("roll", "pitch", "yaw"):
            if getattr(self.hover_pid, axis) is not None:
                p.append((f"hover_pid.{axis}", f"per-axis attitude gains {hint}; the planar "
                          "model uses hover_pid.phi"))
        return p

    def _mismatch_problems(self) -> list[tuple[str, str]]:
        """``validation.model`` fields the model does not have, and link indices beyond the
        arm (known here for the Table 1 model; a spatial arm's size is checked once built,
        :func:`uamqp.scenarios.mismatch.simulated_robot`)."""
        mm = self.validation.model
        if mm is None:
            return []
        p: list[tuple[str, str]] = []
        key = "validation.model"
        src = self.model.source
        if src != "table1":
            for k in TABLE1_MISMATCH:
                if getattr(mm, k) is not None:
                    p.append((f"{key}.{k}", f"only for the Table 1 model; a model from {src!r} "
                              "takes arm_mass_scale, link_mass_scale, link_com_offset_m, "
                              "uav_mass_kg or ee_payload_kg"))
        elif not self.model.is_spatial and mm.link_com_offset_m:
            p.append((f"{key}.link_com_offset_m", "the planar Table 1 model moves a link's "
                      "CoM along the link: use validation.model.links.<i>.com_m"))
        n = self.model.n_joints
        if n is not None:
            for name in ("links", "link_mass_scale", "link_com_offset_m"):
                for i in getattr(mm, name) or {}:
                    if i >= n:
                        p.append((f"{key}.{name}.{i}", f"link index {i} is outside the arm: "
                                  f"0 .. {n - 1} for n_joints = {n}"))
        return p

    def _initial_problems(self) -> list[tuple[str, str]]:
        p: list[tuple[str, str]] = []
        n = self.model.n_joints
        q = self.initial.q_rad
        if n is None:  # spatial source: the arm's size is known once the model is built
            if self.initial.solve_last_for_balance:
                p.append(("initial.solve_last_for_balance", "the one-angle balance is the "
                          "Table 1 model's; give all coordinates and, for a balanced start, "
                          "initial.balance_joints"))
            return p
        need = n - 1 if self.initial.solve_last_for_balance else n
        if len(q) != need:
            how = ("the first n_joints - 1 angles (the last one is solved for balance)"
                   if self.initial.solve_last_for_balance
                   else "all n_joints angles (solve_last_for_balance is false)")
            p.append(("initial.q_rad",
                      f"{len(q)} angles given {list(q)} but the {n}-joint arm needs {need}: "
                      f"{how}"))
            return p
        for i, (qi, link) in enumerate(zip(q, self.model.links or (), strict=False)):
            if not link.q_min_rad <= qi <= link.q_max_rad:
                p.append((f"initial.q_rad.{i}",
                          f"{qi!r} rad is outside the joint limits "
                          f"[{link.q_min_rad!r}, {link.q_max_rad!r}] of link {i}"))
        return p

    def _step_counts(self) -> list[tuple[str, str]]:
        """The run's size: control and simulator steps within their bounds; the closed loop
        needs whole simulator steps per control step."""
        p: list[tuple[str, str]] = []
        T = float(self.trajectory.duration_s)
        for key, dt, limit in (("ik.dt_s", self.ik.dt_s, MAX_IK_STEPS),
                               ("validation.dt_s", self.validation.dt_s, MAX_SIM_STEPS)):
            if T / dt > limit:
                p.append((key, f"{dt!r} s gives {T / dt:.4g} steps over the {T:g} s task; "
                          f"at most {limit} are allowed (dt_s >= {T / limit:.3g} s)"))
            elif dt > T:
                p.append((key, f"{dt!r} s is longer than the {T:g} s task (trajectory "
                          f"duration): not one whole step of it; allowed dt_s <= {T:g} s"))
        ratio = self.ik.dt_s / self.validation.dt_s
        if self.ik.loop == "closed" and abs(ratio - round(ratio)) > 1e-9 * ratio:
            p.append(("ik.dt_s", f"{self.ik.dt_s!r} s must be a whole multiple of "
                      f"validation.dt_s = {self.validation.dt_s!r} s in the closed loop"))
        return p

    # ------------------------------------------------------------------ library objects

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    @property
    def duration_s(self) -> float:
        """Duration of the EE task, s."""
        return float(self.trajectory.duration_s)

    def uam_params(self) -> UamParams:
        m = self.model
        links = m.links or (LinkSpec(),) * m.n_joints
        return UamParams(
            uav_mass_kg=m.uav_mass_kg,
            uav_inertia_kgm2=m.uav_inertia_kgm2,
            mount_x_m=m.mount_x_m,
            mount_z_m=m.mount_z_m,
            links=tuple(link.params() for link in links),
            gravity_mps2=m.gravity_mps2,
        )

    def hover_params(self) -> HoverPidParams:
        """The UAV controller of ``validation.mode``, for the IK's momentum model and the
        simulator alike: the hover PID, or none (U1 = U2 = 0) in ``free`` mode."""
        if self.validation.mode == "free":
            return HoverPidParams.off()
        h = self.hover_pid
        axes = {a: getattr(h, a).gains() for a in ("roll", "pitch", "yaw")
                if getattr(h, a) is not None}
        return HoverPidParams(z=h.z.gains(), phi=h.phi.gains(),
                              gravity_feedforward=h.gravity_feedforward, **axes)

    def payload_params(self) -> PayloadParams | None:
        if self.payload is None:
            return None
        return PayloadParams(**self.payload.model_dump())

    def plan_options(self) -> PlanOptions:
        return PlanOptions(dt_s=self.ik.dt_s, integrator=self.ik.integrator,
                           ee_feedback_gain_per_s=self.ik.ee_feedback_gain_per_s)

    def simulation_settings(self) -> SimulationSettings:
        return SimulationSettings(mode=self.validation.mode, dt_s=self.validation.dt_s)

    def exact_options(self) -> ExactOptions:
        return ExactOptions(singular_condition=self.method.singular_condition)

    # ------------------------------------------------------------------ identity

    def resolved(self) -> dict[str, Any]:
        """Every field with its default filled in, as plain JSON/YAML types, that reloads to
        an equal scenario: ``hover_pid`` only where ``validation.mode`` is ``pid`` (the one
        mode that uses it); the model's fields of its own source only (the Table 1 fields
        for the Table 1 model, the spatial ones for the others); unset optional sections
        (``task``, per-axis hover gains) left out."""
        exclude: dict[str, Any] = {"model": self._unused_model_fields()}
        if self.validation.mode != "pid":
            exclude["hover_pid"] = True
        else:
            exclude["hover_pid"] = {a for a in ("roll", "pitch", "yaw")
                                    if getattr(self.hover_pid, a) is None}
        if self.task is None:
            exclude["task"] = True
        if self.validation.model is None:
            exclude["validation"] = {"model"}  # no mismatch: the digest of earlier files
        return self.model_dump(mode="json", exclude=exclude)

    def _unused_model_fields(self) -> set[str]:
        m = self.model
        if m.source == "table1":
            return {k for k in ModelSpec.model_fields
                    if k not in _TABLE1_FIELDS and getattr(m, k) is None}
        keep = ("gravity_mps2",) if m.source != "arm" else (
            "gravity_mps2", "uav_mass_kg", "uav_inertia_kgm2")
        return ({k for k in _TABLE1_FIELDS if k not in keep}
                | {k for k in ModelSpec.model_fields if getattr(m, k) is None})

    def digest(self) -> str:
        """First 12 hex digits of the sha256 of the canonical JSON of :meth:`resolved`."""
        text = json.dumps(self.resolved(), sort_keys=True, separators=(",", ":"),
                          ensure_ascii=True, allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]

