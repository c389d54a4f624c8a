"""The other sections of a scenario: ``initial``, ``task``, ``method``, ``ik``, ``payload``,
``hover_pid``, ``validation`` (with the model mismatch), ``paper``, ``output``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import (
    Field,
    JsonValue,
    field_validator,
    model_serializer,
    model_validator,
)

from uamqp.core.tasks import TORQUE_AXES, TaskSpec
from uamqp.errors import ParameterError
from uamqp.hover_pid import PidGains
from uamqp.scenarios.values import (
    MAX_JOINTS,
    Angle,
    Duration,
    Finite,
    Gain,
    Inertia,
    Int,
    Length,
    Mass,
    NonNegative,
    Offset,
    Spec,
    Stiffness,
    Vec3,
    problems_error,
)
from uamqp.scenarios.values import Spec as _Spec

if TYPE_CHECKING:  # the schema needs no Pinocchio; building the start does
    from uamqp.qp.collision import CollisionLimit
    from uamqp.robot.model import RobotModel
    from uamqp.simulation.actuators import ActuatorSettings, RotorSet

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

    def build(self, robot: RobotModel, model: Any) -> np.ndarray:
        """(n,) initial arm coordinates of ``robot`` (built from the ``model`` section): as
        given, or with the Table 1 one-angle balance (Sec. 3,
        :func:`~uamqp.robot.initial.balanced_last_joint`), or with ``balance_joints`` solved
        for the 3-D balanced start (:func:`~uamqp.robot.initial.balance_joints`); a
        counterweight starts centred.

        Raises:
            ParameterError: wrong count or outside the limits; ConfigurationError: no balance.
        """
        from uamqp.robot.initial import balance_joints, balanced_last_joint

        ini = self
        q = np.asarray(ini.q_rad, dtype=float)
        cw = (0.0,) if model.counterweight is not None else ()
        solved = model.source == "table1" and ini.solve_last_for_balance
        if solved:
            q = balanced_last_joint(robot, q, cw)
        else:
            q = np.append(q, cw)
            if q.size != robot.n:
                raise ParameterError("initial.q_rad", list(ini.q_rad),
                                     f"{robot.n} coordinates for the arm joints "
                                     f"{', '.join(robot.arm_names)}")
            if ini.balance_joints:
                q = balance_joints(robot, q, [j - 1 for j in ini.balance_joints])
        for i, (qi, a, b) in enumerate(zip(q, robot.q_min, robot.q_max)):
            if not a <= qi <= b:
                why = (f" (it is the angle that balances the arm for the first angles "
                       f"{list(ini.q_rad)}: choose others)" if solved and i == len(ini.q_rad)
                       else "")
                raise ParameterError(f"initial.q_rad.{i}", float(qi),
                                     f"within the limits [{a:g}, {b:g}] of {robot.arm[i].name}"
                                     + why)
        return q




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


class ServoSpec(_Spec):
    """Joint servos of the validation simulator (docs/actuators.md): PD with gravity
    compensation at ``bandwidth_hz`` (w = 2 pi bandwidth) and ``damping_ratio``, the torque
    saturated at ``effort_Nm`` (one per joint; omitted: the model's effort limits)."""

    bandwidth_hz: Annotated[Finite, Field(gt=0.0, le=1000.0)]
    damping_ratio: Annotated[Finite, Field(gt=0.0, le=10.0)] = 1.0
    effort_Nm: Annotated[tuple[Annotated[Finite, Field(gt=0.0, le=1e5)], ...],
                         Field(min_length=1, max_length=MAX_JOINTS)] | None = None


class RotorSpec(_Spec):
    """One rotor: position from the UAV CoG (m, body frame), thrust axis, spin (+1: positive
    about the axis)."""

    xyz_m: Vec3
    axis: Vec3 = (0.0, 0.0, 1.0)
    spin: Literal[1, -1] = 1


class RotorLayoutSpec(_Spec):
    """``count`` coplanar rotors (axes +z) at radius ``arm_length_m``, angles
    ``first_angle_rad`` + 2 pi i / count, spins alternating from ``first_spin`` (X quadrotor:
    count 4, first_angle_rad 0.7853981634)."""

    count: Annotated[Int, Field(ge=4, le=16)]
    arm_length_m: Annotated[Finite, Field(gt=0.0, le=100.0)]
    first_angle_rad: Angle = 0.0
    first_spin: Literal[1, -1] = 1


class RotorsSpec(_Spec):
    """The UAV's rotors: ``thrust_max_N`` per rotor, drag torque ``drag_coefficient_m``
    (N m per N), ``yaw_priority`` of a saturated allocation; the rotors as a list
    (``rotors``) or a ring (``layout``), exactly one of the two."""

    thrust_max_N: Annotated[Finite, Field(gt=0.0, le=1e5)]
    drag_coefficient_m: Annotated[Finite, Field(ge=0.0, le=10.0)]
    yaw_priority: Annotated[Finite, Field(gt=0.0, le=1.0)] = 0.1
    rotors: Annotated[tuple[RotorSpec, ...], Field(min_length=4, max_length=16)] | None = None
    layout: RotorLayoutSpec | None = None

    @model_validator(mode="after")
    def _one_source(self) -> RotorsSpec:
        if (self.rotors is None) == (self.layout is None):
            raise problems_error([("", "give exactly one of rotors (a list) or layout")])
        return self

    def rotor_set(self) -> RotorSet:
        """The :class:`~uamqp.simulation.actuators.RotorSet` (rank checked there)."""
        from uamqp.simulation.actuators import Rotor, RotorSet

        if self.layout is not None:
            lay = self.layout
            return RotorSet.star(lay.count, lay.arm_length_m, self.thrust_max_N,
                                 self.drag_coefficient_m, lay.first_angle_rad, lay.first_spin,
                                 self.yaw_priority)
        rotors = [Rotor(tuple(r.xyz_m), tuple(r.axis), r.spin) for r in self.rotors or ()]
        return RotorSet(rotors, self.thrust_max_N, self.drag_coefficient_m, self.yaw_priority)


class ActuatorsSpec(_Spec):
    """Actuators of the validation simulator (default: none, the joints imposed and the
    hover wrench applied as asked, the paper's case)."""

    servo: ServoSpec | None = None
    rotors: RotorsSpec | None = None

    def settings(self) -> ActuatorSettings:
        """The simulator's :class:`~uamqp.simulation.actuators.ActuatorSettings`."""
        from uamqp.simulation.actuators import ActuatorSettings, ServoSettings

        sv = self.servo
        servo = None if sv is None else ServoSettings(sv.bandwidth_hz, sv.damping_ratio,
                                                      sv.effort_Nm)
        return ActuatorSettings(servo=servo,
                                rotors=None if self.rotors is None else self.rotors.rotor_set())


class ValidationSpec(_Spec):
    """Dynamic validation simulator (the paper's ADAMS run).

    ``mode`` is the UAV's controller, for the IK's momentum model and the simulator alike:
    ``pid`` the hover PID (Eq. 2), ``free`` none (U1 = U2 = 0: free floating, gravity 0 by
    default), ``ideal`` z and phi locked (the trolley model of Sec. 4, method ``trolley``).
    ``model`` makes the simulated robot differ from the IK's (:class:`ModelMismatchSpec`);
    ``actuators`` adds servo and rotor models (:class:`ActuatorsSpec`; default ideal).
    """

    mode: Literal["pid", "ideal", "free"] = "pid"
    dt_s: Annotated[Finite, Field(gt=0.0, le=0.01)] = 1e-3
    model: ModelMismatchSpec | None = None
    actuators: ActuatorsSpec | None = None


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



class TaskSection(Spec):
    """The EE task and the zero-reaction-torque rows of the spatial core.

    position_axes: world axes of the EE position task (any non-empty subset of "xyz");
    orientation: also hold the EE orientation at its initial value (3 angular rows);
    zero_torque_axes: UAV body axes of the zero-reaction-torque rows (egj, QP).
    """

    position_axes: Annotated[str, Field(pattern=r"^[xyz]{0,3}$")] = "xyz"
    orientation: bool = False
    zero_torque_axes: tuple[Literal["roll", "pitch", "yaw"], ...] = TORQUE_AXES

    @model_validator(mode="after")
    def _unique(self) -> TaskSection:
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

    def build(self) -> TaskSpec:
        """The core's :class:`~uamqp.core.tasks.TaskSpec` of this section."""
        return TaskSpec(position_axes=self.position_axes, orientation=self.orientation,
                        zero_torque_axes=tuple(self.zero_torque_axes))


# collision geometry and dampers (issue 18; not yet a field of Scenario: wired at merge)


class RotorSection(_Spec):
    """One rotor disk in the UAV root frame (:class:`~uamqp.robot.collision.RotorSpec`)."""

    xyz_m: Vec3
    radius_m: Length
    axis: Vec3 = (0.0, 0.0, 1.0)
    thickness_m: Length = 0.01


class UavBodySection(_Spec):
    """The UAV body as one primitive (:class:`~uamqp.robot.collision.UavBodySpec`)."""

    type: Literal["box", "sphere", "cylinder"]
    xyz_m: Vec3 = (0.0, 0.0, 0.0)
    size_m: tuple[Length, Length, Length] | None = None
    radius_m: Length | None = None
    length_m: Length | None = None

    @model_validator(mode="after")
    def _sizes(self) -> UavBodySection:
        need = {"box": ("size_m",), "sphere": ("radius_m",),
                "cylinder": ("radius_m", "length_m")}[self.type]
        given = {k for k in ("size_m", "radius_m", "length_m") if getattr(self, k) is not None}
        if missing := [k for k in need if k not in given]:
            raise problems_error([(missing[0], f"required for a {self.type} body")])
        if extra := sorted(given - set(need)):
            raise problems_error([(extra[0], f"not a dimension of a {self.type} body "
                                   f"(it takes {', '.join(need)})")])
        return self


class CollisionSection(_Spec):
    """``collision:`` the geometry (``uav`` body and rotors, the arm's capsule radius, a URDF
    arm's ``arm_shapes``: ``hull`` or ``capsule``, the ground) and the velocity dampers (d_i,
    d_s, xi) of docs/qp.md, "Collision avoidance"."""

    uav: dict[str, Any] | None = None
    link_radius_m: Length | tuple[Length, ...] = 0.02
    ground_z_m: Offset | None = None
    influence_m: Length = 0.05
    safety_m: NonNegative = 0.01
    approach_speed_m_s: Annotated[Finite, Field(gt=0.0, le=100.0)] = 0.5
    # a URDF arm's link shapes (unset: hulls; a parametric arm: capsules anyway)
    arm_shapes: Literal["hull", "capsule"] | None = None

    @model_serializer(mode="wrap")
    def _dump(self, handler: Any) -> dict[str, Any]:
        out = handler(self)  # unset arm_shapes stays out: earlier files keep their digest
        if self.arm_shapes is None:
            out.pop("arm_shapes", None)
        return out

    @field_validator("uav", mode="before")
    @classmethod
    def _uav(cls, value: Any) -> Any:
        if value is None:
            return None
        body = value.get("body") if isinstance(value, dict) else None
        rotors = value.get("rotors", ()) if isinstance(value, dict) else None
        if not isinstance(value, dict) or set(value) - {"body", "rotors"}:
            raise problems_error([("", "a mapping with keys body, rotors")])
        out: dict[str, Any] = {}
        if body is not None:
            out["body"] = UavBodySection.model_validate(body).model_dump(exclude_none=True)
        if not isinstance(rotors, (list, tuple)):
            raise problems_error([("rotors", "a list of {xyz_m, radius_m, axis}")])
        out["rotors"] = [RotorSection.model_validate(r).model_dump() for r in rotors]
        return out

    @model_validator(mode="after")
    def _distances(self) -> CollisionSection:
        if not self.safety_m < self.influence_m:
            raise problems_error([("safety_m", f"{self.safety_m!r} m must be below "
                                   f"influence_m = {self.influence_m!r} m")])
        return self

    def build(self, robot: RobotModel, q0: np.ndarray) -> CollisionLimit:
        """The :class:`~uamqp.qp.collision.CollisionLimit` of ``robot`` started at ``q0``."""
        from uamqp.qp.collision import CollisionLimit
        from uamqp.robot.collision import CollisionModel

        model = CollisionModel.from_robot(robot, q0=q0, uav=self.uav,
                                          link_radius_m=self.link_radius_m,
                                          ground_z_m=self.ground_z_m,
                                          arm_shapes=self.arm_shapes)
        return CollisionLimit(model, self.influence_m, self.safety_m, self.approach_speed_m_s)
