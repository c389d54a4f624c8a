"""Trajectories of Sec. 3 and Sec. 7.2: Eq. 13 maths, consistency of p/v/a, task geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from paper_paths import CIRCLE, LINE, LOAD

from uamqp.errors import ParameterError
from uamqp.payload import Payload, PayloadParams
from uamqp.trajectories import (
    CircleTrajectory,
    LineTrajectory,
    LoadPickingTrajectory,
    Trajectory,
    TrajectorySample,
    smooth_ramp,
    smooth_ramp_many,
    smooth_trapezoid,
    smooth_trapezoid_many,
)

G = 9.81
START = np.array([0.21, -0.17])
H_FD = 1e-5  # central finite-difference step, s


def eq13_velocity(t: float, T: float, ds: float, t_a: float) -> float:
    """Eq. 13 typed in verbatim (sin form), 0 outside [0, T]."""
    v_max = ds / (T - t_a)
    if t < 0.0 or t > T:
        return 0.0
    if t < t_a:
        return 0.5 * v_max * (1.0 + math.sin(t * math.pi / t_a - math.pi / 2.0))
    if t < T - t_a:
        return v_max
    return v_max * (1.0 - 0.5 * (1.0 + math.sin(math.pi * (t - (T + t_a)) / t_a - math.pi / 2.0)))


def cumtrapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cumulative trapezoid rule along axis 0, starting at 0."""
    dt = np.diff(t)
    if y.ndim == 2:
        dt = dt[:, None]
    steps = 0.5 * (y[1:] + y[:-1]) * dt
    return np.concatenate((np.zeros((1,) + y.shape[1:]), np.cumsum(steps, axis=0)))


def away_from(ts: np.ndarray, boundaries: list[float], margin: float) -> np.ndarray:
    keep = np.ones(ts.shape, dtype=bool)
    for b in boundaries:
        keep &= np.abs(ts - b) > margin
    return ts[keep]


# --------------------------------------------------------------------------- Eq. 13 profile

PROFILE_CASES = [(2.5, 0.10, 0.4), (2.5, -0.06, 0.4), (5.0, math.pi * 0.1, 0.4), (0.8, 0.3, 0.4)]


@pytest.mark.parametrize(("T", "ds", "t_a"), PROFILE_CASES)
def test_trapezoid_velocity_is_eq13(T: float, ds: float, t_a: float) -> None:
    ts = np.linspace(-0.5, T + 0.5, 4001)
    v = np.array([smooth_trapezoid(t, T, ds, t_a)[1] for t in ts])
    v13 = np.array([eq13_velocity(t, T, ds, t_a) for t in ts])
    np.testing.assert_allclose(v, v13, rtol=0, atol=1e-14)
    assert smooth_trapezoid(0.5 * T, T, ds, t_a)[1] == pytest.approx(ds / (T - t_a), rel=1e-15)


@pytest.mark.parametrize(("T", "ds", "t_a"), PROFILE_CASES)
def test_trapezoid_position_is_integral_and_acceleration_is_derivative(
    T: float, ds: float, t_a: float
) -> None:
    ts = np.linspace(-0.2, T + 0.2, 200_001)
    s, v, a = (
        np.array(x) for x in zip(*(smooth_trapezoid(t, T, ds, t_a) for t in ts), strict=True)
    )
    scale = abs(ds) / (T - t_a)
    # the velocity integrates to the position, the acceleration to the velocity
    np.testing.assert_allclose(cumtrapz(v, ts), s, rtol=0, atol=1e-9 * abs(ds))
    np.testing.assert_allclose(cumtrapz(a, ts), v, rtol=0, atol=1e-8 * scale)
    assert s[0] == 0.0 and s[-1] == ds and v[-1] == 0.0 and a[-1] == 0.0
    # analytic derivatives against central differences (away from the jerk steps)
    tt = away_from(np.linspace(-0.1, T + 0.1, 997), [0.0, t_a, T - t_a, T], 1e-4)

    def f(t: float, k: int) -> float:
        return smooth_trapezoid(t, T, ds, t_a)[k]

    for t in tt:
        fd_s = (f(t + H_FD, 0) - f(t - H_FD, 0)) / (2 * H_FD)
        fd_v = (f(t + H_FD, 1) - f(t - H_FD, 1)) / (2 * H_FD)
        assert fd_s == pytest.approx(f(t, 1), abs=1e-6 * scale)
        assert fd_v == pytest.approx(f(t, 2), abs=1e-6 * scale / t_a)


def test_smooth_ramp_shape() -> None:
    t_a = 0.4
    assert smooth_ramp(-0.1, t_a) == (0.0, 0.0, 0.0)
    i, r, dr = smooth_ramp(0.5 * t_a, t_a)
    assert r == pytest.approx(0.5, abs=1e-15)
    assert dr == pytest.approx(math.pi / (2 * t_a), rel=1e-15)
    assert i == pytest.approx(0.5 * (0.5 * t_a) - t_a / (2 * math.pi), rel=1e-14)
    for t in (t_a, 1.0, 3.7):
        assert smooth_ramp(t, t_a) == pytest.approx((t - 0.5 * t_a, 1.0, 0.0), abs=1e-15)
    ts = np.linspace(-0.1, 1.0, 110_001)
    irs = np.array([smooth_ramp(t, t_a) for t in ts])
    np.testing.assert_allclose(cumtrapz(irs[:, 1], ts), irs[:, 0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(cumtrapz(irs[:, 2], ts), irs[:, 1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        irs[:, 1], 0.5 * (1 - np.cos(np.pi * np.clip(ts, 0, t_a) / t_a)), rtol=0, atol=1e-15
    )


def test_many_versions_agree_with_scalar() -> None:
    ts = np.linspace(-0.3, 3.0, 3001)
    scalar = np.array([smooth_trapezoid(t, 2.5, 0.1) for t in ts]).T
    np.testing.assert_allclose(np.array(smooth_trapezoid_many(ts, 2.5, 0.1)), scalar, atol=1e-16)
    scalar = np.array([smooth_ramp(t, 0.4) for t in ts]).T
    np.testing.assert_allclose(np.array(smooth_ramp_many(ts, 0.4)), scalar, atol=1e-15)


@settings(max_examples=200, deadline=None)
@given(
    t_a=st.floats(0.01, 1.0),
    extra=st.floats(0.0, 10.0),
    ds=st.floats(-1.0, 1.0),
    frac=st.floats(0.0, 1.0),
)
def test_trapezoid_properties(t_a: float, extra: float, ds: float, frac: float) -> None:
    T = 2.0 * t_a + extra
    t = frac * T
    s, v, a = smooth_trapezoid(t, T, ds, t_a)
    s_m, v_m, a_m = smooth_trapezoid(T - t, T, ds, t_a)
    # symmetric about T/2: v(t) = v(T - t), s(t) + s(T - t) = ds, a(t) = -a(T - t)
    assert v == pytest.approx(v_m, abs=1e-12)
    assert s + s_m == pytest.approx(ds, abs=1e-12)
    assert a == pytest.approx(-a_m, abs=1e-9)
    # never overshoots: 0 <= v / v_max <= 1
    v_max = ds / (T - t_a)
    assert -1e-15 <= v * np.sign(ds) <= abs(v_max) * (1 + 1e-12)
    assert smooth_trapezoid(T, T, ds, t_a) == (ds, 0.0, 0.0)
    assert smooth_trapezoid(0.5 * T, T, ds, t_a)[1] == pytest.approx(v_max, rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"t": 0.1, "T": 0.7, "ds": 0.1}, "T"),  # T < 2 t_a
        ({"t": 0.1, "T": 2.5, "ds": 0.1, "t_a": 0.0}, "t_a"),
        ({"t": 0.1, "T": 2.5, "ds": 0.1, "t_a": -0.4}, "t_a"),
        ({"t": math.nan, "T": 2.5, "ds": 0.1}, "t"),
        ({"t": 0.1, "T": math.inf, "ds": 0.1}, "T"),
        ({"t": 0.1, "T": 2.5, "ds": math.nan}, "ds"),
    ],
)
def test_trapezoid_bad_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        smooth_trapezoid(**kwargs)
    assert info.value.field == field


def test_ramp_bad_input() -> None:
    with pytest.raises(ParameterError, match="t_a"):
        smooth_ramp(0.1, math.nan)
    with pytest.raises(ParameterError) as info:
        smooth_ramp(math.inf, 0.4)
    assert info.value.field == "t"


# --------------------------------------------------------------------------- all trajectories

LINE_BOUNDS = [0.0, 0.4, 2.1, 2.5, 2.9, 4.6, 5.0]
CIRCLE_BOUNDS = [0.0, 0.4, 4.6, 5.0]
LOAD_BOUNDS = [0.0, 0.4, 1.1, 1.5, 2.0, 2.4, 7.0, 7.4, 11.6, 12.0]
CASES = {
    "line": (lambda: LineTrajectory(START, **LINE), LINE_BOUNDS),
    "circle": (lambda: CircleTrajectory(START, **CIRCLE), CIRCLE_BOUNDS),
    "load": (lambda: LoadPickingTrajectory(START, **LOAD), LOAD_BOUNDS),
}


@pytest.fixture(params=sorted(CASES))
def case(request: pytest.FixtureRequest) -> tuple[Trajectory, list[float]]:
    make, bounds = CASES[request.param]
    return make(), bounds


def test_sample_types_and_holds(case: tuple[Trajectory, list[float]]) -> None:
    traj, _ = case
    for t in (-1.0, 0.0, -math.inf):
        smp = traj.sample(t)
        assert isinstance(smp, TrajectorySample)
        np.testing.assert_array_equal(smp.p, START)
        np.testing.assert_array_equal(smp.v, [0.0, 0.0])
        np.testing.assert_array_equal(smp.a, [0.0, 0.0])
    for t in (traj.duration_s, traj.duration_s + 3.0, math.inf):
        smp = traj.sample(t)
        np.testing.assert_array_equal(smp.p, START)  # every task returns to its start
        np.testing.assert_array_equal(smp.v, [0.0, 0.0])
        np.testing.assert_array_equal(smp.a, [0.0, 0.0])
    smp = traj.sample(0.3 * traj.duration_s)
    assert smp.p.shape == smp.v.shape == smp.a.shape == (2,)
    smp.p[:] = 99.0  # the sample owns its arrays
    np.testing.assert_array_equal(traj.sample(0.0).p, START)
    np.testing.assert_array_equal(traj.start, START)
    with pytest.raises(ParameterError):
        traj.sample(math.nan)
    with pytest.raises(ParameterError):
        traj.sample_many([0.0, math.nan])


def test_sample_many_matches_sample(case: tuple[Trajectory, list[float]]) -> None:
    traj, bounds = case
    ts = np.concatenate((np.linspace(-1.0, traj.duration_s + 1.0, 2001), bounds))
    P, V, A = traj.sample_many(ts)
    assert P.shape == V.shape == A.shape == (ts.size, 2)
    for k, t in enumerate(ts):
        smp = traj.sample(t)
        np.testing.assert_allclose(P[k], smp.p, rtol=0, atol=1e-15)
        np.testing.assert_allclose(V[k], smp.v, rtol=0, atol=1e-15)
        np.testing.assert_allclose(A[k], smp.a, rtol=0, atol=1e-15)


def test_velocity_integrates_to_position(case: tuple[Trajectory, list[float]]) -> None:
    traj, _ = case
    ts = np.linspace(-0.1, traj.duration_s + 0.1, int(20_000 * traj.duration_s) + 1)
    P, V, A = traj.sample_many(ts)
    np.testing.assert_allclose(START + cumtrapz(V, ts), P, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cumtrapz(A, ts), V, rtol=0, atol=1e-8)


def test_finite_differences(case: tuple[Trajectory, list[float]]) -> None:
    traj, bounds = case
    rng = np.random.default_rng(7)
    ts = away_from(rng.uniform(-0.2, traj.duration_s + 0.2, 400), bounds, 1e-4)
    _, V, A = traj.sample_many(np.linspace(0.0, traj.duration_s, 5001))
    v_scale, a_scale = np.abs(V).max(), np.abs(A).max()
    for t in ts:
        lo, mid, hi = traj.sample(t - H_FD), traj.sample(t), traj.sample(t + H_FD)
        np.testing.assert_allclose((hi.p - lo.p) / (2 * H_FD), mid.v, rtol=0, atol=1e-6 * v_scale)
        np.testing.assert_allclose((hi.v - lo.v) / (2 * H_FD), mid.a, rtol=0, atol=1e-6 * a_scale)


def test_continuity_at_phase_boundaries(case: tuple[Trajectory, list[float]]) -> None:
    traj, bounds = case
    eps = 1e-9
    for b in bounds:
        at = traj.sample(b)
        for side in (-eps, eps):
            x = traj.sample(b + side)
            # first-order Taylor from the boundary value: residual O(eps^2), no jump allowed
            np.testing.assert_allclose(x.p, at.p + side * at.v, atol=1e-14, err_msg=f"p, t={b}")
            np.testing.assert_allclose(x.v, at.v + side * at.a, atol=1e-13, err_msg=f"v, t={b}")
            np.testing.assert_allclose(x.a, at.a, rtol=0, atol=1e-7, err_msg=f"a at t={b}")


# --------------------------------------------------------------------------- line


def test_line_geometry_and_profile() -> None:
    d = np.array([0.10, 0.06])
    traj = LineTrajectory(START, **LINE)
    assert traj.duration_s == 5.0
    np.testing.assert_allclose(traj.sample(2.5).p, START + d, rtol=0, atol=1e-15)
    # per-axis v_max = ds_axis / (T - t_a) on the plateau, opposite sign on the way back
    np.testing.assert_allclose(traj.sample(1.25).v, d / 2.1, rtol=1e-14)
    np.testing.assert_allclose(traj.sample(3.75).v, -d / 2.1, rtol=1e-14)
    for t in np.linspace(0.0, 2.5, 51):
        v_out, v_back = traj.sample(t).v, traj.sample(t + 2.5).v
        np.testing.assert_allclose(v_back, -v_out, rtol=0, atol=1e-15)
        np.testing.assert_allclose(v_out[0], eq13_velocity(t, 2.5, 0.10, 0.4), atol=1e-15)
        np.testing.assert_allclose(v_out[1], eq13_velocity(t, 2.5, 0.06, 0.4), atol=1e-15)
    ts = np.linspace(0.0, 2.5, 50_001)
    _, V, _ = traj.sample_many(ts)
    np.testing.assert_allclose(cumtrapz(V, ts)[-1], d, rtol=0, atol=1e-10)
    _, V, _ = traj.sample_many(ts + 2.5)
    np.testing.assert_allclose(cumtrapz(V, ts)[-1], -d, rtol=0, atol=1e-10)
    # the path stays on the segment
    P, _, _ = traj.sample_many(np.linspace(0.0, 5.0, 1001))
    rel = P - START
    np.testing.assert_allclose(rel[:, 0] * d[1] - rel[:, 1] * d[0], 0.0, atol=1e-16)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"half_duration_s": 0.7}, "line.half_duration_s"),
        ({"accel_time_s": math.nan}, "line.accel_time_s"),
        ({"displacement_m": (0.1, math.inf)}, "line.displacement_m"),
        ({"displacement_m": (0.1, 0.2, 0.3)}, "line.displacement_m"),
        ({"start": (0.0, math.nan)}, "line.start"),
    ],
)
def test_line_bad_input(kwargs: dict, field: str) -> None:
    kwargs.setdefault("start", START)
    with pytest.raises(ParameterError) as info:
        LineTrajectory(**{**LINE, **kwargs})
    assert info.value.field == field


# --------------------------------------------------------------------------- circle


def test_circle_geometry() -> None:
    traj = CircleTrajectory(START, **CIRCLE)
    R = 0.05
    centre = START - np.array([0.0, R])
    np.testing.assert_allclose(traj.centre, centre, rtol=0, atol=1e-16)
    ts = np.linspace(0.0, 5.0, 50_001)
    P, V, A = traj.sample_many(ts)
    rel = P - centre
    np.testing.assert_allclose(np.hypot(rel[:, 0], rel[:, 1]), R, rtol=0, atol=1e-12)
    assert P[:, 1].max() <= START[1] + 1e-15  # the start is the top point
    np.testing.assert_array_equal(P[0], START)
    np.testing.assert_array_equal(P[-1], START)
    # first moves toward +x, clockwise (z up): the angle from +z grows monotonically
    assert traj.sample(0.05).p[0] > START[0] and traj.sample(0.05).v[0] > 0.0
    psi = np.unwrap(np.arctan2(rel[:, 0], rel[:, 1]))
    assert np.all(np.diff(psi) >= 0.0)
    assert psi[-1] - psi[0] == pytest.approx(2 * math.pi, abs=1e-12)
    # tangential velocity, path length pi d, centripetal acceleration v^2 / R
    np.testing.assert_allclose(np.einsum("ij,ij->i", V, rel), 0.0, atol=1e-15)
    speed = np.hypot(V[:, 0], V[:, 1])
    assert cumtrapz(speed, ts)[-1] == pytest.approx(math.pi * 0.1, abs=1e-10)
    np.testing.assert_allclose(np.einsum("ij,ij->i", A, rel) / R, -(speed**2) / R, atol=1e-12)
    np.testing.assert_allclose(speed[ts.size // 2], math.pi * 0.1 / 4.6, rtol=1e-13)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"diameter_m": -0.1}, "circle.diameter_m"),
        ({"diameter_m": math.nan}, "circle.diameter_m"),
        ({"duration_s": 0.5}, "circle.duration_s"),
        ({"accel_time_s": 0.0}, "circle.accel_time_s"),
    ],
)
def test_circle_bad_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        CircleTrajectory(START, **{**CIRCLE, **kwargs})
    assert info.value.field == field


# --------------------------------------------------------------------------- load picking


def test_load_picking_phases() -> None:
    traj = LoadPickingTrajectory(START, **LOAD)
    d = np.array([0.08, -0.12])
    grasp = START + d
    assert traj.duration_s == 12.0 and traj.grasp_time_s == 1.6
    np.testing.assert_allclose(traj.grasp_point, grasp, rtol=0, atol=1e-16)
    # forward leg is Eq. 13 along the segment, then rest at the grasp point until 2 s
    for t in np.linspace(0.0, 1.5, 31):
        sig = smooth_trapezoid(t, 1.5, 1.0)
        np.testing.assert_allclose(traj.sample(t).p, START + sig[0] * d, rtol=0, atol=1e-16)
        np.testing.assert_allclose(traj.sample(t).v, sig[1] * d, rtol=0, atol=1e-16)
    for t in np.linspace(1.5, 2.0, 11):
        smp = traj.sample(t)
        np.testing.assert_allclose(smp.p, grasp, rtol=0, atol=1e-16)
        np.testing.assert_array_equal(smp.v, [0.0, 0.0])
        np.testing.assert_array_equal(smp.a, [0.0, 0.0])
    # return speeds v1 (slow lift) and v2 (fast) along u = (start - grasp) / |d|
    u = -d / np.linalg.norm(d)
    np.testing.assert_allclose(traj.return_direction, u, rtol=1e-15)
    lift = 0.2 * G / 200.0
    v1 = lift / (u[1] * (7.0 - 2.0 - 0.2))
    v2 = (np.linalg.norm(d) - v1 * 5.0) / (12.0 - 7.0 - 0.4)
    assert traj.v1 == pytest.approx(v1, rel=1e-14) and traj.v2 == pytest.approx(v2, rel=1e-14)
    assert 0.0 < traj.v1 < traj.v2
    np.testing.assert_allclose(traj.sample(4.5).v, v1 * u, rtol=1e-13)
    np.testing.assert_allclose(traj.sample(9.5).v, v2 * u, rtol=1e-13)
    # the EE has risen exactly lift_m when the contact becomes free at 7 s
    assert traj.sample(7.0).p[1] - grasp[1] == pytest.approx(lift, abs=1e-15)
    # back at the start at 12 s, at rest
    end = traj.sample(12.0 - 1e-12)
    np.testing.assert_allclose(end.p, START, rtol=0, atol=1e-14)
    np.testing.assert_allclose(end.v, 0.0, atol=1e-12)
    # the whole motion stays on the segment and never passes the start
    P, _, _ = traj.sample_many(np.linspace(0.0, 12.0, 12_001))
    rel = P - START
    np.testing.assert_allclose(rel[:, 0] * d[1] - rel[:, 1] * d[0], 0.0, atol=1e-16)
    assert np.all(rel @ d >= -1e-15)


def test_load_picking_contact_with_payload() -> None:
    params = PayloadParams()
    traj = LoadPickingTrajectory(START, **{**LOAD, "lift_m": params.spring_deflection_m(G)})
    payload = Payload(params, G, z_grasp_m=float(traj.sample(traj.grasp_time_s).p[1]))
    m_g = params.mass_kg * G
    assert payload.contact_force_z(traj.sample(1.6).p[1]) == pytest.approx(m_g, rel=1e-12)
    assert payload.contact_force_z(traj.sample(7.0).p[1]) == pytest.approx(0.0, abs=1e-12)
    assert payload.contact_force_z(traj.sample(6.9).p[1]) > 0.0
    assert payload.contact_force_z(traj.sample(7.1).p[1]) == 0.0
    # contact force decreases monotonically while lifting
    zs = traj.sample_many(np.linspace(2.0, 7.0, 501))[0][:, 1]
    fc = np.array([payload.contact_force_z(z) for z in zs])
    assert np.all(np.diff(fc) <= 1e-15)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"lift_m": 0.0}, "load_picking.lift_m"),
        ({"lift_m": -0.01}, "load_picking.lift_m"),
        ({"lift_m": math.nan}, "load_picking.lift_m"),
        ({"lift_m": 0.12}, "load_picking.lift_m"),  # v2 would be negative
        ({"displacement_m": (0.08, 0.12)}, "load_picking.displacement_m"),  # return must lift
        ({"forward_duration_s": 0.7}, "load_picking.forward_duration_s"),
        ({"grasp_time_s": 2.5}, "load_picking.grasp_time_s"),
        ({"contact_free_s": 2.2}, "load_picking.contact_free_s"),
        ({"end_s": 7.5}, "load_picking.end_s"),
        ({"accel_time_s": math.inf}, "load_picking.accel_time_s"),
    ],
)
def test_load_picking_bad_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        LoadPickingTrajectory(START, **{**LOAD, **kwargs})
    assert info.value.field == field
