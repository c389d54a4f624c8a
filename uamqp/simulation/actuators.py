"""Actuator models of the validation simulator: the UAV's rotors and the arm's servos
(docs/actuators.md).

**Rotors.** Rotor i sits at p_i (m, UAV body frame, from the CoG B), pushes along its unit
axis a_i (body frame) with thrust T_i in [0, T_max] (N) and, spinning with sense s_i = +-1
about a_i (right hand), loads the body with the drag torque -s_i c T_i a_i (c =
``drag_coefficient_m``, N m per N). The wrench on the UAV at B, body frame, is

    F   = sum_i T_i a_i,        tau = sum_i T_i (p_i x a_i - s_i c a_i).

The hover controller asks for the thrust U1 along body z and the torque tau_B (3); the
allocation matrix A (4, N), rows [e_z . a_i; p_i x a_i - s_i c a_i], maps the rotor
thrusts to (U1, tau_B). :meth:`RotorSet.allocate` gives the thrusts of a demand: the
minimum-norm T = A^+ w when it lies in the bounds, else the bounded least squares
min |D (A T - w)|^2, 0 <= T <= T_max, with D = diag(1, 1, 1, ``yaw_priority``) (the rotors
give up yaw first, as flight controllers' mixers do); the step is then *saturated*.

**Torque margin** (:meth:`RotorSet.torque_margin`): per body axis e the largest |t| such that
the hover wrench plus t e is producible, w = (m g, t e), 0 <= T <= T_max: two small linear
programs per axis (max t and min t), solved once at load. Its minimum over the two signs is
the reaction torque the attitude loop can still reject about that axis while hovering.

**Servos** (:class:`ServoSettings`): each arm joint follows its commanded trajectory through
a PD servo, ``tau_j = sat(I_j (2 zeta w (dtheta_ref - dtheta) + w^2 (theta_ref - theta)),
+-effort_j)``, w = 2 pi ``bandwidth_hz``, I_j the joint's floating-base effective
inertia at the start (the diagonal of M_mm - M_mb M_bb^-1 M_bm).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uamqp.errors import ParameterError

AXES = ("roll", "pitch", "yaw")


def _finite(field: str, value, allowed: str, lo: float = -math.inf, lo_open: bool = False,
            hi: float = math.inf) -> float:
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
          and math.isfinite(value) and (value > lo if lo_open else value >= lo)
          and value <= hi)
    if not ok:
        raise ParameterError(field, value, allowed)
    return float(value)


@dataclass(frozen=True)
class Rotor:
    """One rotor: position ``xyz_m`` from the UAV CoG B and thrust ``axis`` (unit, body
    frame), spin sense ``spin`` (+1: positive about the axis, right hand; -1 the other)."""

    xyz_m: tuple[float, float, float]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    spin: int = 1


class RotorSet:
    """The rotors of a UAV and their allocation (module docstring).

    Args:
        rotors: at least 4 :class:`Rotor`; thrust_max_N: T_max per rotor, N (> 0);
        drag_coefficient_m: c, N m of drag torque per N of thrust (>= 0);
        yaw_priority: weight of the yaw row in a saturated allocation, in (0, 1].
        field: the scenario key named by errors.

    Raises:
        ParameterError: fewer than 4 rotors, a zero axis, a spin not +-1, a bad number, or
            an allocation matrix of rank < 4 (the rotors cannot produce every (U1, tau)).
    """

    def __init__(self, rotors: Sequence[Rotor], thrust_max_N: float,
                 drag_coefficient_m: float, yaw_priority: float = 0.1,
                 field: str = "validation.actuators.rotors") -> None:
        if len(rotors) < 4:
            raise ParameterError(f"{field}.rotors", len(rotors), "at least 4 rotors")
        self.thrust_max_N = _finite(f"{field}.thrust_max_N", thrust_max_N,
                                    "a finite number > 0 (N)", lo=0.0, lo_open=True)
        self.drag_coefficient_m = _finite(f"{field}.drag_coefficient_m", drag_coefficient_m,
                                          "a finite number >= 0 (N m per N)", lo=0.0)
        self.yaw_priority = _finite(f"{field}.yaw_priority", yaw_priority,
                                    "a number in (0, 1]", lo=0.0, lo_open=True, hi=1.0)
        P, Ax, S = [], [], []
        for i, r in enumerate(rotors):
            p = np.array(r.xyz_m, dtype=float)
            a = np.array(r.axis, dtype=float)
            if p.shape != (3,) or not np.isfinite(p).all():
                raise ParameterError(f"{field}.rotors[{i}].xyz_m", r.xyz_m, "3 finite numbers, m")
            na = float(np.linalg.norm(a)) if a.shape == (3,) else math.nan
            if not (na > 0 and math.isfinite(na)):
                raise ParameterError(f"{field}.rotors[{i}].axis", r.axis,
                                     "3 finite numbers, not all zero")
            if r.spin not in (1, -1) or isinstance(r.spin, bool):
                raise ParameterError(f"{field}.rotors[{i}].spin", r.spin, "+1 or -1")
            P.append(p)
            Ax.append(a / na)
            S.append(float(r.spin))
        self.rotors = tuple(rotors)
        self.positions = np.array(P)
        self.axes = np.array(Ax)
        self.spins = np.array(S)
        c = self.drag_coefficient_m
        moments = np.cross(self.positions, self.axes) - c * self.spins[:, None] * self.axes
        self.force_matrix = self.axes.T  # (3, N): F = force_matrix T
        self.moment_matrix = moments.T  # (3, N): tau = moment_matrix T
        self.A = np.vstack((self.axes[:, 2][None], self.moment_matrix))  # (4, N)
        if np.linalg.matrix_rank(self.A) < 4:
            raise ParameterError(f"{field}.rotors", [list(r.xyz_m) for r in rotors],
                                 "rotors whose allocation matrix [e_z . a_i; p_i x a_i - "
                                 "s_i c a_i] has rank 4 (thrust and 3 torques producible)")
        self._pinv = np.linalg.pinv(self.A)
        self._D = np.array([1.0, 1.0, 1.0, self.yaw_priority])

    @property
    def count(self) -> int:
        return len(self.rotors)

    @classmethod
    def star(cls, count: int, arm_length_m: float, thrust_max_N: float,
             drag_coefficient_m: float, first_angle_rad: float = 0.0,
             first_spin: int = 1, yaw_priority: float = 0.1,
             field: str = "validation.actuators.rotors") -> RotorSet:
        """``count`` coplanar rotors, axes +z, on a circle of radius ``arm_length_m`` at
        angles first_angle + 2 pi i / count, spins alternating from ``first_spin``
        (a quadrotor in X configuration: count 4, first angle pi/4)."""
        if isinstance(count, bool) or not isinstance(count, int) or not 4 <= count <= 16:
            raise ParameterError(f"{field}.count", count, "an integer in [4, 16]")
        L = _finite(f"{field}.arm_length_m", arm_length_m, "a finite number > 0 (m)",
                    lo=0.0, lo_open=True)
        rotors = []
        for i in range(count):
            ang = first_angle_rad + 2.0 * math.pi * i / count
            rotors.append(Rotor((L * math.cos(ang), L * math.sin(ang), 0.0), (0.0, 0.0, 1.0),
                                first_spin if i % 2 == 0 else -first_spin))
        return cls(rotors, thrust_max_N, drag_coefficient_m, yaw_priority, field)

    def wrench(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F (3,) N, tau (3,) N m) on the UAV at B, body frame, of the thrusts T (N,)."""
        return self.force_matrix @ T, self.moment_matrix @ T

    def allocate(self, U1: float, tau_body: Sequence[float]) -> tuple[np.ndarray, bool]:
        """Rotor thrusts (N,) N for the demand (U1 N, tau_body (3,) N m) and whether they
        saturated (module docstring)."""
        w = np.array([U1, *tau_body], dtype=float)
        T = self._pinv @ w
        Tm = self.thrust_max_N
        if T.min() >= 0.0 and T.max() <= Tm:
            return T, False
        from scipy.optimize import lsq_linear

        D = self._D
        sol = lsq_linear(self.A * D[:, None], w * D, bounds=(0.0, Tm), method="bvls",
                         tol=1e-12)
        return np.clip(sol.x, 0.0, Tm), True

    def torque_margin(self, hover_thrust_N: float) -> dict[str, float]:
        """Per body axis (roll, pitch, yaw) the largest |t| (N m) such that (U1 = hover
        thrust, t e_axis) is producible with 0 <= T_i <= T_max (two LPs per axis, module
        docstring); the minimum over the two signs.

        Raises:
            ParameterError: the hover thrust itself is not producible (T_max too small).
        """
        from scipy.optimize import linprog

        N = self.count
        out = {}
        for k, axis in enumerate(AXES):
            e = np.zeros(4)
            e[1 + k] = 1.0
            A_eq = np.hstack((self.A, -e[:, None]))  # A T - t e = (U1, 0, 0, 0)
            b_eq = np.array([hover_thrust_N, 0.0, 0.0, 0.0])
            bounds = [(0.0, self.thrust_max_N)] * N + [(None, None)]
            best = []
            for sign in (1.0, -1.0):
                c = np.zeros(N + 1)
                c[-1] = -sign  # maximise sign * t
                res = linprog(c, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
                if res.status != 0:
                    raise ParameterError(
                        "validation.actuators.rotors.thrust_max_N", self.thrust_max_N,
                        f"enough thrust to hover: {hover_thrust_N:.6g} N over {N} rotors "
                        f"(linprog: {res.message})")
                best.append(max(sign * float(res.x[-1]), 0.0))
            out[axis] = min(best)
        return out


@dataclass(frozen=True)
class ServoSettings:
    """Joint servos (module docstring): ``bandwidth_hz`` (w = 2 pi bandwidth), damping
    ratio ``damping_ratio``; ``effort_Nm``: one per joint, or None for the model's own
    (URDF ``effort`` / ``model.joint_limits``; inf where not given)."""

    bandwidth_hz: float
    damping_ratio: float = 1.0
    effort_Nm: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        f = "validation.actuators.servo"
        _finite(f"{f}.bandwidth_hz", self.bandwidth_hz, "a number in (0, 1000] Hz", lo=0.0,
                lo_open=True, hi=1000.0)
        _finite(f"{f}.damping_ratio", self.damping_ratio, "a number in (0, 10]", lo=0.0,
                lo_open=True, hi=10.0)
        if self.effort_Nm is not None:
            for i, e in enumerate(self.effort_Nm):
                if isinstance(e, bool) or not isinstance(e, (int, float)) or not e > 0:
                    raise ParameterError(f"{f}.effort_Nm[{i}]", e, "a number > 0 (N m)")

    def efforts(self, model_effort: np.ndarray) -> np.ndarray:
        """(n,) effort limits, N m: this setting's, else the model's."""
        if self.effort_Nm is None:
            return np.asarray(model_effort, dtype=float)
        if len(self.effort_Nm) != len(model_effort):
            raise ParameterError("validation.actuators.servo.effort_Nm", list(self.effort_Nm),
                                 f"one effort per arm joint ({len(model_effort)})")
        return np.array(self.effort_Nm, dtype=float)


@dataclass(frozen=True)
class ActuatorSettings:
    """Actuators of the validation simulator: ``servo`` (None: the joints are imposed
    exactly, the paper's case) and ``rotors`` (None: the hover wrench is applied as asked)."""

    servo: ServoSettings | None = None
    rotors: RotorSet | None = None

    @property
    def ideal(self) -> bool:
        return self.servo is None and self.rotors is None
