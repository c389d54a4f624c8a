"""Velocity-damper rows that keep every collision pair apart (docs/qp.md, "Collision
avoidance"; Faverjon & Tournassoud 1987, Kanoun 2011, OpenSoT's collision constraint).

For a pair at distance d < d_i (influence distance) with witness points p_a, p_b and unit
normal n from a to b, the distance rate over the generalised velocity is
d' = n^T (J_b(p_b) - J_a(p_a)) v = g v (:meth:`CollisionModel.distance_jacobian`). With the
base rate of the momentum model, v_b = base_free - X dq (:meth:`CoreRows.base_rate`,
Eqs. 23-24), it is affine in the arm rates:

    d' = J_d dq + d_0,   J_d = g_m - g_b X,   d_0 = g_b base_free.

The damper, in the discrete time of the step (dq held over dt, d_k+1 = d_k + dt d' to first
order), asks d_k+1 - d_s >= (1 - gamma) (d_k - d_s), gamma = min(xi dt / (d_i - d_s), 1):

    -J_d dq <= d_0 + (gamma / dt) (d - d_s)                                   (one row G dq <= h)

which is the continuous damper d' >= -xi (d - d_s) / (d_i - d_s) while xi dt <= d_i - d_s,
and never lets the first-order distance after the step fall below d_s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uamqp.core.rows import CoreRows
from uamqp.errors import ParameterError
from uamqp.robot.collision import CollisionModel
from uamqp.robot.state import RobotState


@dataclass(frozen=True)
class CollisionRows:
    """The rows ``G dq <= h`` of one step: G (m, n), h (m,) m/s; ``pairs`` the pair name of
    each row (``"link_4 / rotor_2"``), ``distances_m`` (m,) the pairs' distances."""

    G: np.ndarray
    h: np.ndarray
    pairs: tuple[str, ...]
    distances_m: np.ndarray

    def __iter__(self):
        """``G, h = rows``: unpacks as every limit's (G, h)."""
        return iter((self.G, self.h))

    def active(self, dq: np.ndarray, tol: float = 1e-7) -> tuple[str, ...]:
        """The pairs whose row holds with equality at ``dq`` (G dq >= h - tol, m/s): what
        a ``tracking_relaxed`` status names (``collision link_7 / rotor_1``)."""
        return tuple(p for p, a in zip(self.pairs, self.G @ dq - self.h >= -tol) if a)


class CollisionLimit:
    """Velocity dampers for every pair of a :class:`CollisionModel` within ``influence_m``.

    Args:
        model: the robot's collision model.
        influence_m: d_i, m: pairs farther apart contribute no row.
        safety_m: d_s, m, 0 <= d_s < d_i: the distance kept.
        approach_speed_m_s: xi, m/s: the largest approach speed allowed at d = d_i.

    Raises:
        ParameterError: naming ``collision.<field>`` with the value and the allowed range.
    """

    def __init__(self, model: CollisionModel, influence_m: float = 0.05,
                 safety_m: float = 0.01, approach_speed_m_s: float = 0.5) -> None:
        for key, v in (("influence_m", influence_m), ("safety_m", safety_m),
                       ("approach_speed_m_s", approach_speed_m_s)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"collision.{key}", v, "a finite number")
        if not 0 <= safety_m < influence_m:
            raise ParameterError("collision.safety_m", safety_m,
                                 f"0 <= safety_m < influence_m = {influence_m} (m)")
        if not approach_speed_m_s > 0:
            raise ParameterError("collision.approach_speed_m_s", approach_speed_m_s,
                                 "a number > 0 (m/s)")
        self.model = model
        self.screen = model.screen()
        self._names = [p.name for p in model.pairs]
        robot = model.robot
        self._T = np.zeros((robot.nv, robot.n + 1))
        self._T[robot.nb:, :-1] = -np.eye(robot.n)
        self.d_i, self.d_s, self.xi = float(influence_m), float(safety_m), float(
            approach_speed_m_s)

    def gain(self, dt: float) -> float:
        """gamma / dt, 1/s: gamma = min(xi dt / (d_i - d_s), 1) (module docstring)."""
        gamma = self.xi * dt / (self.d_i - self.d_s)
        return (gamma if gamma < 1.0 else 1.0) / dt

    def reset(self) -> None:
        """Forget the distance bounds of the previous run (the next state checks every
        pair, :class:`~uamqp.robot.collision.DistanceScreen`)."""
        self.screen.reset()

    def commit(self, dq: np.ndarray) -> None:
        """Nothing kept from the command (the bounds follow the states)."""

    def compute_qp_inequalities(self, state: RobotState, rows: CoreRows, dt: float,
                                torque_rhs: np.ndarray | None = None) -> CollisionRows | None:
        """The rows ``G dq <= h`` for the pairs within d_i at ``state`` (module docstring),
        or None when no pair is within it.

        Args:
            state: the robot state of the step (``update`` called: joint placements and
                Jacobians current). rows: the step's :class:`CoreRows` (X, base_free).
            dt: the step, s.
        """
        model, data = self.model, state.data
        near = model.screened_distances(self.screen, data, state.q, self.d_i)
        if not near:
            return None
        g = model.distance_jacobians(data, near)
        nb, T = state.nb, self._T
        T[:nb, :-1] = rows.X  # g [[X, v_free], [-I, 0]] = [-J_d, d_0]
        T[:nb, -1] = rows.base_free
        out = np.dot(g, T)
        d = np.array([pd.distance_m for pd in near])
        h = out[:, -1] + self.gain(dt) * (d - self.d_s)
        names = self._names
        return CollisionRows(out[:, :-1], h, tuple([names[pd.pair] for pd in near]), d)
