"""End-effector paths in 3-D: the paper's planar paths (Eq. 13 profiles) placed in any plane.

Every 3-D path here is an affine embedding of a planar path of :mod:`uamqp.trajectories`:

    p(t) = start + E (p2(t) - p2(0)),   v = E v2,   a = E a2,    E = [e1 e2] (3 x 2, orthonormal)

so the timing law (Eq. 13) and its exact derivatives carry over unchanged. The planar paths'
x-z convention is E = [e_x e_z]: a 2-vector keeps meaning the x-z plane.

* line: out along a 3-D displacement and back (e1 = d / |d|);
* circle: one turn in the plane with normal ``normal`` through the start point, which is the
  circle's "top" (e2 = n x e1 points from the centre to the start), leaving along ``direction``
  (e1); the paper's clockwise x-z circle is normal (0, -1, 0), direction (1, 0, 0);
* load picking (Sec. 7.2): reach a 3-D grasp point below the start, lift, return; the path
  lies in the vertical plane through the displacement (e1 horizontal, e2 = e_z), so the load's
  height coordinate is the planar one.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from uamqp.errors import ParameterError
from uamqp.trajectories.base import Trajectory

E_XZ = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])


def _unit(field: str, value: Any) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.isfinite(v).all() or np.linalg.norm(v) < 1e-12:
        raise ParameterError(field, np.asarray(value).tolist(), "a finite non-zero 3-vector")
    return v / np.linalg.norm(v)


class SpatialSample(NamedTuple):
    """Desired EE state at one instant: p (3,) m, v (3,) m/s, a (3,) m/s^2 (world).
    (A named tuple: immutable like a frozen dataclass, built in half its time.)"""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


class SpatialTrajectory:
    """A planar :class:`~uamqp.trajectories.base.Trajectory` placed in 3-D (module docstring).

    Args:
        planar: the path in its own plane (its (x, z) are the plane coordinates along e1, e2).
        start: (3,) EE position at t = 0, m.
        basis: (3, 2) orthonormal columns e1, e2 (default: the x-z plane).
    """

    def __init__(self, planar: Trajectory, start: Any, basis: np.ndarray | None = None) -> None:
        self.planar = planar
        s = np.asarray(start, dtype=float).reshape(-1)
        if s.shape != (3,) or not np.isfinite(s).all():
            raise ParameterError("trajectory.start", np.asarray(start).tolist(),
                                 "a finite 3-vector, m")
        E = E_XZ if basis is None else np.asarray(basis, dtype=float)
        if E.shape != (3, 2) or not np.allclose(E.T @ E, np.eye(2), atol=1e-12):
            raise ParameterError("trajectory.basis", np.asarray(basis).tolist(),
                                 "a 3x2 matrix with orthonormal columns")
        self.start = s
        self.E = E
        self._p2_0 = np.array(planar.start, dtype=float)
        # the same numbers as floats, for the 1 ms path of :meth:`sample`
        self._floats = (tuple(s.tolist()), tuple(E.ravel().tolist()), tuple(self._p2_0.tolist()))

    @property
    def duration_s(self) -> float:
        return self.planar.duration_s

    def sample(self, t: float) -> SpatialSample:
        """p, v, a at time t (s); held at the ends like the planar path. Written on the planar
        path's six floats (:meth:`~uamqp.trajectories.base.Trajectory.state6`): at this size
        numpy's per-call overhead is the whole cost (p, v, a are views of one new array)."""
        px, pz, vx, vz, ax, az = self.planar.state6(t)
        (s0, s1, s2), (e00, e01, e10, e11, e20, e21), (o0, o1) = self._floats
        dx, dz = px - o0, pz - o1
        out = np.array((s0 + (e00 * dx + e01 * dz), s1 + (e10 * dx + e11 * dz),
                        s2 + (e20 * dx + e21 * dz),
                        e00 * vx + e01 * vz, e10 * vx + e11 * vz, e20 * vx + e21 * vz,
                        e00 * ax + e01 * az, e10 * ax + e11 * az, e20 * ax + e21 * az))
        return SpatialSample(out[0:3], out[3:6], out[6:9])

    def sample_many(self, ts: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, V, A), each (N, 3), at the times ``ts`` (N,)."""
        P, V, A = self.planar.sample_many(ts)
        E = self.E
        return self.start + (P - self._p2_0) @ E.T, V @ E.T, A @ E.T

    @property
    def grasp_time_s(self) -> float:
        """Grasp instant of a load-picking path, s (AttributeError for other paths)."""
        return self.planar.grasp_time_s


def line_3d(start: Any, displacement: Any, **timing: float) -> SpatialTrajectory:
    """The Sec. 3 line along a 3-D ``displacement`` (m) and back; ``timing`` as
    :class:`~uamqp.trajectories.line.LineTrajectory` (half_duration_s, accel_time_s)."""
    from uamqp.trajectories.line import LineTrajectory

    d = np.asarray(displacement, dtype=float).reshape(-1)
    if d.shape == (2,):
        return SpatialTrajectory(LineTrajectory(start=_plane_start(start), displacement_m=d,
                                                **timing), start)
    e1 = _unit("trajectory.displacement_m", d)
    e2 = _any_perpendicular(e1)
    L = float(np.linalg.norm(d))
    return SpatialTrajectory(LineTrajectory(start=(0.0, 0.0), displacement_m=(L, 0.0), **timing),
                             start, np.column_stack([e1, e2]))


def circle_3d(start: Any, normal: Any = (0.0, -1.0, 0.0), direction: Any = (1.0, 0.0, 0.0),
              **kw: float) -> SpatialTrajectory:
    """One turn of the Sec. 3 circle in the plane through ``start`` with ``normal``, leaving
    along ``direction`` (projected onto the plane); ``kw`` as CircleTrajectory (diameter_m,
    duration_s, accel_time_s)."""
    from uamqp.trajectories.circle import CircleTrajectory

    n = _unit("trajectory.normal", normal)
    d0 = _unit("trajectory.direction", direction)
    d = d0 - n * float(n @ d0)
    if np.linalg.norm(d) < 1e-9:
        raise ParameterError("trajectory.direction", np.asarray(direction).tolist(),
                             f"a direction not parallel to trajectory.normal = "
                             f"{np.asarray(normal).tolist()} (the circle leaves along its "
                             "projection onto the circle's plane)")
    e1 = d / np.linalg.norm(d)
    e2 = np.cross(n, e1)
    return SpatialTrajectory(CircleTrajectory(start=(0.0, 0.0), **kw), start,
                             np.column_stack([e1, e2]))


def load_picking_3d(start: Any, displacement: Any, **kw: float) -> SpatialTrajectory:
    """Sec. 7.2 load picking toward a grasp point ``start + displacement`` (3-D, dz < 0); ``kw``
    as LoadPickingTrajectory (timing and lift_m)."""
    from uamqp.trajectories.load_picking import LoadPickingTrajectory

    d = np.asarray(displacement, dtype=float).reshape(-1)
    if d.shape == (2,):
        return SpatialTrajectory(LoadPickingTrajectory(start=_plane_start(start),
                                                       displacement_m=d, **kw), start)
    if d.shape != (3,) or not np.isfinite(d).all():
        raise ParameterError("trajectory.displacement_m", d.tolist(), "a finite 2- or 3-vector")
    horiz = np.array([d[0], d[1], 0.0])
    h = float(np.linalg.norm(horiz))
    e1 = horiz / h if h > 1e-12 else np.array([1.0, 0.0, 0.0])
    E = np.column_stack([e1, [0.0, 0.0, 1.0]])
    planar = LoadPickingTrajectory(start=(0.0, float(np.asarray(start, dtype=float)[2])),
                                   displacement_m=(h, float(d[2])), **kw)
    return SpatialTrajectory(planar, start, E)


def _plane_start(start: Any) -> tuple[float, float]:
    s = np.asarray(start, dtype=float).reshape(-1)
    return float(s[0]), float(s[2])


def _any_perpendicular(e1: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to e1 (z-most, so vertical lines get a horizontal e2)."""
    ref = np.array([0.0, 0.0, 1.0]) if abs(e1[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    v = ref - e1 * float(e1 @ ref)
    return v / np.linalg.norm(v)
