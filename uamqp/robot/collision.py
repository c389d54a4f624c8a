"""Collision geometry of an aerial manipulator, built once at load (docs/qp.md, "Collision
avoidance").

Shapes (coal, the geometry library under Pinocchio), each fixed to one joint of the
:class:`~uamqp.robot.model.RobotModel` (0 = the world):

* URDF robots (one file, or a UAV file + an arm file joined at the mount by
  ``pin.appendModel``): the ``<collision>`` elements through Pinocchio's GeometryModel
  (``pin.buildGeomFromUrdfString``); a mesh is replaced once, at load, by its convex hull
  (``coal.ConvexBase.convexHull``): GJK on a hull of ~100 points costs a few us, the mesh's
  BVH ~250 us (the Hextilt's 20 mesh pairs took 66 ms per ``pin.computeDistances``). A mesh
  file that does not resolve is not required: the element is skipped and reported in
  :attr:`CollisionModel.skipped`.
* parametric arms: one capsule of radius ``link_radius_m`` per link, from its joint to its
  next joint (the last link: to the EE frame), a sphere for a link of zero length.
* the UAV: its body (the URDF's root-link geometry, or a :class:`UavBodySpec`) and its rotors
  as thin cylinders (disks, :class:`RotorSpec`); robots whose URDF has no rotor links (the
  Hextilt, Borinot) get them from :data:`EXAMPLE_ROTORS`.
* optionally the ground, a half-space ``z <= ground_z_m`` in the world.

Pairs: every arm link against the UAV body and every rotor, non-adjacent arm links against
each other, every arm link against the ground. Pairs that are adjacent (one joint the other's
parent, or the first arm link against the UAV body it is mounted on) or that collide at the
start configuration are excluded and reported (:attr:`CollisionModel.excluded`).

Per state, :meth:`CollisionModel.screened_distances` (what the QP step runs) skips every pair
whose distance bound, carried from the previous state, is still at or beyond the influence
distance: after GJK the bound is the distance, and between two states it shrinks by
W |pin.difference(q, q')| (:meth:`CollisionModel.motion_bound_weights`: no point of a shape
moves farther than that, at any configuration), so no pair within the influence distance is
skipped. :meth:`CollisionModel.distances` instead runs a spatial broad phase (bounding sphere
covers: a pair is kept when their smallest gap is below the influence distance, a lower bound
of the true distance). GJK (coal, through Pinocchio's GeometryModel: C++ placements and
distance calls) gives the distance and witness points of the pairs kept;
:meth:`CollisionModel.distance_jacobians` gives the rates of the distances over the
generalised velocity from the witness points and Pinocchio's world-frame joint Jacobians.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from uamqp.errors import ModelError, ParameterError
from uamqp.robot.model import RobotModel
from uamqp.robot.urdf import frame_id, prefixed

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
ARM, UAV_BODY, ROTOR, GROUND = "arm", "uav_body", "rotor", "ground"
# GJK's stopping tolerance (coal's default 1e-6 m is the size of the margin the damper keeps,
# tests/test_collision.py: d >= d_s - 1e-6, and it shows in finite-difference Jacobians)
GJK_TOLERANCE_M = 1e-9
# joint types by how a point moves with their coordinate (CollisionModel._shape_motion)
_REVOLUTE = frozenset({"JointModelRX", "JointModelRY", "JointModelRZ",
                       "JointModelRevoluteUnaligned", "JointModelRUBX", "JointModelRUBY",
                       "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"})
_PRISMATIC = frozenset({"JointModelPX", "JointModelPY", "JointModelPZ",
                        "JointModelPrismaticUnaligned"})
_UNBOUNDED = 1e12  # a weight no motion bound survives (finite: 0 * weight stays 0)


# -- specs -------------------------------------------------------------------------------------
def _vec3(field_name: str, value) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ParameterError(field_name, value, "3 finite numbers")
    return a


def _positive(field_name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0):
        raise ParameterError(field_name, value, "a finite number > 0 (m)")
    return float(value)


def _keys(field_name: str, data: Mapping, allowed: Sequence[str]) -> None:
    if not isinstance(data, Mapping):
        raise ParameterError(field_name, data, f"a mapping with keys among {', '.join(allowed)}")
    unknown = sorted(set(data) - set(allowed), key=str)
    if unknown:
        raise ParameterError(f"{field_name}.{unknown[0]}", data[unknown[0]],
                             f"a key among {', '.join(allowed)}")


@dataclass(frozen=True)
class RotorSpec:
    """One rotor disk: a cylinder of radius ``radius_m`` and height ``thickness_m`` centred at
    ``xyz_m`` in the UAV root frame, its axis along ``axis`` (normalised)."""

    xyz_m: tuple[float, float, float]
    radius_m: float
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    thickness_m: float = 0.01

    def validated(self, where: str) -> RotorSpec:
        xyz = _vec3(f"{where}.xyz_m", self.xyz_m)
        axis = _vec3(f"{where}.axis", self.axis)
        if not np.linalg.norm(axis) > 0:
            raise ParameterError(f"{where}.axis", list(self.axis), "a non-zero 3-vector")
        return RotorSpec(tuple(xyz), _positive(f"{where}.radius_m", self.radius_m),
                         tuple(axis / np.linalg.norm(axis)),
                         _positive(f"{where}.thickness_m", self.thickness_m))


_BODY_KEYS = {"box": ("type", "size_m", "xyz_m"), "sphere": ("type", "radius_m", "xyz_m"),
              "cylinder": ("type", "radius_m", "length_m", "xyz_m")}


@dataclass(frozen=True)
class UavBodySpec:
    """The UAV body as one primitive at ``xyz_m`` in the UAV root frame: ``box`` (``size_m``,
    full edge lengths x, y, z), ``sphere`` (``radius_m``) or ``cylinder`` (``radius_m``,
    ``length_m``, axis z)."""

    type: str
    xyz_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size_m: tuple[float, float, float] | None = None
    radius_m: float | None = None
    length_m: float | None = None

    def geometry(self, where: str) -> coal.ShapeBase:
        if self.type == "box":
            size = _vec3(f"{where}.size_m", self.size_m)
            if not np.all(size > 0):
                raise ParameterError(f"{where}.size_m", list(size), "3 lengths > 0 (m)")
            return coal.Box(*size)
        if self.type == "sphere":
            return coal.Sphere(_positive(f"{where}.radius_m", self.radius_m))
        if self.type == "cylinder":
            return coal.Cylinder(_positive(f"{where}.radius_m", self.radius_m),
                                 _positive(f"{where}.length_m", self.length_m))  # full length
        raise ParameterError(f"{where}.type", self.type, "'box', 'sphere' or 'cylinder'")


@dataclass(frozen=True)
class UavGeometrySpec:
    """The ``uav: {body: ..., rotors: [{xyz_m, radius_m, axis}]}`` section (both optional:
    a body replaces the URDF root link's own collision geometry)."""

    body: UavBodySpec | None = None
    rotors: tuple[RotorSpec, ...] = ()

    @classmethod
    def from_mapping(cls, data: Mapping, where: str = "uav") -> UavGeometrySpec:
        """Parsed strictly; every problem a :class:`ParameterError` naming the key path."""
        _keys(where, data, ("body", "rotors"))
        body = None
        if data.get("body") is not None:
            b = data["body"]
            _keys(f"{where}.body", b, ("type", "size_m", "radius_m", "length_m", "xyz_m"))
            kind = b.get("type")
            if kind not in _BODY_KEYS:
                raise ParameterError(f"{where}.body.type", kind, "'box', 'sphere' or 'cylinder'")
            _keys(f"{where}.body", b, _BODY_KEYS[kind])
            body = UavBodySpec(kind, tuple(_vec3(f"{where}.body.xyz_m", b.get("xyz_m", (0, 0, 0)))),
                               b.get("size_m"), b.get("radius_m"), b.get("length_m"))
            body.geometry(f"{where}.body")
        rotors = data.get("rotors", ())
        if not isinstance(rotors, Sequence) or isinstance(rotors, str):
            raise ParameterError(f"{where}.rotors", rotors, "a list of {xyz_m, radius_m, axis}")
        out = []
        for i, r in enumerate(rotors):
            at = f"{where}.rotors.{i}"
            _keys(at, r, ("xyz_m", "radius_m", "axis", "thickness_m"))
            for key in ("xyz_m", "radius_m"):
                if key not in r:
                    raise ParameterError(f"{at}.{key}", None, "a value (required)")
            out.append(RotorSpec(r["xyz_m"], r["radius_m"], r.get("axis", (0.0, 0.0, 1.0)),
                                 r.get("thickness_m", 0.01)).validated(at))
        return cls(body, tuple(out))


def _ring(radius_m: float, angles_deg: Sequence[float], z_m: float, prop_m: float
          ) -> tuple[RotorSpec, ...]:
    return tuple(RotorSpec((radius_m * math.cos(math.radians(a)),
                            radius_m * math.sin(math.radians(a)), z_m), prop_m)
                 for a in angles_deg)


# The example-robot-data URDFs have no rotor links. Hub positions estimated from their body
# meshes (tests/test_collision.py recomputes them): Hextilt, the centroids of the six vertex
# clusters of hextilt.dae beyond 60 % of its radius (R = 0.393 m at 2.6 + 60 k deg, -+2.7 deg
# alternating), disk plane 5 mm above the clusters' top (z 0.028 m); Borinot, the four motor
# clusters of borinot__base_link.dae in the 0.155-0.215 m band (R = 0.166 m at +-49.6 and
# +-130.7 deg), 5 mm above their top (z 0.055 m). Propeller radii are not in the files:
# assumed 0.12 m (Hextilt, hubs 0.393 m apart) and 0.10 m (Borinot, hubs 0.216 m apart).
EXAMPLE_ROTORS: dict[str, UavGeometrySpec] = {
    "hextilt_flying_arm_5": UavGeometrySpec(rotors=_ring(
        0.393, (2.6, 57.3, 122.7, 177.4, -117.2, -62.7), 0.033, 0.12)),
    "borinot_flying_arm_2": UavGeometrySpec(rotors=_ring(
        0.166, (49.6, 130.7, -130.7, -49.6), 0.060, 0.10)),
}


# -- shapes and pairs ----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CollisionShape:
    """One convex shape fixed to joint ``joint`` (0: the world) at ``placement`` (joint
    frame). ``kind``: arm, uav_body, rotor or ground. ``center_local`` (3,), ``radius_m``:
    a bounding sphere in the joint frame (infinite for the ground)."""

    name: str
    kind: str
    joint: int
    geometry: coal.CollisionGeometry
    placement: pin.SE3
    center_local: np.ndarray
    radius_m: float


@dataclass(slots=True)
class PairDistance:
    """The distance of pair ``pair`` (index into :attr:`CollisionModel.pairs`) at one state:
    ``distance_m`` (negative when penetrating), witness points ``p_a``, ``p_b`` (3,) m, world,
    and the unit normal ``normal`` (3,) from a to b."""

    pair: int
    distance_m: float
    p_a: np.ndarray
    p_b: np.ndarray
    normal: np.ndarray


def _bounding_sphere(geom: coal.CollisionGeometry, placement: pin.SE3) -> tuple[np.ndarray,
                                                                               float]:
    geom.computeLocalAABB()
    return placement.act(np.array(geom.aabb_center)), float(geom.aabb_radius)


def _shape(name: str, kind: str, joint: int, geom, placement: pin.SE3) -> CollisionShape:
    if kind == GROUND:
        return CollisionShape(name, kind, 0, geom, placement, np.zeros(3), math.inf)
    c, r = _bounding_sphere(geom, placement)
    return CollisionShape(name, kind, joint, geom, placement, c, r)


def sphere_cover(s: CollisionShape) -> list[tuple[np.ndarray, float]]:
    """Spheres (centre in the joint frame (3,), radius m) whose union holds the shape: a
    capsule of half-length L and radius r by m = clip(ceil(L / r), 1, 4) spheres of radius
    r + L / m spaced 2 L / m along its axis (each holds its slice: sqrt((L/m)^2 + r^2) <=
    r + L / m, the end caps by the triangle inequality); any other shape by its bounding
    sphere. The ground is no sphere (its pairs are bounded by the spheres' height)."""
    if s.kind == GROUND:
        return []
    g = s.geometry
    if isinstance(g, coal.Capsule):
        L, r = float(g.halfLength), float(g.radius)
        m = int(min(max(math.ceil(L / r), 1), 4))
        zs = -L + (2 * np.arange(m) + 1) * L / m
        return [(s.placement.act(np.array([0.0, 0.0, z])), r + L / m) for z in zs]
    return [(np.array(s.center_local, dtype=float), s.radius_m)]


def _rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the unit vector ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, axis), float(z @ axis)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return pin.exp3(v / np.linalg.norm(v) * math.atan2(np.linalg.norm(v), c))


def hull_of(geom: coal.CollisionGeometry) -> coal.CollisionGeometry:
    """The convex hull of a mesh (``coal.BVHModelBase``), any other shape unchanged."""
    if not isinstance(geom, coal.BVHModelBase):
        return geom
    pts = coal.StdVec_Vec3s()
    pts.extend(list(np.asarray(geom.vertices(), dtype=float)))
    return coal.ConvexBase.convexHull(pts, False, None)


ARM_SHAPES = ("hull", "capsule")


def fitted_capsule(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(a, b, r): a capsule (the points within r of the segment a-b) that contains every
    point of ``points`` (k, 3), m.

    Fit: the segment lies on the line through the points' mean c along their principal
    axis u (the eigenvector of the largest eigenvalue of their covariance). With t_i =
    u . (p_i - c) and the radial distance r_i = |p_i - c - t_i u|, no capsule on that line
    holds every point with a radius below max r_i, so r = max r_i. Point i is within r of the
    segment [t_lo, t_hi] iff the segment meets [t_i - s_i, t_i + s_i], s_i = sqrt(r^2 -
    r_i^2); the shortest segment meeting every such interval runs from min (t_i + s_i) to
    max (t_i - s_i) (a single point, their midpoint, when the first exceeds the second).
    So the capsule holds every point, its radius is the smallest on that line, and some
    point lies on its surface (the one of largest r_i: max_i dist(p_i, segment) = r).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    c = P.mean(axis=0)
    X = P - c
    u = np.linalg.eigh(X.T @ X)[1][:, -1]
    t = X @ u
    radial = np.linalg.norm(X - np.outer(t, u), axis=1)
    r = float(radial.max())
    s = np.sqrt(np.maximum(r * r - radial * radial, 0.0))
    right, left = float((t + s).min()), float((t - s).max())
    lo, hi = (right, left) if right <= left else ((right + left) / 2,) * 2
    return c + lo * u, c + hi * u, r


def _hull_points(geom: coal.CollisionGeometry) -> np.ndarray:
    """The vertices of a mesh's convex hull (k, 3), in the geometry's frame."""
    hull = hull_of(geom)
    if not isinstance(hull, coal.ConvexBase):
        raise ModelError("collision.arm_shapes", f"a capsule is fitted to a mesh; this arm "
                         f"shape is a {type(geom).__name__}")
    return np.array([hull.point(i) for i in range(hull.num_points)], dtype=float)


def _fitted_capsule_shape(name: str, joint: int, a: np.ndarray, b: np.ndarray, r: float
                          ) -> CollisionShape:
    """The arm shape of radius r whose segment runs from a to b (joint frame): a capsule,
    ``coal.Capsule(radius, lz)`` taking the full segment length lz, or a sphere at a == b."""
    length = float(np.linalg.norm(b - a))
    if length < 1e-12:
        return _shape(name, ARM, joint, coal.Sphere(r), pin.SE3(np.eye(3), (a + b) / 2))
    R = _rotation_z_to((b - a) / length)
    return _shape(name, ARM, joint, coal.Capsule(r, length), pin.SE3(R, (a + b) / 2))


def _capsule(name: str, joint: int, a: np.ndarray, b: np.ndarray, r: float) -> CollisionShape:
    """The capsule of radius r from a to b (joint frame); a sphere when a == b."""
    length = float(np.linalg.norm(b - a))
    if length < 1e-9:
        return _shape(name, ARM, joint, coal.Sphere(r), pin.SE3(np.eye(3), a))
    R = _rotation_z_to((b - a) / length)
    # coal.Capsule(radius, lz) and coal.Cylinder(radius, lz) take the FULL length lz
    # (halfLength = lz / 2)
    return _shape(name, ARM, joint, coal.Capsule(r, length), pin.SE3(R, (a + b) / 2))


def _parametric_arm(robot: RobotModel, radius: Sequence[float]) -> list[CollisionShape]:
    """One capsule per arm link, from its joint to its first child joint, or to the EE frame
    (if on this link), else a sphere."""
    m = robot.model
    out = []
    for i, j in enumerate(robot.arm):
        children = [c for c in range(j.joint_id + 1, m.njoints) if m.parents[c] == j.joint_id]
        ee = m.frames[robot.ee_frame]
        if children:
            end = np.array(m.jointPlacements[children[0]].translation)
        elif ee.parentJoint == j.joint_id:
            end = np.array(ee.placement.translation)
        else:
            end = np.zeros(3)
        out.append(_capsule(f"link_{i + 1}", j.joint_id, np.zeros(3), end, radius[i]))
    return out


def _mesh_file(filename: str, urdf: Path, dirs: Sequence[str]) -> Path | None:
    """The file a URDF mesh ``filename`` names (package://, file:// or relative to the URDF),
    or None when it does not exist."""
    if filename.startswith("package://"):
        cands = [Path(d, filename[len("package://"):]) for d in dirs]
    elif filename.startswith("file://"):
        cands = [Path(filename[len("file://"):])]
    else:
        cands = [urdf.parent / filename]
    return next((c.resolve() for c in cands if c.is_file()), None)


def _resolved_urdf(path: Path, dirs: Sequence[str]) -> tuple[str, list[str]]:
    """The URDF's text with every collision mesh named by its absolute path, and the
    ``<collision>`` elements whose mesh file does not exist removed (listed)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        raise ModelError("model.urdf", f"cannot read {str(path)!r}: {e}") from e
    skipped = []
    for link in root.findall("link"):
        for col in link.findall("collision"):
            mesh = col.find("geometry/mesh")
            if mesh is None:
                continue
            found = _mesh_file(mesh.get("filename", ""), path, dirs)
            if found is None:
                link.remove(col)
                skipped.append(f"{link.get('name')}: collision mesh "
                               f"{mesh.get('filename')!r} not found (element skipped)")
            else:
                mesh.set("filename", str(found))
    return ET.tostring(root, encoding="unicode"), skipped


def _geometry_of(model: pin.Model, path: Path, package_dirs: Sequence[str], field_name: str
                 ) -> tuple[pin.GeometryModel, list[str]]:
    """The collision GeometryModel of the URDF at ``path`` for ``model``, and the skipped
    elements (:func:`_resolved_urdf`)."""
    dirs = [str(p) for p in list(path.parents)[:6]] + list(package_dirs)
    text, skipped = _resolved_urdf(path, dirs)
    try:
        return pin.buildGeomFromUrdfString(model, text, pin.GeometryType.COLLISION,
                                           package_dirs=dirs), skipped
    except (RuntimeError, ValueError, OSError) as e:
        raise ModelError(field_name, f"Pinocchio cannot read the collision geometry of "
                         f"{str(path)!r}: {e}") from e


def _pair_geometry(robot: RobotModel, package_dirs: Sequence[str]
                   ) -> tuple[pin.GeometryModel, list[str]]:
    """A UAV URDF + arm URDF robot (:func:`~uamqp.robot.urdf.load_urdf_pair`): both files'
    geometry joined by ``pin.appendModel`` at the recorded mount, the arm's joints and frames
    prefixed as the robot's (geometry objects keep their link names)."""
    pu, pa = (Path(p) for p in robot.source.split(" + ", 1))
    uav = pin.buildModelFromUrdf(str(pu), pin.JointModelFreeFlyer())
    arm = pin.buildModelFromUrdf(str(pa))
    gu, su = _geometry_of(uav, pu, package_dirs, "model.uav_urdf")
    ga, sa = _geometry_of(arm, pa, package_dirs, "model.arm_urdf")
    mount = pin.SE3(pin.rpy.rpyToMatrix(np.array(robot.meta["mount_rpy_rad"], dtype=float)),
                    np.array(robot.meta["mount_xyz_m"], dtype=float))
    model, gm = pin.appendModel(uav, prefixed(arm, robot.meta["arm_prefix"]), gu, ga,
                                frame_id(uav, robot.meta["root_link"], "model.uav_urdf"), mount)
    if model.njoints != robot.model.njoints:
        raise ModelError("model.arm_urdf", f"{robot.name}: the joined geometry model has "
                         f"{model.njoints} joints, the robot {robot.model.njoints}")
    return gm, su + sa


def _urdf_shapes(robot: RobotModel, replace_body: bool, package_dirs: Sequence[str],
                 arm_shapes: str = "hull") -> tuple[list[CollisionShape], list[str]]:
    """The URDF's collision elements as shapes (meshes as hulls; with ``arm_shapes =
    "capsule"`` each arm mesh as the capsule :func:`fitted_capsule` fits to its hull), and
    the skipped ones."""
    if "arm_prefix" in robot.meta:
        gm, skipped = _pair_geometry(robot, package_dirs)
    else:
        gm, skipped = _geometry_of(robot.model, Path(robot.source), package_dirs, "model.urdf")
    root = robot.meta.get("root_link", "")
    shapes = []
    for o in gm.geometryObjects:
        on_uav = o.parentJoint == robot.uav_joint
        if on_uav and replace_body and o.name.rsplit("_", 1)[0] == root:
            continue
        kind = UAV_BODY if on_uav else ARM
        if kind == ARM and arm_shapes == "capsule" and isinstance(o.geometry,
                                                                  coal.BVHModelBase):
            pts = np.array([o.placement.act(p) for p in _hull_points(o.geometry)])
            shapes.append(_fitted_capsule_shape(o.name, o.parentJoint, *fitted_capsule(pts)))
            continue
        shapes.append(_shape(o.name, kind, o.parentJoint, hull_of(o.geometry), o.placement))
    return shapes, skipped


def _uav_shapes(robot: RobotModel, spec: UavGeometrySpec) -> list[CollisionShape]:
    out = []
    if spec.body is not None:
        out.append(_shape("uav_body", UAV_BODY, robot.uav_joint, spec.body.geometry("uav.body"),
                          pin.SE3(np.eye(3), np.array(spec.body.xyz_m, dtype=float))))
    for i, r in enumerate(spec.rotors):
        r = r.validated(f"uav.rotors.{i}")
        place = pin.SE3(_rotation_z_to(np.array(r.axis)), np.array(r.xyz_m))
        out.append(_shape(f"rotor_{i + 1}", ROTOR, robot.uav_joint,
                          coal.Cylinder(r.radius_m, r.thickness_m), place))
    return out


@dataclass(frozen=True)
class CollisionPair:
    """Shapes ``a`` (always an arm link) and ``b``, indices into :attr:`CollisionModel.shapes`;
    ``name`` e.g. ``"link_4 / rotor_2"``."""

    a: int
    b: int
    name: str


@dataclass(eq=False)
class CollisionModel:
    """Shapes, checked pairs and excluded pairs of one robot (module docstring). Build with
    :meth:`from_robot`.

    Attributes:
        robot; shapes; pairs (the checked ones); excluded: ``(pair name, reason)`` for every
        pair left out; skipped: collision elements that could not be loaded.
    """

    robot: RobotModel
    shapes: list[CollisionShape]
    pairs: list[CollisionPair]
    excluded: list[tuple[str, str]] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    @classmethod
    def from_robot(cls, robot: RobotModel, *, q0: np.ndarray | None = None,
                   uav: UavGeometrySpec | Mapping | None = None,
                   link_radius_m: float | Sequence[float] = 0.02,
                   ground_z_m: float | None = None,
                   package_dirs: Sequence[str] = (),
                   arm_shapes: str | None = None) -> CollisionModel:
        """The collision model of ``robot`` (module docstring).

        Args:
            q0 (nq,): the start configuration (pairs colliding there are excluded); default
                the robot's neutral configuration.
            uav: body and rotors (:class:`UavGeometrySpec` or its mapping); default
                :data:`EXAMPLE_ROTORS` for the robot's name, else none.
            link_radius_m: capsule radius of a parametric arm's links (one, or one per link).
            ground_z_m: the ground plane's height in the world, or None for no ground.
            arm_shapes: a URDF arm's link shapes, ``"hull"`` (the default: each mesh's
                convex hull) or ``"capsule"`` (the capsule :func:`fitted_capsule` fits to
                it: smooth, so a damper row's Jacobian does not jump where a polytope's
                closest vertex switches, docs/qp.md); a parametric arm is capsules anyway
                (None or ``"capsule"``).

        Raises:
            ParameterError: a bad spec value (naming ``uav.<key>``, ``link_radius_m``,
                ``arm_shapes``, ...).
            ModelError: a URDF whose collision geometry Pinocchio cannot read (naming
                ``model.urdf``, ``model.uav_urdf`` or ``model.arm_urdf``).
        """
        spec = _uav_spec(robot, uav)
        shapes, skipped = _arm_and_body(robot, spec, link_radius_m, package_dirs, arm_shapes)
        shapes += _uav_shapes(robot, spec)
        if ground_z_m is not None:
            if isinstance(ground_z_m, bool) or not isinstance(ground_z_m, (int, float)) or (
                    not math.isfinite(ground_z_m)):
                raise ParameterError("ground_z_m", ground_z_m, "a finite height (m) or null")
            z = float(ground_z_m)
            shapes.append(_shape("ground", GROUND, 0, coal.Halfspace(np.array([0.0, 0, 1]), z),
                                 pin.SE3.Identity()))
        q = pin.neutral(robot.model) if q0 is None else np.asarray(q0, dtype=float)
        if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
            raise ParameterError("q0", np.asarray(q0).tolist(),
                                 f"a finite configuration of {robot.nq} numbers (nq)")
        model = cls(robot, shapes, [], [], skipped)
        model._make_pairs(q)
        return model

    def _make_pairs(self, q0: np.ndarray) -> None:
        m = self.robot.model
        candidates = []
        for ia, sa in enumerate(self.shapes):
            if sa.kind != ARM:
                continue
            for ib, sb in enumerate(self.shapes):
                if ib == ia or (sb.kind == ARM and ib < ia) or sb.joint == sa.joint:
                    continue
                pair = CollisionPair(ia, ib, f"{sa.name} / {sb.name}")
                if sb.kind in (ARM, UAV_BODY) and (m.parents[sa.joint] == sb.joint
                                                   or m.parents[sb.joint] == sa.joint):
                    self.excluded.append((pair.name, "adjacent"))
                else:
                    candidates.append(pair)
        data = m.createData()
        pin.forwardKinematics(m, data, q0)
        self.pairs = candidates
        self._prepare()
        pin.updateGeometryPlacements(m, data, self._gm, self._gd)
        start = [self._pair_distance(k).distance_m for k in range(len(candidates))]
        self.pairs = []
        for pair, d in zip(candidates, start):
            if d <= 0:
                self.excluded.append((pair.name, f"colliding at the start (d = {d:.4g} m)"))
            else:
                self.pairs.append(pair)
        self._prepare()

    def _prepare(self) -> None:
        """Pinocchio's geometry model of the shapes and pairs (its C++ places every shape
        and runs coal's GJK per pair), the joints' support masks, the per-pair motion
        bounds (:meth:`motion_bound_weights`) and the broad phase's arrays."""
        gm = pin.GeometryModel()
        for s in self.shapes:
            gm.addGeometryObject(pin.GeometryObject(s.name, s.joint, s.placement, s.geometry))
        for p in self.pairs:
            gm.addCollisionPair(pin.CollisionPair(p.a, p.b))
        self._gm, self._gd = gm, pin.GeometryData(gm)
        with warnings.catch_warnings():  # coal 3 deprecates the flag; no other switch yet
            warnings.simplefilter("ignore", DeprecationWarning)
            for req in self._gd.distanceRequests:
                req.gjk_tolerance = GJK_TOLERANCE_M
                # cold GJK starts: the witness points equal coal's on a fresh GeometryData
                # (a guess cached from the last state moves them by up to 2e-5 m where they
                # are ill-conditioned) and a state's answer does not depend on the history
                req.enable_cached_gjk_guess = False
        # Pinocchio may store a pair as (b, a): its witness points then come swapped
        self._swap = [gm.collisionPairs[k].first != p.a for k, p in enumerate(self.pairs)]
        m = self.robot.model
        self._support = np.zeros((m.njoints, m.nv))  # row j: 1 on the v columns moving j
        for j in range(1, m.njoints):
            for k in list(m.supports[j])[1:]:
                self._support[j, m.idx_vs[k]: m.idx_vs[k] + m.nvs[k]] = 1.0
        # per pair (2, nv): +support of b's joint, -support of a's (d' = v(p_b) - v(p_a))
        self._pair_masks = np.array([(self._support[self.shapes[p.b].joint],
                                      -self._support[self.shapes[p.a].joint])
                                     for p in self.pairs]).reshape(len(self.pairs), 2, m.nv)
        self._bound_w = self.motion_bound_weights()
        self._joints = sorted({s.joint for s in self.shapes if s.kind != GROUND})
        where = {j: k for k, j in enumerate(self._joints)}
        # joint k + 1 of self._joints sits at self._H[k + 1]; self._H[0] = the world
        self._sj = np.array([where.get(s.joint, -1) + 1 for s in self.shapes], dtype=int)
        self._H = np.tile(np.eye(4), (len(self._joints) + 1, 1, 1))
        self._prepare_spheres()

    def _shape_motion(self, s: CollisionShape) -> np.ndarray:
        """(nv,) w with: moving coordinate i of v alone by dv_i (``pin.difference``) moves no
        point of shape s by more than w_i |dv_i| (m), at any configuration. Walking from
        s's joint to the root, rho = the largest distance of a point of s from the current
        joint's origin (|c| + r of its bounding sphere, then + each joint offset and a
        prismatic joint's travel): a revolute joint moves a point by at most rho |dv| (the
        chord of an arc of radius <= rho), a prismatic one by |dv|, a free flyer's local
        twist (v, omega) by |v| + |omega| rho <= |v|_1 + rho |omega|_1. Any other joint
        type (or an unbounded travel before a revolute joint): _UNBOUNDED."""
        m = self.robot.model
        w = np.zeros(m.nv)
        if s.joint == 0:
            return w
        rho, k = float(np.linalg.norm(s.center_local)) + s.radius_m, s.joint
        while k > 0:
            jm = m.joints[k]
            i, kind, travel = jm.idx_v, jm.shortname(), 0.0
            if kind in _REVOLUTE:
                w[i] = rho
            elif kind in _PRISMATIC:
                w[i] = 1.0
                lo = float(m.lowerPositionLimit[jm.idx_q])
                hi = float(m.upperPositionLimit[jm.idx_q])
                travel = max(abs(lo), abs(hi)) if math.isfinite(lo + hi) else _UNBOUNDED
            elif kind == "JointModelFreeFlyer":
                w[i: i + 3], w[i + 3: i + 6], travel = 1.0, rho, _UNBOUNDED
            else:
                w[i: i + jm.nv] = _UNBOUNDED
            rho = min(rho + float(np.linalg.norm(m.jointPlacements[k].translation)) + travel,
                      _UNBOUNDED)
            k = m.parents[k]
        return w

    def motion_bound_weights(self) -> np.ndarray:
        """(n_pairs, nv) W: |d(q') - d(q)| <= W |pin.difference(q, q')| for every pair and
        any two configurations (docs/qp.md, "Broad phase"). Move the joints one at a time:
        a joint supporting both shapes moves them rigidly together (d unchanged), one
        supporting one shape moves its points by at most that shape's weight times |dv_i|
        (:meth:`_shape_motion`), and a distance between two sets changes by no more than
        the largest displacement of their points."""
        S = self._support
        out = np.zeros((len(self.pairs), self.robot.nv))
        for k, p in enumerate(self.pairs):
            sa, sb = S[self.shapes[p.a].joint], S[self.shapes[p.b].joint]
            wa, wb = self._shape_motion(self.shapes[p.a]), self._shape_motion(self.shapes[p.b])
            out[k] = np.where(sa > sb, wa, 0.0) + np.where(sb > sa, wb, 0.0)
        return out

    def _prepare_spheres(self) -> None:
        """The broad phase's sphere covers (:func:`sphere_cover`) and, per pair, the runs of
        sphere pairs whose minimum gap bounds its distance from below."""
        cover = [sphere_cover(s) for s in self.shapes]
        first = np.cumsum([0] + [len(c) for c in cover])
        self._sph_joint = np.repeat(self._sj, [len(c) for c in cover])
        self._sph_c = np.array([np.append(c, 1.0) for cv in cover for c, _ in cv]
                               ).reshape(-1, 4, 1)
        self._sph_r = np.array([r for cv in cover for _, r in cv])
        su, sv, starts, gu, gz, gstarts = [], [], [], [], [], []
        self._pair_s, self._pair_g = [], []
        for k, p in enumerate(self.pairs):
            us = range(first[p.a], first[p.a + 1])
            if self.shapes[p.b].kind == GROUND:
                self._pair_g.append(k)
                gstarts.append(len(gu))
                gu += us
                gz += [self.shapes[p.b].geometry.d] * len(us)
                continue
            self._pair_s.append(k)
            starts.append(len(su))
            for u in us:
                for v in range(first[p.b], first[p.b + 1]):
                    su.append(u)
                    sv.append(v)
        self._pair_s, self._pair_g = np.array(self._pair_s, int), np.array(self._pair_g, int)
        self._su, self._sv, self._starts = (np.array(x, int) for x in (su, sv, starts))
        self._rab = self._sph_r[self._su] + self._sph_r[self._sv]
        self._gu, self._gstarts = np.array(gu, int), np.array(gstarts, int)
        self._g_off = np.array(gz) + self._sph_r[self._gu] if gu else np.zeros(0)

    # -- per state -----------------------------------------------------------------------------
    def _world(self, data: pin.Data) -> np.ndarray:
        """The joints' homogeneous poses at ``data.oMi`` (k + 1, 4, 4), index 0 the world."""
        oMi = data.oMi
        H = self._H
        for k, j in enumerate(self._joints, start=1):
            H[k] = oMi[j].homogeneous
        return H

    def place(self, data: pin.Data) -> None:
        """Place every shape at the joint placements of ``data`` (``data.oMi`` current)."""
        pin.updateGeometryPlacements(self.robot.model, data, self._gm, self._gd)

    def _pair_distance(self, k: int) -> PairDistance:
        """Pair k's distance at the placement of the last :meth:`place`."""
        res = pin.computeDistance(self._gm, self._gd, k)
        return self._witness(k, res.min_distance, res)

    def _witness(self, k: int, d: float, res) -> PairDistance:
        pa, pb = res.getNearestPoint1(), res.getNearestPoint2()
        if self._swap[k]:
            pa, pb = pb, pa
        a0, a1, a2 = pa.tolist()
        b0, b1, b2 = pb.tolist()
        x, y, z = b0 - a0, b1 - a1, b2 - a2
        nrm = math.sqrt(x * x + y * y + z * z)
        if nrm > 1e-9:
            s = 1.0 / nrm if d >= 0 else -1.0 / nrm  # penetrating: p_b lies inside a
            n = np.array((x * s, y * s, z * s))
        else:
            n = np.array(res.normal) * (-1.0 if self._swap[k] else 1.0)
        return PairDistance(k, float(d), pa, pb, n)

    def broad_phase(self, data: pin.Data, influence_m: float,
                    H: np.ndarray | None = None) -> np.ndarray:
        """Indices of the pairs whose sphere covers (or cover and ground) come within
        ``influence_m``: the smallest gap between spheres covering the two shapes is a lower
        bound of their distance, so no pair within is dropped."""
        if not self.pairs:
            return np.zeros(0, dtype=int)
        if H is None:
            H = self._world(data)
        c = (H[self._sph_joint] @ self._sph_c)[:, :3, 0]  # sphere centres, world
        kept = []
        if self._pair_s.size:
            diff = c[self._su] - c[self._sv]
            gap = np.sqrt((diff * diff).sum(axis=1)) - self._rab
            kept.append(self._pair_s[np.minimum.reduceat(gap, self._starts) < influence_m])
        if self._pair_g.size:  # spheres above the ground plane z = d
            gap = c[self._gu, 2] - self._g_off
            kept.append(self._pair_g[np.minimum.reduceat(gap, self._gstarts) < influence_m])
        return kept[0] if len(kept) == 1 else np.concatenate(kept)

    def distances(self, data: pin.Data, influence_m: float = math.inf) -> list[PairDistance]:
        """Distance and witness points of every pair the broad phase keeps within
        ``influence_m`` (m; every pair when infinite), at the joint placements of ``data``
        (``data.oMi`` current)."""
        kept = (range(len(self.pairs)) if math.isinf(influence_m)
                else self.broad_phase(data, influence_m).tolist())
        self.place(data)
        return [self._pair_distance(k) for k in kept]

    def screen(self) -> DistanceScreen:
        """A :class:`DistanceScreen` over this model's pairs (one per planner run)."""
        return DistanceScreen(np.full(len(self.pairs), -math.inf))

    def screened_distances(self, screen: DistanceScreen, data: pin.Data, q: np.ndarray,
                           influence_m: float) -> list[PairDistance]:
        """The distances (with witness points) of every pair closer than ``influence_m`` at
        ``q`` (``data.oMi`` at q), GJK only for the pairs ``screen`` cannot rule out.

        After an exact distance d(q) a pair's bound is L = d(q); at the next state q',
        L <- L - W |pin.difference(q, q')| (:meth:`motion_bound_weights`), which stays <=
        d(q') for any q' (no speed limit assumed). Pairs with L >= d_i are skipped; the
        others get GJK, and L becomes their distance (docs/qp.md, "Broad phase").
        """
        L, rm = screen.lower_m, self.robot.model
        if screen.q is not None:
            L -= self._bound_w @ np.abs(pin.difference(rm, screen.q, q))
        screen.q = np.array(q, dtype=float)
        cand = (L < influence_m).nonzero()[0].tolist()
        if not cand:
            return []
        pin.updateGeometryPlacements(rm, data, self._gm, self._gd)
        gm, gd, out = self._gm, self._gd, []
        for k in cand:
            res = pin.computeDistance(gm, gd, k)
            d = L[k] = res.min_distance
            if d < influence_m:
                out.append(self._witness(k, d, res))
        return out

    def distance_jacobians(self, data: pin.Data, pds: Sequence[PairDistance]) -> np.ndarray:
        """(m, nv) rows g with d' = g v, one per pair distance: n^T (J_b(p_b) - J_a(p_a)),
        each J(p) the world velocity of the point p fixed to its shape's joint. With
        Pinocchio's world-frame joint Jacobians ``data.J`` (current after
        ``computeJointJacobians`` or ``computeCentroidalMap``), the spatial velocity at the
        world origin (v_0; omega): n^T (v_0 + omega x p) = [n; p x n]^T J, over the columns
        that support the shape's joint."""
        w, ks = [], []
        for pd in pds:
            n0, n1, n2 = pd.normal.tolist()
            for p in (pd.p_b, pd.p_a):
                x, y, z = p.tolist()
                w.append((n0, n1, n2, y * n2 - z * n1, z * n0 - x * n2, x * n1 - y * n0))
            ks.append(pd.pair)
        m, nv = len(ks), self.robot.nv
        rates = np.dot(w, data.J).reshape(m, 2, nv)  # [n; p x n]^T J at p_b, p_a
        return (rates * self._pair_masks[ks]).sum(axis=1)

    def distance_jacobian(self, data: pin.Data, pd: PairDistance) -> np.ndarray:
        """(nv,) g with d' = g v for one pair distance (:meth:`distance_jacobians`)."""
        return self.distance_jacobians(data, [pd])[0]

    def min_distance(self, data: pin.Data) -> tuple[float, str]:
        """(the smallest distance over every checked pair, m; that pair's name) at ``data``
        (inf and "" without pairs): for trajectory.csv / ``min_collision_distance_m``."""
        if not self.pairs:
            return math.inf, ""
        self.place(data)
        gm, gd = self._gm, self._gd
        d = [pin.computeDistance(gm, gd, k).min_distance for k in range(len(self.pairs))]
        k = int(np.argmin(d))
        return float(d[k]), self.pairs[k].name


@dataclass(eq=False)
class DistanceScreen:
    """Per-pair lower bounds of the distance carried from one state to the next
    (:meth:`CollisionModel.screened_distances`): ``lower_m`` (n_pairs,) m, ``q`` the
    configuration they hold at (None: no bound yet, every pair is checked)."""

    lower_m: np.ndarray
    q: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the bounds: the next state checks every pair."""
        self.lower_m[:] = -math.inf
        self.q = None


def _uav_spec(robot: RobotModel, uav) -> UavGeometrySpec:
    if uav is None:
        return EXAMPLE_ROTORS.get(robot.name, UavGeometrySpec())
    if isinstance(uav, UavGeometrySpec):
        return uav
    return UavGeometrySpec.from_mapping(uav)


def _arm_and_body(robot: RobotModel, spec: UavGeometrySpec, link_radius_m, package_dirs,
                  arm_shapes: str | None = None) -> tuple[list[CollisionShape], list[str]]:
    parametric = robot.source == "parametric"
    allowed = ("capsule",) if parametric else ARM_SHAPES
    if arm_shapes is not None and arm_shapes not in allowed:
        raise ParameterError("arm_shapes", arm_shapes, " or ".join(map(repr, allowed)) + (
            " (a parametric arm's links are capsules)" if parametric else ""))
    if not parametric:
        return _urdf_shapes(robot, spec.body is not None, package_dirs, arm_shapes or "hull")
    radius = np.broadcast_to(np.asarray(link_radius_m, dtype=float), (robot.n,)) if np.ndim(
        link_radius_m) == 0 else np.asarray(link_radius_m, dtype=float)
    if radius.shape != (robot.n,):
        raise ParameterError("link_radius_m", link_radius_m,
                             f"one radius or {robot.n} (one per link), m")
    for i, r in enumerate(radius):
        _positive(f"link_radius_m.{i}" if np.ndim(link_radius_m) else "link_radius_m", float(r))
    return _parametric_arm(robot, radius.tolist()), []
