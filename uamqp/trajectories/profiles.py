"""Smoothed trapezoidal velocity profile of the paper (Eq. 13) and its acceleration ramp.

Eq. 13 with sin(x - pi/2) = -cos(x) is a sum of two raised-cosine ramps,

    v(t) = v_max [r(t) - r(t - (T - t_a))],   v_max = ds / (T - t_a),
    r(u) = 0 (u < 0),  1/2 (1 - cos(pi u / t_a)) (0 <= u <= t_a),  1 (u > t_a),

so the position is v_max times the ramp integrals and the acceleration v_max times the ramp
derivatives, all in closed form. Requires T >= 2 t_a (the ramps do not overlap).

Each quantity has a validated scalar function (``smooth_ramp``, ``smooth_trapezoid``), an
unchecked scalar twin for the 1 ms control loop (``ramp``, ``trapezoid``; callers validate
once, at construction) and a numpy version (``*_many``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uamqp.errors import ParameterError
from uamqp.values import positive, real

_PI = math.pi


def check_trapezoid(
    T: Any, t_a: Any, field_T: str = "T", field_t_a: str = "t_a"
) -> tuple[float, float]:
    """Validate Eq. 13 timing: t_a > 0 and T >= 2 t_a, both finite (s). Returns floats."""
    t_a = positive(field_t_a, t_a)
    T = real(field_T, T)
    if T < 2.0 * t_a:
        raise ParameterError(field_T, T, f">= 2 {field_t_a} = {2.0 * t_a} s (Eq. 13)")
    return T, t_a


def ramp(u: float, t_a: float) -> tuple[float, float, float]:
    """Unchecked raised-cosine ramp r(u) of length t_a (s): (integral s, value 1, slope 1/s)."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= t_a:
        return u - 0.5 * t_a, 1.0, 0.0
    w = _PI / t_a
    s = math.sin(w * u)
    return 0.5 * u - 0.5 * s / w, 0.5 * (1.0 - math.cos(w * u)), 0.5 * w * s  # Eq. 13, t < t_a


def trapezoid(t: float, T: float, ds: float, t_a: float) -> tuple[float, float, float]:
    """Unchecked Eq. 13 at time t (s): (s m, v m/s, a m/s^2). Needs T >= 2 t_a > 0."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= T:
        return ds, 0.0, 0.0
    v_max = ds / (T - t_a)  # Eq. 13
    if t < t_a:  # acceleration phase
        i, r, dr = ramp(t, t_a)
        return v_max * i, v_max * r, v_max * dr
    if t < T - t_a:  # constant velocity
        return v_max * (t - 0.5 * t_a), v_max, 0.0
    # deceleration phase, mirrored about T: v(t) = v_max r(T - t)
    i, r, dr = ramp(T - t, t_a)
    return ds - v_max * i, v_max * r, -v_max * dr


def smooth_ramp(t: float, t_a: float = 0.4) -> tuple[float, float, float]:
    """Acceleration ramp r(t) = 1/2 (1 - cos(pi t / t_a)) on [0, t_a], 0 before, 1 after.

    This is the first phase of Eq. 13 divided by v_max.

    Args:
        t: time, s. t_a: ramp length, s (> 0).

    Returns:
        (integral, value, derivative): int_0^t r (s; equals t - t_a/2 after the ramp),
        r (dimensionless) and dr/dt (1/s).

    Raises:
        ParameterError: for non-finite t or t_a, or t_a <= 0.
    """
    return ramp(real("t", t), positive("t_a", t_a))


def smooth_trapezoid(t: float, T: float, ds: float, t_a: float = 0.4) -> tuple[float, float, float]:
    """Smoothed trapezoidal profile of Eq. 13: displacement ds (m) in a motion of T (s).

    Args:
        t: time, s (0 before the motion, ds after it).
        T: motion duration, s (>= 2 t_a).
        ds: total displacement, m (any sign); v_max = ds / (T - t_a).
        t_a: acceleration interval, s (> 0; the paper uses 0.4 s).

    Returns:
        (s, v, a): position (m, analytic integral of Eq. 13), velocity (m/s, Eq. 13) and
        acceleration (m/s^2, analytic derivative).

    Raises:
        ParameterError: for non-finite inputs, t_a <= 0 or T < 2 t_a.
    """
    T, t_a = check_trapezoid(T, t_a)
    return trapezoid(real("t", t), T, real("ds", ds), t_a)


def ramp_many(u: np.ndarray, t_a: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unchecked :func:`ramp` on an array ``u`` (s): (integral, value, derivative) arrays."""
    u = np.asarray(u, dtype=float)
    w = _PI / t_a
    x = w * np.clip(u, 0.0, t_a)
    s = np.sin(x)
    inside = (u > 0.0) & (u < t_a)
    done = u >= t_a
    integral = np.where(done, u - 0.5 * t_a, np.where(inside, 0.5 * u - 0.5 * s / w, 0.0))
    value = np.where(done, 1.0, np.where(inside, 0.5 * (1.0 - np.cos(x)), 0.0))
    derivative = np.where(inside, 0.5 * w * s, 0.0)
    return integral, value, derivative


def trapezoid_many(
    t: np.ndarray, T: float, ds: float, t_a: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unchecked :func:`trapezoid` (Eq. 13) on an array ``t`` (s): (s, v, a) arrays."""
    t = np.asarray(t, dtype=float)
    v_max = ds / (T - t_a)  # Eq. 13
    first = t <= 0.5 * T  # T >= 2 t_a: only one ramp is active on each half
    i1, r1, d1 = ramp_many(t, t_a)
    i2, r2, d2 = ramp_many(T - t, t_a)
    s = np.where(first, v_max * i1, ds - v_max * i2)
    v = np.where(first, v_max * r1, v_max * r2)
    a = np.where(first, v_max * d1, -v_max * d2)
    return s, v, a


def smooth_ramp_many(ts: Any, t_a: float = 0.4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised :func:`smooth_ramp` on times ``ts`` (s). Raises ParameterError like it."""
    t = _finite_array("ts", ts)
    return ramp_many(t, positive("t_a", t_a))


def smooth_trapezoid_many(
    ts: Any, T: float, ds: float, t_a: float = 0.4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised :func:`smooth_trapezoid` (Eq. 13) on times ``ts`` (s)."""
    T, t_a = check_trapezoid(T, t_a)
    return trapezoid_many(_finite_array("ts", ts), T, real("ds", ds), t_a)


def _finite_array(field: str, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(field, value, "finite times in s")
    return arr
