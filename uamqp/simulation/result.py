"""The record of one validation-simulator run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SimulationResult:
    """Time series recorded by :class:`~uamqp.simulation.ValidationSimulator` (SI units).

    Shapes: N recorded instants, n arm joints.

    Attributes:
        t: (N,) s.
        q, dq: (N, n) imposed joint angles (rad) and rates (rad/s).
        base: (N, 3) UAV pose (x m, z m, phi rad); base_rate: (N, 3) its rates.
        ee: (N, 2) simulated end-effector position, m; ee_des: (N, 2) desired, m (NaN if
            no desired path was given).
        U1: (N,) thrust, N; U2: (N,) roll torque, N m.
        tau_reaction: (N,) moment about the UAV CoG of the wrench the arm applies to the
            UAV, N m, phi sense (docs/conventions.md).
        reaction_force: (N, 2) force the arm applies to the UAV, N.
        contact_force: (N,) spring support force on the load, N (0 if no payload).
        mode: "pid", "ideal" or "free".
        dt_s: integration step, s.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    base: np.ndarray
    base_rate: np.ndarray
    ee: np.ndarray
    ee_des: np.ndarray
    U1: np.ndarray
    U2: np.ndarray
    tau_reaction: np.ndarray
    reaction_force: np.ndarray
    contact_force: np.ndarray
    mode: str
    dt_s: float

    @property
    def ee_angle(self) -> np.ndarray:
        """(N,) absolute angle of the last link, phi + q_1 + ... + q_n, rad (EE orientation)."""
        return self.base[:, 2] + self.q.sum(axis=1)

    @property
    def ee_error(self) -> np.ndarray:
        """(N,) 2-norm of simulated minus desired EE position, m (the paper's error, Sec. 3)."""
        return np.linalg.norm(self.ee - self.ee_des, axis=1)

    def metrics(self) -> dict[str, float]:
        """The maxima the paper reports, over the whole run."""
        b0 = self.base[0]
        return {
            "max_ee_error_m": float(np.nanmax(self.ee_error)) if np.isfinite(
                self.ee_des).all() else float("nan"),
            "max_base_dx_m": float(np.max(np.abs(self.base[:, 0] - b0[0]))),
            "max_base_dz_m": float(np.max(np.abs(self.base[:, 1] - b0[1]))),
            "max_base_phi_rad": float(np.max(np.abs(self.base[:, 2] - b0[2]))),
            "max_reaction_torque_Nm": float(np.max(np.abs(self.tau_reaction))),
            "final_base_dx_m": float(self.base[-1, 0] - b0[0]),
        }
