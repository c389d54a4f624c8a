"""The generic robot model of an aerial manipulator: one Pinocchio model plus the indices and
conventions every solver, simulator and report of the spatial core reads.

Two base kinds share every algorithm downstream:

* ``planar``: PX -> PZ -> R(0,-1,0), nb = 3, the paper's x-z robot (Sec. 2);
* ``free_flyer``: Pinocchio's free-flyer root joint, nb = 6, q_b = (p [m], quaternion xyzw),
  v_b = (linear, angular) velocity of the root frame expressed in the root frame.

The UAV is the root body (Pinocchio merges links fixed to it, such as an arm's mounting
plate, into it). Its CoG ``B`` -- where thrust acts and about which the reaction torque and
the system's angular momentum are taken -- is the root link's own inertial origin (for a
URDF) or the UAV body's CoG (parametric models); a frame ``uav_cog`` sits there with the
root frame's orientation.

Arm joints are every movable joint after the base, in Pinocchio's order; each has one DOF.
Revolute and prismatic joints have nq = nv = 1; a continuous joint stores (cos, sin) in q.
The solvers work on arm *coordinates* ``theta`` (n,), one per DOF (angle in rad or
displacement in m), converted with :meth:`RobotModel.configuration` and
:meth:`RobotModel.arm_coordinates`; only the base lives on a Lie group.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import pinocchio as pin

from uamqp.errors import ModelError, ParameterError

BaseKind = Literal["planar", "free_flyer"]
BASE_DOF = {"planar": 3, "free_flyer": 6}
JointKind = Literal["revolute", "continuous", "prismatic"]
UAV_COG_FRAME = "uav_cog"
EE_PAYLOAD_BODY = "payload"


@dataclass(frozen=True)
class ArmJoint:
    """One arm DOF.

    Attributes:
        name: Pinocchio joint name; joint_id: its index; kind: revolute, continuous or
        prismatic; idx_q, idx_v: first index in q and v; q_min, q_max: position limits
        (rad or m; +-inf for continuous joints); dq_max: speed limit (rad/s or m/s);
        effort_Nm: actuator effort limit (N m, or N for a prismatic joint; inf: not given).
    """

    name: str
    joint_id: int
    kind: JointKind
    idx_q: int
    idx_v: int
    q_min: float
    q_max: float
    dq_max: float
    effort_Nm: float = math.inf

    @property
    def nq(self) -> int:
        return 2 if self.kind == "continuous" else 1


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A UAM as the spatial core sees it (module docstring).

    Attributes:
        name: model name (for reports).
        model: the Pinocchio model (no payload; see :meth:`with_payload`).
        base: ``planar`` or ``free_flyer``.
        uav_joint: joint index whose body is the UAV (planar: the phi joint; free flyer: 1).
        arm: the arm DOF, from the UAV outwards in Pinocchio order.
        ee_frame: frame index of the end-effector; ee_frame_name: its name.
        uav_frame: frame index of ``uav_cog`` (at B, root-frame orientation).
        payload_kg: point mass fixed at the EE in this model (0 if none).
        source: where the model came from (URDF path(s) or "parametric").
    """

    name: str
    model: pin.Model
    base: BaseKind
    uav_joint: int
    arm: tuple[ArmJoint, ...]
    ee_frame: int
    ee_frame_name: str
    uav_frame: int
    payload_kg: float = 0.0
    source: str = "parametric"
    meta: dict = field(default_factory=dict, compare=False)

    # -- dimensions -----------------------------------------------------------------------
    @property
    def nb(self) -> int:
        """Base DOF: 3 (planar) or 6 (free flyer)."""
        return BASE_DOF[self.base]

    @property
    def n(self) -> int:
        """Arm DOF."""
        return len(self.arm)

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def arm_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.arm)

    @property
    def q_min(self) -> np.ndarray:
        return np.array([j.q_min for j in self.arm])

    @property
    def q_max(self) -> np.ndarray:
        return np.array([j.q_max for j in self.arm])

    @property
    def dq_max(self) -> np.ndarray:
        return np.array([j.dq_max for j in self.arm])

    @property
    def effort_Nm(self) -> np.ndarray:
        """(n,) actuator effort limits, N m (N for prismatic joints); inf where not given."""
        return np.array([j.effort_Nm for j in self.arm])

    @property
    def gravity_mps2(self) -> float:
        """|g|, m/s^2 (gravity acts along world -z)."""
        return float(-self.model.gravity.linear[2])

    @property
    def total_mass_kg(self) -> float:
        """m_T of this model (includes ``payload_kg`` if one is attached)."""
        return float(sum(self.model.inertias[i].mass for i in range(self.model.njoints)))

    @property
    def uav_mass_kg(self) -> float:
        """Mass of the UAV body (with everything fixed to it), kg."""
        return float(self.model.inertias[self.uav_joint].mass)

    # -- configurations -------------------------------------------------------------------
    def base_configuration(self, pose: np.ndarray | None = None) -> np.ndarray:
        """q_b from a base pose: planar (x, z, phi) of B; free flyer (x, y, z, qx, qy, qz, qw)
        of the root frame, or (x, y, z) (identity attitude), or None (origin)."""
        nqb = 3 if self.base == "planar" else 7
        out = np.zeros(nqb)
        if self.base == "free_flyer":
            out[6] = 1.0
        if pose is None:
            return out
        p = np.asarray(pose, dtype=float).reshape(-1)
        if self.base == "planar" and p.size == 3:
            out[:] = p
        elif self.base == "free_flyer" and p.size in (3, 7):
            out[: p.size] = p
            if p.size == 7:
                nrm = float(np.linalg.norm(p[3:]))
                if not (nrm > 0 and math.isfinite(nrm)):
                    raise ParameterError("base_pose", list(p), "a non-zero quaternion")
                out[3:] = p[3:] / nrm
        else:
            raise ParameterError("base_pose", list(p), "(x, z, phi) for a planar base; "
                                 "(x, y, z) or (x, y, z, qx, qy, qz, qw) for a free flyer")
        return out

    def configuration(self, theta: np.ndarray, base_pose: np.ndarray | None = None
                      ) -> np.ndarray:
        """Full Pinocchio q from arm coordinates ``theta`` (n,) and a base pose."""
        q = pin.neutral(self.model)
        nqb = 3 if self.base == "planar" else 7
        q[:nqb] = self.base_configuration(base_pose)
        self.set_arm(q, theta)
        return q

    def set_arm(self, q: np.ndarray, theta: np.ndarray) -> None:
        """Write arm coordinates ``theta`` (n,) into ``q`` in place."""
        for j, th in zip(self.arm, theta):
            if j.kind == "continuous":
                q[j.idx_q] = math.cos(th)
                q[j.idx_q + 1] = math.sin(th)
            else:
                q[j.idx_q] = th

    def arm_coordinates(self, q: np.ndarray) -> np.ndarray:
        """(n,) arm coordinates of ``q`` (continuous joints as atan2(sin, cos))."""
        out = np.empty(self.n)
        for i, j in enumerate(self.arm):
            if j.kind == "continuous":
                out[i] = math.atan2(q[j.idx_q + 1], q[j.idx_q])
            else:
                out[i] = q[j.idx_q]
        return out

    @property
    def arm_v_indices(self) -> np.ndarray:
        return np.array([j.idx_v for j in self.arm], dtype=int)

    @property
    def base_v_indices(self) -> np.ndarray:
        return np.arange(self.nb)

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """q (+) v dt on the configuration Lie group (Pinocchio ``integrate``)."""
        return pin.integrate(self.model, q, v * dt)

    # -- variants -------------------------------------------------------------------------
    def with_payload(self, mass_kg: float) -> RobotModel:
        """The same robot with a point mass ``mass_kg`` fixed at the EE (Sec. 7, after the
        grasp)."""
        if not (math.isfinite(mass_kg) and mass_kg >= 0):
            raise ParameterError("payload.mass_kg", mass_kg, "a finite number >= 0 (kg)")
        if mass_kg == 0:
            return self
        m = self.model.copy()
        fr = m.frames[self.ee_frame]
        pl = fr.placement
        m.appendBodyToJoint(fr.parentJoint, pin.Inertia(mass_kg, pl.translation,
                                                        np.zeros((3, 3))), pin.SE3.Identity())
        return replace(self, model=m, payload_kg=self.payload_kg + float(mass_kg))

    def with_limits(self, overrides: dict[str, dict[str, float]]) -> RobotModel:
        """Arm limits overridden per joint name: ``{name: {q_min, q_max, dq_max,
        effort_Nm}}``.

        Raises:
            ParameterError: unknown joint name (with the known names) or bad values.
        """
        names = self.arm_names
        arm = list(self.arm)
        for name, lim in overrides.items():
            if name not in names:
                import difflib

                near = difflib.get_close_matches(name, names, n=3, cutoff=0.3)
                raise ParameterError(f"model.joint_limits.{name}", name,
                                     f"an arm joint name: {', '.join(names)}"
                                     + (f" (nearest: {', '.join(near)})" if near else ""))
            i = names.index(name)
            j = arm[i]
            unknown = set(lim) - {"q_min", "q_max", "dq_max", "effort_Nm"}
            if unknown:
                raise ParameterError(f"model.joint_limits.{name}", sorted(unknown),
                                     "keys among q_min, q_max, dq_max, effort_Nm")
            new = replace(j, **{k: float(v) for k, v in lim.items()})
            if not new.q_min < new.q_max:
                raise ParameterError(f"model.joint_limits.{name}.q_min", new.q_min,
                                     f"< q_max = {new.q_max}")
            if not (new.dq_max > 0 and math.isfinite(new.dq_max)):
                raise ParameterError(f"model.joint_limits.{name}.dq_max", new.dq_max,
                                     "a finite number > 0")
            if not new.effort_Nm > 0:  # inf allowed: no effort limit
                raise ParameterError(f"model.joint_limits.{name}.effort_Nm", new.effort_Nm,
                                     "a number > 0 (N m; inf: no limit)")
            arm[i] = new
        return replace(self, arm=tuple(arm))


def arm_joints_of(model: pin.Model, first_arm_joint: int) -> tuple[ArmJoint, ...]:
    """Every joint with index >= ``first_arm_joint`` as an :class:`ArmJoint`, with limits
    from ``model`` (lower/upperPositionLimit, velocityLimit, effortLimit: Pinocchio's default
    max-float and a URDF ``effort="0"`` mean "not given", inf).

    Raises:
        ModelError: a joint with more than one DOF (spherical, planar, ...) in the arm.
    """
    out = []
    for jid in range(first_arm_joint, model.njoints):
        jm = model.joints[jid]
        sname = jm.shortname()
        nq, nv = jm.nq, jm.nv
        if nv != 1:
            raise ModelError(f"model.joint.{model.names[jid]}",
                             f"{sname} has {nv} DOF; arm joints must have one (revolute, "
                             "continuous or prismatic)")
        if nq == 2:
            kind: JointKind = "continuous"
            lo, hi = -math.inf, math.inf
        else:
            kind = "prismatic" if sname.startswith("JointModelP") else "revolute"
            lo = float(model.lowerPositionLimit[jm.idx_q])
            hi = float(model.upperPositionLimit[jm.idx_q])
        vmax = float(model.velocityLimit[jm.idx_v])
        effort = float(model.effortLimit[jm.idx_v])
        if effort < 0 or math.isnan(effort):
            raise ModelError(f"model.joint.{model.names[jid]}",
                             f"effort limit {effort!r}: expected a number >= 0 (N m)")
        effort = effort if 0 < effort < 1e300 else math.inf
        out.append(ArmJoint(model.names[jid], jid, kind, jm.idx_q, jm.idx_v, lo, hi, vmax,
                            effort))
    return tuple(out)
