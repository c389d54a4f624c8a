"""The collision shapes and the closest pair in the animation (issue 18, item 5).

For a run whose scenario has a ``collision:`` section, :func:`collision_model` rebuilds the
:class:`~uamqp.robot.collision.CollisionModel` the run checked (the section's geometry on the
rebuilt robot, its pairs chosen at the scenario's initial configuration, as
:func:`uamqp.runner.validated_collision` does) and :func:`closest_pairs` evaluates it at the
animation's own frames: per frame the pair :meth:`CollisionModel.min_distance` names, its
distance and its two witness points (coal's nearest points, world frame), and the world
placement of every joint that carries a shape.

Drawing (:func:`shape_objects`): every shape as a semi-transparent triangle mesh in its own
frame (coal's conventions: capsules, cylinders and cones along their local z), under one
animated node per joint (``/meshcat/collision/shapes/j<joint>/<shape>``), the ground
half-space as a square patch under the scene. Round shapes are smooth (the viewer computes
their vertex normals), boxes and convex hulls flat-shaded per face (a URDF mesh is drawn as
the convex hull coal checks: its hull vertices and faces only).
The closest pair is a rod between its witness points with a ball at each, placed and
coloured by the page's script (:data:`PAGE_SCRIPT`) from the per-frame data
(:func:`collision_data`): green above the influence distance d_i, amber between the safety
distance d_s and d_i, red below d_s; between two frames of one pair the script interpolates
the witness points and the distance, else it shows the nearest frame.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from uamqp.robot.collision import ARM, GROUND, ROTOR, UAV_BODY, CollisionModel
from uamqp.robot.model import RobotModel

SHAPE_COLORS = {ARM: 0x9467bd, UAV_BODY: 0x59606d, ROTOR: 0x4e79a7, GROUND: 0x8c9a5b}
SHAPE_OPACITY = {ARM: 0.40, UAV_BODY: 0.35, ROTOR: 0.40, GROUND: 0.18}
PAIR_COLORS = {"clear": 0x2ca02c, "influence": 0xffcc00, "safety": 0xff0000}
"""The closest pair's colour: d > d_i (clear, green), d_s <= d <= d_i (amber), d < d_s (red);
amber and red set apart from the orange joints and the red EE path."""
ROUND_SIDES = 16  # segments around a sphere, capsule, cylinder or cone
ROUND_RINGS = 4  # latitude steps per hemisphere
PROGRESS_AFTER_S = 2.0
"""Report progress only once the distances have taken this long."""
MARKER_RADIUS = 0.008
"""The closest pair's rod radius over the robot scale (its balls: 1.6 times that); the
marker ignores depth and is drawn last, so that no shape hides or tints it."""


@dataclass(frozen=True)
class CollisionFrames:
    """The collision model evaluated at the animation's frames (world frame, m).

    Attributes:
        model: the rebuilt model; influence_m, safety_m: d_i and d_s of the section.
        joints: the joints that carry shapes (the world, 0, left out).
        joint_pose: (F, J, 4, 4) world placement of each of ``joints`` per frame.
        distance_m: (F,) the smallest distance over every checked pair (inf: no pair).
        pair: (F,) its index into ``model.pairs`` (-1: no pair).
        p_a, p_b: (F, 3) its witness points on the arm link (a) and on the other shape (b).
    """

    model: CollisionModel
    influence_m: float
    safety_m: float
    joints: tuple[int, ...]
    joint_pose: np.ndarray
    distance_m: np.ndarray
    pair: np.ndarray
    p_a: np.ndarray
    p_b: np.ndarray


def collision_model(scenario, robot: RobotModel) -> CollisionModel | None:
    """The run's collision model (the ``collision:`` section on ``robot``, pairs chosen at the
    scenario's initial configuration), or None without a section."""
    if scenario.collision is None:
        return None
    q0 = robot.configuration(scenario.initial_theta(robot))
    return scenario.collision.build(robot, q0).model


def closest_pairs(scenario, model: CollisionModel, Q: np.ndarray,
                  progress: Callable[[str, float], None] | None = None) -> CollisionFrames:
    """The closest pair at each configuration of ``Q`` (F, nq) (the animation's frames): the
    pair :meth:`CollisionModel.min_distance` names (the first of equal minima), from
    :meth:`CollisionModel.distances` over every pair, with its witness points.

    ``progress(phase, fraction)`` is called once this has taken :data:`PROGRESS_AFTER_S`."""
    robot = model.robot
    data = robot.model.createData()
    joints = tuple(sorted({s.joint for s in model.shapes if s.joint != 0}))
    F = Q.shape[0]
    pose = np.empty((F, len(joints), 4, 4))
    dist, pair = np.full(F, math.inf), np.full(F, -1, dtype=int)
    p_a, p_b = np.full((F, 3), np.nan), np.full((F, 3), np.nan)
    t0, reporting = time.perf_counter(), False
    for k, q in enumerate(Q):
        pin.forwardKinematics(robot.model, data, q)
        for i, j in enumerate(joints):
            pose[k, i] = data.oMi[j].homogeneous
        for pd in model.distances(data, math.inf):
            if pd.distance_m < dist[k]:
                dist[k], pair[k], p_a[k], p_b[k] = pd.distance_m, pd.pair, pd.p_a, pd.p_b
        if progress is not None and (reporting or time.perf_counter() - t0 > PROGRESS_AFTER_S):
            reporting = True
            if k % max(1, F // 100) == 0 or k == F - 1:
                progress("collision distances", (k + 1) / F)
    sec = scenario.collision
    return CollisionFrames(model, float(sec.influence_m), float(sec.safety_m), joints, pose,
                           dist, pair, p_a, p_b)


# -- meshes -------------------------------------------------------------------------------------
def _revolve(profile: np.ndarray, sides: int = ROUND_SIDES) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, triangles) of the surface swept by ``profile`` rows (rho, z) about the z
    axis; consecutive rows are joined by quads (a row repeated starts a sharp edge)."""
    ang = 2.0 * math.pi * np.arange(sides) / sides
    c, s = np.cos(ang), np.sin(ang)
    rho, z = profile[:, 0][:, None], profile[:, 1][:, None]
    shape = (profile.shape[0], sides)
    verts = np.stack([rho * c, rho * s, np.broadcast_to(z, shape)], -1).reshape(-1, 3)
    k, j = np.meshgrid(np.arange(profile.shape[0] - 1), np.arange(sides), indexing="ij")
    a0, a1 = k * sides + j, k * sides + (j + 1) % sides
    faces = np.concatenate([np.stack([a0, a1, a0 + sides], -1).reshape(-1, 3),
                            np.stack([a1, a1 + sides, a0 + sides], -1).reshape(-1, 3)])
    return verts, faces


def capsule_mesh(radius: float, half_length: float):
    """A capsule along z (a sphere when ``half_length`` is 0): two hemispheres joined."""
    a = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 2 * ROUND_RINGS + 1)
    lo, hi = a[a <= 0], a[a >= 0]
    rows = [(radius * math.cos(x), -half_length + radius * math.sin(x)) for x in lo]
    rows += [(radius * math.cos(x), half_length + radius * math.sin(x)) for x in hi]
    return _revolve(np.array(rows))


def cylinder_mesh(radius: float, half_length: float, top_radius: float | None = None):
    """A cylinder along z with flat caps (a cone when ``top_radius`` is 0)."""
    r1, L = radius if top_radius is None else top_radius, half_length
    return _revolve(np.array([(0, -L), (radius, -L), (radius, -L), (r1, L), (r1, L), (0, L)],
                             dtype=float))


def hull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The convex hull of ``points`` (P, 3): its vertices and its triangles (indices into
    them), wound outward (drawn flat-shaded, :func:`_lit_mesh`)."""
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, dtype=float)
    hull = ConvexHull(pts)
    tri = hull.simplices.copy()
    n = np.cross(pts[tri[:, 1]] - pts[tri[:, 0]], pts[tri[:, 2]] - pts[tri[:, 0]])
    flip = np.einsum("ij,ij->i", n, pts[tri[:, 0]] - pts[hull.vertices].mean(axis=0)) < 0
    tri[flip] = tri[flip][:, ::-1]
    used = np.unique(tri)
    index = np.full(pts.shape[0], -1, dtype=int)
    index[used] = np.arange(used.size)
    return pts[used], index[tri]


def shape_mesh(geom: coal.CollisionGeometry):
    """(vertices, triangles) of a coal shape in its own frame, or None for a shape
    this drawing does not know (and the ground, drawn by :func:`ground_mesh`)."""
    if isinstance(geom, coal.Capsule):
        return capsule_mesh(float(geom.radius), float(geom.halfLength))
    if isinstance(geom, coal.Sphere):
        return capsule_mesh(float(geom.radius), 0.0)
    if isinstance(geom, coal.Cylinder):
        return cylinder_mesh(float(geom.radius), float(geom.halfLength))
    if isinstance(geom, coal.Cone):
        return cylinder_mesh(float(geom.radius), float(geom.halfLength), 0.0)
    if isinstance(geom, coal.Box):
        h = np.asarray(geom.halfSide, dtype=float)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return hull_mesh(corners * h)
    if isinstance(geom, coal.ConvexBase):
        return hull_mesh(np.asarray(geom.points(), dtype=float))
    return None


def ground_mesh(z_m: float, lo: np.ndarray, hi: np.ndarray):
    """A square patch of the plane z = ``z_m`` over [lo, hi] in x and y (world)."""
    x0, y0, x1, y1 = lo[0], lo[1], hi[0], hi[1]
    verts = np.array([[x0, y0, z_m], [x1, y0, z_m], [x1, y1, z_m], [x0, y1, z_m]])
    return verts, np.array([[0, 1, 2], [0, 2, 3]])


def _lit_mesh(verts: np.ndarray, faces: np.ndarray, color: int, opacity: float,
              flat: bool = False):
    """A meshcat mesh in a semi-transparent material that does not hide what lies behind it
    (no depth write): Lambert with the vertex normals the viewer computes (round shapes), or
    ``flat``, Phong shaded per face (boxes, hulls: their vertices are shared by faces)."""
    import meshcat.geometry as g

    if flat:
        mat = g.MeshPhongMaterial(color=color, opacity=opacity, depthWrite=False,
                                  flatShading=True, shininess=10)
    else:
        mat = g.MeshLambertMaterial(color=color, opacity=opacity, depthWrite=False)
    return g.Mesh(g.TriangularMeshGeometry(verts, faces), mat)


def shape_extent(cf: CollisionFrames) -> list[np.ndarray]:
    """Corners (K, 3) of every shape's bounding sphere over the frames, the ground left out
    (for the views' bounds), m."""
    out = []
    for sh in cf.model.shapes:
        if sh.kind == GROUND:
            continue
        if sh.joint == 0:  # fixed in the world
            c = np.asarray(sh.center_local, dtype=float)[None]
        else:
            T = cf.joint_pose[:, cf.joints.index(sh.joint)]
            c = T[:, :3, :3] @ sh.center_local + T[:, :3, 3]
        out += [c + sh.radius_m, c - sh.radius_m]
    return out


def shape_path(model: CollisionModel, i: int) -> str:
    """meshcat path of shape ``i``: under its joint's animated node, the ground at the top."""
    s = model.shapes[i]
    if s.kind == GROUND:
        return f"/meshcat/collision/shapes/{s.name}"
    return f"/meshcat/collision/shapes/j{s.joint}/{s.name}"


def shape_objects(cf: CollisionFrames, lo: np.ndarray, hi: np.ndarray
                  ) -> tuple[list[tuple[str, object, np.ndarray | None]], list[str]]:
    """((meshcat path, object, placement in its joint frame) of every shape drawn, the names
    of shapes not drawn); the ground patch spans [lo, hi] in x, y."""
    out, undrawn = [], []
    for i, s in enumerate(cf.model.shapes):
        if s.kind == GROUND:
            mesh = ground_mesh(float(s.geometry.d), lo, hi)
            T = np.eye(4)
        else:
            mesh, T = shape_mesh(s.geometry), s.placement.homogeneous
        if mesh is None:
            undrawn.append(s.name)
            continue
        flat = isinstance(s.geometry, (coal.Box, coal.ConvexBase))
        out.append((shape_path(cf.model, i),
                    _lit_mesh(*mesh, SHAPE_COLORS[s.kind], SHAPE_OPACITY[s.kind], flat), T))
    return out, undrawn


def marker_objects(scale_m: float) -> list[tuple[str, object, None]]:
    """The closest pair's rod (unit height along y, placed by the page) and its two balls."""
    import meshcat.geometry as g

    # unlit, drawn last over everything (the page gives it the last render order; as a
    # transparent material of opacity 1 it comes after the semi-transparent shapes)
    mat = g.MeshBasicMaterial(color=PAIR_COLORS["clear"], transparent=True, depthTest=False)
    r = MARKER_RADIUS * scale_m
    return [("/meshcat/collision/closest/rod", g.Mesh(g.Cylinder(1.0, radius=r), mat), None),
            ("/meshcat/collision/closest/a", g.Mesh(g.Sphere(1.6 * r), mat), None),
            ("/meshcat/collision/closest/b", g.Mesh(g.Sphere(1.6 * r), mat), None)]


def joint_tracks(cf: CollisionFrames) -> dict[str, dict[str, list]]:
    """``{"/meshcat/collision/shapes/j<joint>": {"position", "quaternion"}}`` per frame."""
    out = {}
    for i, j in enumerate(cf.joints):
        T = cf.joint_pose[:, i]
        out[f"/meshcat/collision/shapes/j{j}"] = {
            "position": [list(p) for p in T[:, :3, 3]],
            "quaternion": [list(pin.Quaternion(R).coeffs()) for R in T[:, :3, :3]]}
    return out


def _finite_or_none(values: np.ndarray) -> list:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values).reshape(-1)]


def collision_data(cf: CollisionFrames, t: np.ndarray, drawn: list[str], undrawn: list[str]
                   ) -> dict:
    """The page's collision data (JSON): the shapes (name, kind, joint, meshcat path), the
    checked pairs (names, their two shapes' indices) and the excluded ones, d_i and d_s, the
    colours, and per frame (``t`` s) the closest pair's index (-1: none), distance (m, null:
    none) and witness points."""
    m = cf.model
    shapes = [{"name": s.name, "kind": s.kind, "joint": int(s.joint),
               "path": shape_path(m, i), "drawn": s.name not in undrawn}
              for i, s in enumerate(m.shapes)]
    return {"shapes": shapes, "pairs": [p.name for p in m.pairs],
            "pair_shapes": [[p.a, p.b] for p in m.pairs],
            "excluded": [list(e) for e in m.excluded], "undrawn": undrawn, "drawn": drawn,
            "influence_m": cf.influence_m, "safety_m": cf.safety_m,
            "colors": PAIR_COLORS, "t": [float(x) for x in t],
            "pair": [int(k) for k in cf.pair], "distance_m": _finite_or_none(cf.distance_m),
            "p_a": [_finite_or_none(p) for p in cf.p_a],
            "p_b": [_finite_or_none(p) for p in cf.p_b]}


# -- the page's parts (:func:`uamqp.reports.animate.animation_html`) ----------------------------
COLLISION_ELEMENT_ID = "uamqp-collision"
COLLISION_IDS = {"shapes": "uamqp-shapes", "closest": "uamqp-closest",
                 "pair": "uamqp-closest-pair", "mm": "uamqp-closest-mm",
                 "swatch": "uamqp-closest-sw"}
"""DOM ids of a collision run's controls: the shapes toggle and the closest pair's readout
(its pair, distance in mm and colour)."""

PAGE_READOUT = """
<div id="uamqp-closest">closest pair <span class="sw" id="uamqp-closest-sw"></span><span
 id="uamqp-closest-pair">-</span> <span id="uamqp-closest-mm">-</span> mm</div>"""

PAGE_SCRIPT = """// the collision shapes (toggle) and the closest pair at the animator's time
var uamqpCol = JSON.parse(document.getElementById("@DATA_ID@").textContent);
function uamqpNode(p) { return viewer.scene_tree.find(p.split("/").filter(Boolean)).object; }
var uamqpMark = ["rod", "a", "b"].map(function (n) {  // the nodes; their meshes in <object>
  return uamqpNode("/meshcat/collision/closest/" + n); });
var uamqpMarkMesh = ["rod", "a", "b"].map(function (n) {
  var o = uamqpNode("/meshcat/collision/closest/" + n + "/<object>");
  o.renderOrder = 1000;  // after every shape (its material ignores depth): always seen
  return o; });
var uamqpCartoon = @CARTOON@;  // the UAV drawing, hidden while its collision shapes show
function uamqpShapes(on) {
  uamqpNode("/meshcat/collision/shapes").visible = on;
  uamqpCartoon.forEach(function (p) { uamqpNode(p).visible = !on; });
  document.getElementById("uamqp-shapes").className = on ? "on" : "";
  document.body.setAttribute("data-uamqp-shapes", on ? "on" : "off");
  viewer.set_dirty();
}
document.getElementById("uamqp-shapes").onclick = function () {
  uamqpShapes(document.body.getAttribute("data-uamqp-shapes") !== "on");
};
uamqpShapes(uamqpHash.indexOf("shapes=off") < 0);
function uamqpColAt(t) {  // [frame k, weight w of frame k + 1] around t
  var ts = uamqpCol.t, lo = 0, hi = ts.length - 1;
  if (!(t > ts[0])) { return [0, 0]; }
  if (t >= ts[hi]) { return [hi, 0]; }
  while (hi - lo > 1) {
    var mid = (lo + hi) >> 1;
    if (ts[mid] <= t) { lo = mid; } else { hi = mid; }
  }
  return [lo, (t - ts[lo]) / (ts[lo + 1] - ts[lo])];
}
function uamqpColShow(t) {  // between two frames of one pair: interpolated, else the nearest
  var c = uamqpCol, f = uamqpColAt(t), k = f[0], w = f[1];
  var k1 = Math.min(k + 1, c.t.length - 1);
  if (c.pair[k1] !== c.pair[k]) { if (w >= 0.5) { k = k1; } w = 0; }
  var none = c.pair[k] < 0;
  uamqpMark.forEach(function (o) { o.visible = !none; });
  if (none) { uamqpGlow([], 0); }
  document.getElementById("uamqp-closest-pair").textContent = none ? "none" : c.pairs[c.pair[k]];
  if (none) { document.getElementById("uamqp-closest-mm").textContent = "-"; return; }
  function at(v) { return v[k].map(function (x, i) { return x + w * (v[k1][i] - x); }); }
  var a = at(c.p_a), b = at(c.p_b);
  var d = c.distance_m[k] + w * (c.distance_m[k1] - c.distance_m[k]);
  var col = d < c.safety_m ? c.colors.safety : d <= c.influence_m ? c.colors.influence
    : c.colors.clear;
  uamqpMarkMesh.forEach(function (o) { o.material.color.setHex(col); });
  uamqpGlow(c.pair_shapes[c.pair[k]], col);
  uamqpMark[1].position.set(a[0], a[1], a[2]);
  uamqpMark[2].position.set(b[0], b[1], b[2]);
  var rod = uamqpMark[0], dir = rod.position.clone().set(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
  var len = dir.length();
  rod.visible = len > 1e-9;
  if (len > 1e-9) {
    rod.position.set(0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]));
    rod.quaternion.setFromUnitVectors(dir.clone().set(0, 1, 0), dir.divideScalar(len));
    rod.scale.set(1, len, 1);
  }
  document.getElementById("uamqp-closest-mm").textContent = (1000 * d).toFixed(1);
  document.getElementById("uamqp-closest-sw").style.background =
    "#" + ("00000" + col.toString(16)).slice(-6);
}
var uamqpGlowing = [];  // the closest pair's two shapes glow in its colour (not the ground)
function uamqpGlow(shapes, col) {
  uamqpGlowing.forEach(function (o) { o.material.emissive.setHex(0); });
  uamqpGlowing = (shapes || []).filter(function (i) {
    return uamqpCol.shapes[i].drawn && uamqpCol.shapes[i].kind !== "ground"; })
    .map(function (i) { return uamqpNode(uamqpCol.shapes[i].path + "/<object>"); });
  uamqpGlowing.forEach(function (o) {
    o.material.emissive.setHex(col);
    o.material.emissiveIntensity = 0.6;
  });
}
var uamqpColTime = null;
(function colClock() {
  var t = uamqpAnim.time;
  if (t !== uamqpColTime) { uamqpColTime = t; uamqpColShow(t); viewer.set_dirty(); }
  requestAnimationFrame(colClock);
})();
"""
