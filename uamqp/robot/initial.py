"""Balanced initial postures: the arm CoG on the vertical through the UAV CoG B, so that the
arm's weight has no moment about B at the start (Sec. 3), computed on
:class:`~uamqp.robot.state.RobotState` for any robot.

* :func:`balanced_last_joint`: the paper's one-angle start (Sec. 3): the last joint of an arm
  moving in the x-z plane (joint axes along -y, as the Table 1 robot) solved in closed form;
* :func:`balance_joints`: the 3-D start: chosen joints solved (least squares) so that the arm
  CoG's x and y equal B's (two conditions).
"""

from __future__ import annotations

import math

import numpy as np

from uamqp.errors import ConfigurationError, ParameterError
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState


def balanced_last_joint(robot: RobotModel, first: np.ndarray | list[float],
                        rest: np.ndarray | list[float] = ()) -> np.ndarray:
    """Complete ``first`` (the first n_p - 1 joint angles, rad, of the planar arm) with the
    angle q_np that puts the arm CoG directly below the UAV CoG (Sec. 3), the base at rest
    at the identity; ``rest`` fills the coordinates after the planar arm (a counterweight).

    With th = q_1 + ... + q_np the absolute angle of the last link, the arm CoG's horizontal
    offset from B is A + B sin(th) + C cos(th), A, B, C read off three state updates, so any
    link geometry works. Of the two roots the one whose last link hangs (|th| <= pi/2) is
    returned, the principal branch of the paper's figures.

    Returns:
        (n,) the arm coordinates.

    Raises:
        ParameterError: wrong number of angles (``initial.q_rad``).
        ConfigurationError: no angle balances the arm (the first links reach too far).
    """
    f = np.asarray(first, dtype=float).reshape(-1)
    tail = np.asarray(rest, dtype=float).reshape(-1)
    j = f.size  # the solved joint
    if j + 1 + tail.size != robot.n or not np.isfinite(f).all():
        raise ParameterError("initial.q_rad", f.tolist(),
                             f"{robot.n - tail.size - 1} finite angles (rad) for the "
                             f"{robot.n - tail.size}-joint arm; the last one is solved")
    state = RobotState(robot)
    th_prev = float(f.sum())
    theta = np.concatenate((f, [0.0], tail))

    def offset(th: float) -> float:
        theta[j] = th - th_prev
        state.update(robot.configuration(theta))
        return float(state.arm_com[0] - state.r_B[0])

    x0, xp, xm = offset(0.0), offset(math.pi / 2), offset(-math.pi / 2)
    A, B = 0.5 * (xp + xm), 0.5 * (xp - xm)
    C = x0 - A
    R = math.hypot(B, C)
    if R < 1e-15 or abs(A) > R:
        raise ConfigurationError(
            f"initial.q_rad: no last-joint angle balances the arm: none puts the arm CoG "
            f"below the UAV CoG for the first angles {f.tolist()} (needs |A| <= R, "
            f"A = {A:.4g} m, R = {R:.4g} m); choose other angles or set "
            f"solve_last_for_balance: false")
    delta, base = math.atan2(C, B), math.asin(-A / R)  # B sin th + C cos th = -A
    roots = [math.atan2(math.sin(r), math.cos(r)) for r in (base - delta, math.pi - base - delta)]
    theta[j] = min(roots, key=abs) - th_prev
    return theta


def balance_joints(robot: RobotModel, theta: np.ndarray, joints: list[int]) -> np.ndarray:
    """Solve the arm coordinates ``joints`` (0-based, from their given values) so that the arm
    CoG lies on the vertical through the UAV CoG B (two conditions: equal x and y; the 3-D
    form of Sec. 3's balanced start), within the joint limits.

    Raises:
        ParameterError: a joint index outside the arm (``initial.balance_joints``).
        ConfigurationError: no values within the limits balance the arm.
    """
    from scipy.optimize import least_squares

    for j in joints:
        if not 0 <= j < robot.n:
            raise ParameterError("initial.balance_joints", j + 1, f"in 1..{robot.n}")
    state = RobotState(robot)
    th = np.array(theta, dtype=float)

    def resid(x: np.ndarray) -> np.ndarray:
        th[joints] = x
        state.update(robot.configuration(th))
        return (state.arm_com - state.r_B)[:2]

    lo, hi = robot.q_min[joints], robot.q_max[joints]
    x0 = np.clip(th[joints], lo, hi)
    sol = least_squares(resid, x0, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    if np.max(np.abs(resid(sol.x))) > 1e-9:
        raise ConfigurationError(
            f"initial.balance_joints: no values of joints {[j + 1 for j in joints]} within "
            f"their limits put the arm CoG on the vertical through the UAV CoG (horizontal "
            f"offset left {np.linalg.norm(resid(sol.x)):.3g} m); choose other joints or "
            f"initial values")
    th[joints] = sol.x
    return th
