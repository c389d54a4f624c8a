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
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
from pydantic import (
    Field,
    PrivateAttr,
    ValidationInfo,
    model_validator,
)

from uamqp.core.tasks import TaskSpec
from uamqp.hover_pid import HoverPidParams
from uamqp.payload import PayloadParams
from uamqp.robot.table1 import UamParams
from uamqp.scenarios.model import SPATIAL_SOURCES, TABLE1_FIELDS, ModelSpec
from uamqp.scenarios.sections import (
    TABLE1_MISMATCH,
    CollisionSection,
    HoverPidSpec,
    IkSpec,
    InitialSpec,
    MethodSpec,
    OutputSpec,
    PaperSpec,
    PayloadSpec,
    TaskSection,
    ValidationSpec,
)
from uamqp.scenarios.trajectory import (
    CircleSpec,
    LoadPickingSpec,
    TrajectorySpec,
)
from uamqp.scenarios.values import (
    MAX_IK_STEPS,
    MAX_SIM_STEPS,
    problems_error,
)
from uamqp.scenarios.values import Spec as _Spec
from uamqp.trajectories.spatial import SpatialTrajectory

if TYPE_CHECKING:  # imported where used: the schema itself needs no Pinocchio (the CLI checks
    # a scenario file before the pipeline is imported)
    from uamqp.core.methods import ExactOptions
    from uamqp.core.planner import PlanOptions
    from uamqp.robot.model import RobotModel
    from uamqp.simulation.validation import SimulationSettings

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
    task: TaskSection | None = None
    collision: CollisionSection | None = None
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
                and any(model.get(k) is not None for k in SPATIAL_SOURCES)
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
        """The Table 1 model's parameters (:meth:`ModelSpec.table1_params`)."""
        return self.model.table1_params()

    def build_robot(self, params: UamParams | None = None) -> RobotModel:
        """The robot of the ``model`` section (:meth:`ModelSpec.build`; ``params``: the Table 1
        model's replacement, the simulated robot of a mismatch)."""
        return self.model.build(self.name, self._base_dir, params)

    def initial_theta(self, robot: RobotModel) -> np.ndarray:
        """(n,) initial arm coordinates of ``robot`` (:meth:`InitialSpec.build`)."""
        return self.initial.build(robot, self.model)

    def build_trajectory(self, start: np.ndarray) -> SpatialTrajectory:
        """The EE path from the initial EE position ``start`` (3,), m."""
        return self.trajectory.build(start, self.payload_params(), self.model.gravity_mps2)

    def task_spec(self) -> TaskSpec:
        """The core's rows of the ``task`` section; when absent, every row the base can act on
        (:meth:`~uamqp.core.tasks.TaskSpec.default_for`: on a planar base the paper's x, z
        and pitch)."""
        if self.task is None:
            return TaskSpec.default_for(self.model.base_kind)
        return self.task.build()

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
        from uamqp.core.planner import PlanOptions

        return PlanOptions(dt_s=self.ik.dt_s, integrator=self.ik.integrator,
                           ee_feedback_gain_per_s=self.ik.ee_feedback_gain_per_s)

    def simulation_settings(self) -> SimulationSettings:
        from uamqp.simulation.validation import SimulationSettings

        act = self.validation.actuators
        return SimulationSettings(mode=self.validation.mode, dt_s=self.validation.dt_s,
                                  actuators=None if act is None else act.settings())

    def exact_options(self) -> ExactOptions:
        from uamqp.core.methods import ExactOptions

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
        if self.collision is None:
            exclude["collision"] = True
        # unset keys added later stay out, so that earlier files keep their digest
        exclude["validation"] = {k for k in ("model", "actuators")
                                 if getattr(self.validation, k) is None}
        out = self.model_dump(mode="json", exclude=exclude)
        for lim in (out["model"].get("joint_limits") or {}).values():
            if lim.get("effort_Nm") is None:
                lim.pop("effort_Nm", None)
        return out

    def _unused_model_fields(self) -> set[str]:
        m = self.model
        if m.source == "table1":
            return {k for k in ModelSpec.model_fields
                    if k not in TABLE1_FIELDS and getattr(m, k) is None}
        keep = ("gravity_mps2",) if m.source != "arm" else (
            "gravity_mps2", "uav_mass_kg", "uav_inertia_kgm2")
        return ({k for k in TABLE1_FIELDS if k not in keep}
                | {k for k in ModelSpec.model_fields if getattr(m, k) is None})

    def digest(self) -> str:
        """First 12 hex digits of the sha256 of the canonical JSON of :meth:`resolved`."""
        text = json.dumps(self.resolved(), sort_keys=True, separators=(",", ":"),
                          ensure_ascii=True, allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]

