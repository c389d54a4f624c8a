"""Initial configurations: solve the last joint so the arm CoG hangs below the UAV CoG."""

from __future__ import annotations

import math

import numpy as np

from uamqp.errors import ConfigurationError, ParameterError
from uamqp.model.builder import UamModel
from uamqp.model.configuration import UamConfiguration


def balanced_last_joint(uam: UamModel, first_angles: np.ndarray | list[float],
                        phi_rad: float = 0.0) -> np.ndarray:
    """Complete ``first_angles`` (n-1 joint angles, rad) with the last angle q_n that puts the
    arm CoG directly below the UAV CoG (zero gravity moment on the UAV at the start, Sec. 3).

    The arm CoG's x is A + B sin(th_n) + C cos(th_n) in the absolute angle th_n of link n, with
    A, B, C read off three Pinocchio evaluations, so any link geometry works. Of the two roots
    the one whose last link hangs (|th_n| <= pi/2 at phi = 0) is returned, which is the
    principal branch used by the paper's figures.

    Returns:
        (n,) the full arm configuration.

    Raises:
        ParameterError: wrong number of angles.
        ConfigurationError: no angle balances the arm (the first links reach too far).
    """
    n = uam.n_joints
    first = np.asarray(first_angles, dtype=float).reshape(-1)
    if first.size != n - 1 or not np.isfinite(first).all():
        raise ParameterError("initial_q", list(first), f"{n - 1} finite angles (rad) for an "
                             f"{n}-joint arm; the last one is solved")
    cfg = UamConfiguration(uam)
    th_prev = phi_rad + float(first.sum())

    def arm_x(th_n: float) -> float:
        q = uam.neutral(np.append(first, th_n - th_prev), base=(0.0, 0.0, phi_rad))
        cfg.update(q)
        return float(cfg.arm_com[0] - cfg.r_uav[0])

    x0, xp, xm = arm_x(0.0), arm_x(math.pi / 2), arm_x(-math.pi / 2)
    A = 0.5 * (xp + xm)
    B = 0.5 * (xp - xm)
    C = x0 - A
    R = math.hypot(B, C)
    if R < 1e-15 or abs(A) > R:
        raise ConfigurationError(
            f"no last-joint angle puts the arm CoG below the UAV CoG for first angles "
            f"{list(first)} (needs |A| <= R, A = {A:.4g} m, R = {R:.4g} m)")
    # B sin th + C cos th = R sin(th + delta) = -A
    delta = math.atan2(C, B)
    base = math.asin(-A / R)
    roots = [base - delta, math.pi - base - delta]
    roots = [math.atan2(math.sin(r), math.cos(r)) for r in roots]
    th_n = min(roots, key=abs)
    return np.append(first, th_n - th_prev)
