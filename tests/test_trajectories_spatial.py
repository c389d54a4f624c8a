"""3-D paths: the planar paths embedded in any plane (uamqp.trajectories.spatial)."""

import numpy as np
import pytest
from paper_paths import CIRCLE, LINE, LINE_TIMING, LOAD, LOAD_TIMING

from uamqp.errors import ParameterError
from uamqp.trajectories import CircleTrajectory, LineTrajectory, LoadPickingTrajectory
from uamqp.trajectories.spatial import circle_3d, line_3d, load_picking_3d

START = np.array([0.05, 0.02, -0.2])
TIMES = np.linspace(0.0, 5.0, 101)


def test_two_vectors_keep_meaning_the_xz_plane():
    xz = (0.05, -0.2)
    pairs = [(line_3d(START, (0.10, 0.06), **LINE_TIMING), LineTrajectory(start=xz, **LINE)),
             (circle_3d(START, **CIRCLE), CircleTrajectory(start=xz, **CIRCLE)),
             (load_picking_3d(START, (0.08, -0.12), **LOAD_TIMING),
              LoadPickingTrajectory(start=xz, **LOAD))]
    for t3, t2 in pairs:
        P3, V3, A3 = t3.sample_many(np.linspace(0, t2.duration_s, 301))
        P2, V2, A2 = t2.sample_many(np.linspace(0, t2.duration_s, 301))
        np.testing.assert_allclose(P3[:, [0, 2]], P2, atol=1e-15)
        np.testing.assert_allclose(V3[:, [0, 2]], V2, atol=1e-15)
        np.testing.assert_allclose(A3[:, [0, 2]], A2, atol=1e-15)
        assert np.all(P3[:, 1] == START[1]) and np.all(V3[:, 1] == 0.0)


@pytest.mark.parametrize("make", [
    lambda: line_3d(START, (0.1, -0.05, 0.06), **LINE_TIMING),
    lambda: circle_3d(START, normal=(0.3, -1.0, 0.4), direction=(1.0, 0.2, 0.0), **CIRCLE),
    lambda: load_picking_3d(START, (0.05, 0.06, -0.1), **LOAD_TIMING),
])
def test_derivatives_match_finite_differences(make):
    tr = make()
    ts = np.linspace(0.05, tr.duration_s - 0.05, 37)
    h = 1e-6
    for t in ts:
        s = tr.sample(t)
        np.testing.assert_allclose((tr.sample(t + h).p - tr.sample(t - h).p) / (2 * h), s.v,
                                   atol=1e-7)
        np.testing.assert_allclose((tr.sample(t + h).v - tr.sample(t - h).v) / (2 * h), s.a,
                                   atol=2e-5)
    P, _, _ = tr.sample_many(ts)
    np.testing.assert_allclose(P, [tr.sample(t).p for t in ts], atol=1e-15)


def test_tilted_circle_stays_in_its_plane_with_constant_radius():
    n = np.array([0.3, -1.0, 0.4]) / np.linalg.norm([0.3, -1.0, 0.4])
    tr = circle_3d(START, normal=n, direction=(1.0, 0.2, 0.0), **CIRCLE)
    P, V, _ = tr.sample_many(TIMES)
    np.testing.assert_allclose((P - START) @ n, 0.0, atol=1e-15)
    centre = START - 0.05 * np.cross(n, tr.E[:, 0])
    np.testing.assert_allclose(np.linalg.norm(P - centre, axis=1), 0.05, atol=1e-15)
    assert V[10] @ tr.E[:, 0] > 0  # leaves along the projected direction
    np.testing.assert_allclose(P[-1], START, atol=1e-15)


def test_3d_line_reaches_the_displacement_and_returns():
    d = np.array([0.1, 0.05, 0.06])
    tr = line_3d(START, d, **LINE_TIMING)
    np.testing.assert_allclose(tr.sample(2.5).p, START + d, atol=1e-15)
    np.testing.assert_allclose(tr.sample(5.0).p, START, atol=1e-15)


def test_load_picking_grasp_point_and_height():
    d = np.array([0.05, 0.06, -0.1])
    tr = load_picking_3d(START, d, **LOAD_TIMING)
    np.testing.assert_allclose(tr.sample(1.8).p, START + d, atol=1e-15)
    assert tr.grasp_time_s == pytest.approx(1.6)


@pytest.mark.parametrize("call, field", [
    (lambda: line_3d(START, (0.0, 0.0, 0.0), **LINE_TIMING), "trajectory.displacement_m"),
    (lambda: circle_3d(START, normal=(0, 0, 0), **CIRCLE), "trajectory.normal"),
    (lambda: circle_3d(START, normal=(1, 0, 0), direction=(1, 0, 0), **CIRCLE),
     "trajectory.direction"),
    (lambda: line_3d((0.0, 1.0), (0.1, 0.0, 0.0), **LINE_TIMING), "trajectory.start"),
])
def test_bad_input_names_the_field(call, field):
    with pytest.raises(ParameterError) as e:
        call()
    assert e.value.field == field


@pytest.mark.parametrize("make", [
    lambda: line_3d(START, (0.1, -0.05, 0.06), **LINE_TIMING),
    lambda: circle_3d(START, normal=(0.3, -1.0, 0.4), direction=(1.0, 0.2, 0.0), **CIRCLE),
    lambda: load_picking_3d(START, (0.05, 0.06, -0.1), **LOAD_TIMING),
    lambda: circle_3d(START, **CIRCLE),
])
def test_sample_is_the_embedding_of_the_planar_sample(make):
    """sample(t) (the 1 ms path, on floats) = start + E (p2 - p2(0)), E v2, E a2 of the planar
    sample, holds included, to rounding; it agrees with sample_many; each sample owns its
    arrays; a NaN time is refused."""
    tr = make()
    ts = np.concatenate((np.linspace(-0.5, tr.duration_s + 0.5, 401), [0.0, tr.duration_s]))
    P, V, A = tr.sample_many(ts)
    p2_0 = np.asarray(tr.planar.start)
    for k, t in enumerate(ts):
        s, s2 = tr.sample(t), tr.planar.sample(t)
        assert s.p.shape == s.v.shape == s.a.shape == (3,)
        np.testing.assert_allclose(s.p, START + tr.E @ (s2.p - p2_0), rtol=0, atol=1e-15)
        np.testing.assert_allclose(s.v, tr.E @ s2.v, rtol=0, atol=1e-15)
        np.testing.assert_allclose(s.a, tr.E @ s2.a, rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.concatenate([s.p, s.v, s.a]),
                                   np.concatenate([P[k], V[k], A[k]]), rtol=0, atol=1e-15)
        assert tr.planar.state6(t) == (*s2.p.tolist(), *s2.v.tolist(), *s2.a.tolist())
    first = tr.sample(0.0)
    np.testing.assert_array_equal(first.p, START)
    first.p[:] = 99.0
    first.v[:] = 99.0
    np.testing.assert_array_equal(tr.sample(0.0).p, START)
    np.testing.assert_array_equal(tr.sample(0.0).v, 0.0)
    np.testing.assert_array_equal(tr.start, START)
    with pytest.raises(ParameterError):
        tr.sample(float("nan"))
    with pytest.raises(ParameterError):
        tr.planar.state6(float("nan"))
