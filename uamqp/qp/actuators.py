"""Actuator limits of the QP step as bands |A dq - c| <= beta in N m (docs/actuators.md).

Each limit is an object with ``compute_qp_band(state, rows, dt, torque_rhs=None) -> (A, c)
| None`` over the step's unknowns dq (n,) (the commanded arm rates, rad/s) and a fixed
half-width ``band_half_width_Nm(dt)``; the step QP takes them as bounded rows with an
exact-penalty slack (:func:`uamqp.qp.formulation.actuator_rows`). The same limit as hard
rows G dq <= h is ``compute_qp_inequalities`` (pink's interface). ``reset()`` before a run
and ``commit(dq)`` after every step (the rate the step applied), as
:class:`~uamqp.core.methods.IkMethod`.

* :class:`JointTorqueLimit`: |tau_j| <= effort_j, tau = RNEA(q, v_k, a, f_ext) with the
  acceleration the step implies, affine in dq (below), and the load's force on the EE.
* :class:`StaticTorqueLimit`: the weight torque at the next configuration within a
  fraction of the effort (the overloads the one-step row cannot recover from kept out).
* :class:`TorqueRateLimit`: |tau_R(k) - tau_R(k-1)| <= tau_rate_max dt on the reaction-torque
  rows (Eq. 34, tau_R = (f dq - b)/dt).
* :func:`reaction_torque_bound`: the ``bounded`` torque mode's tau_max from the rotors'
  allocation margin (``tau_max_Nm: auto``), and :func:`resolve_tau_max`.

**Joint torque row.** The commanded rate is held over the step, so the step's arm
acceleration is a_m = (dq - dq_prev)/dt. The momentum model carries the base: at q_k with
momentum h_k the base rate of an arm rate dq is v_b(dq) = M_bb^-1 (p_b - M_bm dq) (Eqs.
23-24, ``CoreRows.base_rate``), so over the step a_b = (v_b(dq) - v_b(dq_prev))/dt = -X a_m,
X = M_bb^-1 M_bm: the base recoils so that its generalised momentum is conserved (the base
rows of the equations of motion, M_bb a_b + M_bm a_m = 0, hold with the wrench n_b that
keeps the hover, the external forces entering the next step's h). The arm rows of RNEA,

    tau = M_mb a_b + M_mm a_m + n_m(q, v_k) = S (dq - dq_prev)/dt + n_m(q, v_k),
    S   = M_mm - M_mb M_bb^-1 M_bm   (the floating-base, "locked-momentum" arm inertia),
    v_k = (v_b(dq_prev), dq_prev),

with n_m (Coriolis, centrifugal, gravity on the joints) at the state's velocity. The base's
own acceleration from the net external wrench, M_bb^-1 (Q_b - n_b) (thrust minus weight,
the PID torque), is left out: it is zero at the hover equilibrium, and ~1e-2 of the arm
terms in the shipped cases. |tau_j| <= e_j is then two rows per joint with a finite effort,
scaled by dt (rad/s units): +-S_j dq <= dt (e_j -+ n_j) +- S_j dq_prev. After a grasp the
load's force F on the EE (Eqs. 35-36, :meth:`JointTorqueLimit.set_ee_force`) adds RNEA's
-J_m^T F to tau_0.

**Torque-rate rows.** With tau_R(dq) = (F dq - b)/dt (F = ``rows.F``, b the torque rows'
right-hand side, ``torque_rhs``) and tau_R,prev the reaction torque of the step committed
last (0 at the start, at rest): +-F dq <= +-(b + dt tau_R,prev) + dt^2 rate_max.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np
import pinocchio as pin

from uamqp.core.rows import CoreRows, full_velocity
from uamqp.errors import ParameterError
from uamqp.qp.options import AXES, QpOptions
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState
from uamqp.simulation.actuators import RotorSet

Inequalities = tuple[np.ndarray, np.ndarray]


class ActuatorLimit(ABC):
    """A limit of the step QP: G dq <= h, or None when it has no row this step."""

    label = "actuator limit"

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget the previous step (a run starts at rest)."""

    def commit(self, dq: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Told the rate the step applied."""

    row_names: tuple[str, ...] = ()  # one per band row (what a relaxed step names)

    def band_half_width_Nm(self, dt: float) -> np.ndarray:
        """(k,) beta of the band rows, N m (fixed for a run: the step QP's bounded rows)."""
        raise NotImplementedError

    @abstractmethod
    def compute_qp_band(self, state: RobotState, rows: CoreRows, dt: float,
                        torque_rhs: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray] | None:
        """(A (k, n), c (k,)) with the limit |A dq - c| <= beta (``band_half_width_Nm``) in
        N m units, or None. The step QP takes these as bounded rows with an exact-penalty
        slack (docs/actuators.md, "Feasible by construction").

        Args:
            state: the state at q_k (``RobotState.update`` done); rows: the step's rows at
                that state and momentum; dt: the step, s; torque_rhs: (n_tau,) b of the
                torque rows (Eq. 34), kg m^2/s (limits on the reaction torque need it).
        """

    def compute_qp_inequalities(self, state: RobotState, rows: CoreRows, dt: float,
                                torque_rhs: np.ndarray | None = None) -> Inequalities | None:
        """The band as hard rows: (G (2k, n), h (2k,)) with G dq <= h in rad/s units
        (G = dt [A; -A], h = dt [beta + c; beta - c]), or None."""
        band = self.compute_qp_band(state, rows, dt, torque_rhs)
        if band is None:
            return None
        A, c = band
        beta = self.band_half_width_Nm(dt)
        G = A * dt
        return np.vstack((G, -G)), np.concatenate(((beta + c) * dt, (beta - c) * dt))


class JointTorqueLimit(ActuatorLimit):
    """|tau_j| <= effort_j on every arm joint with a finite effort (module docstring).

    Args:
        robot: the IK's model; effort_Nm: (n,) efforts, N m (N for prismatic joints); None:
            the model's (URDF ``effort``, ``model.joint_limits.<name>.effort_Nm``); inf: none.

    Raises:
        ParameterError: an effort <= 0 or NaN, or the wrong count.
    """

    label = "joint torque"  # what a relaxed step's reason names

    def __init__(self, robot: RobotModel, effort_Nm: Sequence[float] | None = None) -> None:
        e = robot.effort_Nm if effort_Nm is None else np.asarray(effort_Nm, dtype=float)
        if e.shape != (robot.n,):
            raise ParameterError("effort_Nm", list(np.ravel(e)),
                                 f"one effort per arm joint ({robot.n}), N m")
        for name, ej in zip(robot.arm_names, e.tolist()):
            if not ej > 0:  # NaN too
                raise ParameterError(f"model.joint_limits.{name}.effort_Nm", ej,
                                     "a number > 0 (N m; inf: no limit)")
        self.robot, self.effort = robot, e
        self.active = np.flatnonzero(np.isfinite(e))
        self.all_active = self.active.size == robot.n  # rows of every joint: no row selection
        self.data = robot.model.createData()
        self.nb = robot.nb
        self.dq_prev = np.zeros(robot.n)
        self._upper = np.triu(np.ones((robot.n, robot.n), dtype=bool))
        self.row_names = tuple(robot.arm_names[j] for j in self.active)
        self.F_ee: np.ndarray | None = None

    def reset(self) -> None:
        self.dq_prev[:] = 0.0
        self.F_ee = None

    def commit(self, dq: np.ndarray) -> None:
        self.dq_prev[:] = dq

    def torque_affine(self, state: RobotState, rows: CoreRows, dt: float
                      ) -> tuple[np.ndarray, np.ndarray]:
        """(S / dt (n, n), tau_0 (n,)) with tau(dq) = S dq / dt + tau_0, N m (module
        docstring; tau_0 = n_m(q, v_k) - S dq_prev / dt - J_m^T F_ee, the last term with a
        load force set by :meth:`set_ee_force`)."""
        model, data, nb = self.robot.model, self.data, self.nb
        U = pin.crba(model, data, state.q)  # upper triangle
        Mu = U[nb:, nb:]
        M_mm = np.where(self._upper, Mu, Mu.T)  # symmetric from the upper triangle
        S = M_mm - U[:nb, nb:].T @ rows.X  # M_mm - M_mb M_bb^-1 M_bm
        v_k = full_velocity(state, rows.base_rate(self.dq_prev), self.dq_prev)
        n_m = pin.nonLinearEffects(model, data, state.q, v_k)[nb:]
        tau0 = n_m - S @ self.dq_prev / dt
        if self.F_ee is not None:  # the load on the EE: RNEA's -J^T f_ext, arm rows
            tau0 -= state.J_em[:3].T @ self.F_ee
        return S / dt, tau0

    def set_ee_force(self, F_N: np.ndarray | None) -> None:
        """The load's force on the EE for the coming step, N, world (Eqs. 35-36; None or 0:
        none): its moment -J_m^T F enters tau_0."""
        self.F_ee = None if F_N is None or not np.any(F_N) else np.array(F_N, dtype=float)

    def band_half_width_Nm(self, dt: float) -> np.ndarray:
        return self.effort[self.active]

    def compute_qp_band(self, state, rows, dt, torque_rhs=None):
        if not self.active.size:
            return None
        Sd, tau0 = self.torque_affine(state, rows, dt)
        if self.all_active:
            return Sd, -tau0
        i = self.active
        return Sd[i], -tau0[i]


class StaticTorqueLimit(ActuatorLimit):
    """|g_j(q_{k+1}) - (J_m^T F_ee)_j| <= fraction e_j: the torque that holds the arm and
    the load still at the *next* configuration stays inside a fraction of the effort
    (module docstring, "static row"). The one-step effort row bounds the torque of the step;
    alone it lets the arm walk into configurations whose weight (with the load's) exceeds
    the effort, where no rate can hold it (the arm then sags in the task's null space, a
    fall that grows every step); this row keeps those configurations out, the way the
    viable braking bound keeps the joint ranges (tracking relaxes at the boundary).

        g(q_{k+1}) ~ g(q_k) + dt (dg/dq_b v_b(dq) + dg/dq_m dq),   v_b(dq) = v_free - X dq,

    with dg/dq Pinocchio's ``computeGeneralizedGravityDerivatives`` (tangent space) and
    the load's moment held at its value at q_k.

    Args:
        torque_limit: the step's :class:`JointTorqueLimit` (robot, efforts, load force);
        fraction: of the effort the static torque may take (the rest is for the motion).
    """

    label = "static joint torque"

    def __init__(self, torque_limit: JointTorqueLimit, fraction: float = 0.9) -> None:
        if not (0.0 < fraction <= 1.0):
            raise ParameterError("static torque fraction", fraction, "a number in (0, 1]")
        self.lim, self.fraction = torque_limit, fraction
        self.row_names = torque_limit.row_names
        self.data = torque_limit.robot.model.createData()

    def band_half_width_Nm(self, dt: float) -> np.ndarray:
        return self.fraction * self.lim.effort[self.lim.active]

    def compute_qp_band(self, state, rows, dt, torque_rhs=None):
        lim = self.lim
        if not lim.active.size:
            return None
        model, nb = lim.robot.model, lim.nb
        g = pin.computeGeneralizedGravity(model, self.data, state.q)[nb:]
        D = pin.computeGeneralizedGravityDerivatives(model, self.data, state.q)[nb:]
        if lim.F_ee is not None:
            g = g - state.J_em[:3].T @ lim.F_ee
        Db, Dm = D[:, :nb], D[:, nb:]
        i = lim.active
        A = dt * (Dm - Db @ rows.X)
        c = -(g + dt * Db @ rows.base_free)
        if lim.all_active:
            return A, c
        return A[i], c[i]


class TorqueRateLimit(ActuatorLimit):
    """|tau_R,a(k) - tau_R,a(k-1)| <= rate_max_a dt on the task's reaction-torque rows
    (module docstring).

    Args:
        rate_max_Nm_s: N m/s, one number or one per torque row of the task (> 0).
    """

    label = "torque rate"  # what a relaxed step's reason names

    def __init__(self, rate_max_Nm_s: float | Sequence[float]) -> None:
        r = np.atleast_1d(np.asarray(rate_max_Nm_s, dtype=float))
        if r.ndim != 1 or not r.size or not np.all(r > 0) or not np.isfinite(r).all():
            raise ParameterError("tau_rate_max_Nm_s", np.ravel(r).tolist(),
                                 "a finite number > 0 (N m/s) or one per torque axis")
        self.rate = r
        self.tau_prev: np.ndarray | None = None
        self._rate_k: np.ndarray | None = None  # the rate per row, for _n_rows rows
        self._F: np.ndarray | None = None
        self._b: np.ndarray | None = None
        self._dt = 0.0
        self._n_rows: int | None = None

    def reset(self) -> None:
        self.tau_prev = None
        self._F = self._b = None

    def reaction_torque(self, dq: np.ndarray) -> np.ndarray:
        """tau_R (n_tau,) N m of the rate ``dq`` on the rows of the last computed step."""
        if self._F is None:
            raise ValueError("no step computed yet")
        return (self._F @ dq - self._b) / self._dt

    def commit(self, dq: np.ndarray) -> None:
        if self._F is not None:
            self.tau_prev = self.reaction_torque(dq)

    def band_half_width_Nm(self, dt: float) -> np.ndarray:
        if self._n_rows is None:
            raise ValueError("the number of torque rows is not known yet (set_rows)")
        return np.broadcast_to(self.rate, (self._n_rows,)) * dt

    def set_rows(self, axes: Sequence[str]) -> None:
        """The task's zero-torque axes (one band row each), checked against the rates."""
        if self.rate.size not in (1, len(axes)):
            raise ParameterError("tau_rate_max_Nm_s", self.rate.tolist(),
                                 f"one number or {len(axes)} (one per torque row)")
        self._n_rows = len(axes)
        self.row_names = tuple(axes)

    def compute_qp_band(self, state, rows, dt, torque_rhs=None):
        F = rows.F
        if not F.shape[0]:
            return None
        if torque_rhs is None or np.shape(torque_rhs) != (F.shape[0],):
            raise ParameterError("torque_rhs", None if torque_rhs is None
                                 else np.ravel(torque_rhs).tolist(),
                                 f"the {F.shape[0]} torque rows' right-hand side (kg m^2/s)")
        rate = self._rate_k
        if rate is None or rate.shape != (F.shape[0],):  # once per row count
            rate = (np.broadcast_to(self.rate, (F.shape[0],)) if self.rate.size == 1
                    else self.rate)
            if rate.shape != (F.shape[0],):
                raise ParameterError("tau_rate_max_Nm_s", self.rate.tolist(),
                                     f"one number or {F.shape[0]} (one per torque row)")
            self._rate_k = rate
        self._F, self._b, self._dt = F.copy(), np.array(torque_rhs, dtype=float), dt
        if self._n_rows is None:
            self._n_rows = F.shape[0]
        prev = np.zeros(F.shape[0]) if self.tau_prev is None else self.tau_prev
        return F / dt, self._b / dt + prev


def reaction_torque_bound(rotors: RotorSet, total_mass_kg: float, gravity_mps2: float
                          ) -> dict[str, float]:
    """tau_max per body axis (roll, pitch, yaw), N m: the rotors' torque margin at the hover
    thrust m_T g (:meth:`RotorSet.torque_margin`, one LP per axis and sign)."""
    if not (math.isfinite(total_mass_kg) and total_mass_kg > 0):
        raise ParameterError("total_mass_kg", total_mass_kg, "a finite number > 0 (kg)")
    return rotors.torque_margin(total_mass_kg * gravity_mps2)


def resolve_tau_max(options: QpOptions, tau_max_Nm: Mapping[str, float]) -> QpOptions:
    """``options`` with every ``tau_max_Nm: auto`` (whole or per axis) replaced by
    ``tau_max_Nm[axis]`` (:func:`reaction_torque_bound`); unchanged without ``auto``.

    Raises:
        ParameterError: a margin <= 0 on an axis that needs it (the rotors cannot reject
            any torque there at hover).
    """
    per = {a: options.axis("tau_max_Nm", a, resolve=False) for a in AXES}
    if not any(x == "auto" for x in per.values()):
        return options
    out = {}
    for a, x in per.items():
        if x == "auto":
            t = float(tau_max_Nm[a])
            if not (t > 0 and math.isfinite(t)):
                raise ParameterError(f"method.options.tau_max_Nm.{a}", "auto",
                                     f"a rotor torque margin > 0 at hover (got {t!r} N m)")
            x = min(t, 1e3)
        out[a] = x
    return replace(options, tau_max_Nm=options.frozen_axes(out))
