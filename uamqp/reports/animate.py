"""A self-contained 3-D animation of one results folder (issue 9, item 6).

``animate_results(results_dir, out, fps)`` reads ``scenario.yaml`` and ``trajectory.csv`` as
written by ``uamqp run``, rebuilds the robot, places it at every animation frame with
Pinocchio's forward kinematics and writes one HTML file that plays the UAV and the arm with
the desired and simulated EE paths. The file needs no network: meshcat's three.js viewer
bundle (``meshcat/viewer/dist/main.min.js``) is inlined, and the scene is a list of meshcat
commands (``meshcat.commands`` objects lowered and msgpack-encoded, as meshcat's own static
export does), base64 in a JSON ``<script>`` block and replayed synchronously into the viewer.
No meshcat server is started.

Geometry (the robots have no meshes): a flat hub with four rotor discs at the UAV CoG frame
``uav_cog`` (B), a sphere per arm joint at its joint frame origin, a cylinder per link from
its parent joint (or B) to the joint and from the last joint to the EE, spheres for the
actual and desired EE, the paths as tubes (the simulated EE path red, the desired one a wider
translucent white sleeve, so that the red shows through where the two coincide; the UAV CoG
path black), a 0.1 m floor grid under the lowest point and the world axes.

Two views (:func:`camera_views`), switched by the page's "fit UAV" / "fit EE" buttons (or
``#fit-ee`` in the address): "fit UAV" frames everything drawn (UAV, arm, paths), "fit EE"
the EE paths alone. A WebGL line is one pixel wide at any distance, so each view has its own
set of tubes, about :data:`TUBE_FRACTION` of the view's radius thick (a few pixels), and its
own size of the EE spheres: a path a few cm long beside a 0.5 m UAV stays visible, and in the
EE view its cm-scale shape fills the window. The camera looks from the -y side, right and
above, so the x-z plane of planar runs faces it. Under the legend, play/pause, a time slider
and the simulated time drive meshcat's animator directly (its own "Open Controls ->
Animations" menu stays available).

Base pose from the CSV: planar results give (x, z, phi) of B; spatial results give B's
position (x, y, z) and the root frame's quaternion (qx, qy, qz, qw). The root frame is
placed so that the frame ``uav_cog`` lands on B: oM_root = oM_B * (rootM_B)^-1. The FK EE is
checked against the CSV's ``ee_*`` columns, so a scenario.yaml that does not describe the
robot of the run is an error, not a wrong picture.

Collisions (issue 18, item 5; :mod:`uamqp.reports.animate_collision`): when scenario.yaml has a
``collision:`` section, the run's collision model is rebuilt from it and evaluated at every
animation frame; the page then draws its shapes (semi-transparent, each under the animated
node of its joint; the stylised UAV gives way to the UAV's own body and rotor shapes while
they show), a "shapes" toggle (``#shapes=off`` in the address starts with them hidden), the
closest pair per frame as a rod between its witness points coloured by distance (d_i, d_s of
the section) and its names and distance (mm) under the controls. Its data (shapes, pairs,
per-frame pair, distance and witness points) is the JSON block ``uamqp-collision``
(:func:`collision_data_of`). A page without the section is the one written before.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from uamqp.errors import ModelError, ParameterError, UamqpError
from uamqp.reports import animate_collision as ac
from uamqp.reports.animate_collision import CollisionFrames
from uamqp.robot.model import RobotModel
from uamqp.scenarios import load_scenario

# meshcat (and umsgpack, which it brings) is the optional extra uamqp-ik[viz]: imported inside
# the functions that draw, so that this module and `uamqp animate --help` work without it.

EE_CHECK_TOL_M = 1e-6  # FK EE vs the CSV's ee columns (written with 10 significant digits)
MAX_PATH_POINTS = 2000  # polyline vertices per path (file size)
MAX_FPS = 240.0
MAX_FRAMES = 20_000
"""Most animation frames (a 600 s run at 30 fps is 18 000); the page grows with them."""
_EY = np.array([0.0, 1.0, 0.0])  # three.js cylinders lie along their local y axis
AXIS_PHI = np.array([0.0, -1.0, 0.0])  # the planar pitch axis (docs/conventions.md)
TUBE_FRACTION = 0.01
"""Radius of a path tube over the radius framed by its view: ~3 px in an 800 px window."""
SLEEVE_OPACITY = 0.45
"""Opacity of the desired path's white sleeve: the red simulated path inside it shows pink."""
TUBE_POINTS = 300  # polyline vertices per tube (file size: 8 vertices per point)
TUBE_SIDES = 8
VIEWS = ("fit_uav", "fit_ee", "inset")
"""The camera views: everything drawn, the EE paths, and the EE paths again in the magnified
inset of the "fit UAV" view (a third of the window: tubes :data:`INSET_THICKER` times
thicker)."""
INSET_THICKER = 2.5
COLORS = {"hub": 0x3a3f4b, "rotor": 0x7fa7d9, "joint": 0xf2a541, "link": 0xb8c0cc,
          "ee": 0xd62728, "ee_des": 0xffffff, "path_des": 0xffffff, "path_ee": 0xd62728,
          "path_uav": 0x111111}


class ResultsFolderError(UamqpError):
    """A folder is not a usable results folder: missing, no scenario.yaml or trajectory.csv,
    unreadable or malformed CSV, or a scenario that does not reproduce the CSV.

    Attributes:
        path: the folder or file concerned; detail: what is wrong and what is expected.
    """

    def __init__(self, path: Path | str, detail: str) -> None:
        self.path = str(path)
        self.detail = detail
        super().__init__(f"{self.path}: {detail}")


@dataclass(frozen=True)
class RunFrames:
    """A run sampled for the animation (world frame, z up, SI units).

    Attributes:
        t: (F,) simulated time of each animation frame, s.
        uav: (F, 4, 4) world placement of the UAV CoG frame ``uav_cog``.
        joints: (F, n, 3) arm joint origins; ee, ee_des: (F, 3) FK and desired EE, m.
        parents: (n,) index of each joint's parent joint, -1 for the UAV (B).
        ee_parent: index of the joint carrying the EE frame.
        path_ee, path_des, path_uav: (P, 3) full-rate polylines (subsampled to <= 2000).
        name, method, robot: labels; ee_check_m: max |FK EE - CSV EE| over all rows, m.
        q: (F, nq) the Pinocchio configuration of each frame.
        collision: the collision shapes and closest pair per frame (a run whose scenario
            has a ``collision:`` section, :mod:`uamqp.reports.animate_collision`), else None.
    """

    t: np.ndarray
    uav: np.ndarray
    joints: np.ndarray
    ee: np.ndarray
    ee_des: np.ndarray
    parents: tuple[int, ...]
    ee_parent: int
    path_ee: np.ndarray
    path_des: np.ndarray
    path_uav: np.ndarray
    name: str
    method: str
    robot: str
    ee_check_m: float
    q: np.ndarray
    collision: CollisionFrames | None = None

    @property
    def n_frames(self) -> int:
        return int(self.t.size)


# -- reading the folder -----------------------------------------------------------------------
def read_table(path: Path) -> dict[str, np.ndarray]:
    """trajectory.csv as ``{column: (N,) float array}``.

    Raises:
        ResultsFolderError(path): missing, empty, ragged or non-numeric file.
    """
    if not path.is_file():
        raise ResultsFolderError(path, "no such file (a results folder written by `uamqp run` "
                                 "holds scenario.yaml and trajectory.csv)")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise ResultsFolderError(path, f"cannot read the CSV: {e}") from e
    if len(rows) < 2:
        raise ResultsFolderError(path, "expected a header row and at least one data row")
    head = [h.strip() for h in rows[0]]
    data = np.empty((len(rows) - 1, len(head)))
    for k, r in enumerate(rows[1:]):
        if len(r) != len(head):
            cut = " (the file is cut short)" if k == len(rows) - 2 else ""
            raise ResultsFolderError(path, f"row {k + 2} has {len(r)} values, the header "
                                     f"{len(head)} columns{cut}")
        try:
            data[k] = [float(v) for v in r]
        except ValueError as e:
            raise ResultsFolderError(path, f"row {k + 2}: non-numeric value ({e})") from e
    return {h: data[:, i] for i, h in enumerate(head)}


def check_time(t: np.ndarray, path: Path) -> None:
    """The time column: finite, increasing, and short enough to animate.

    Raises:
        ResultsFolderError(path): a non-finite time, time that runs backwards or stands
            still (names the CSV row), or a run longer than ``MAX_DURATION_S``.
    """
    from uamqp.scenarios.values import MAX_DURATION_S

    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ResultsFolderError(path, f"row {bad[0] + 2}: t = {t[bad[0]]} is not a finite "
                                 f"time ({bad.size} such rows)")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        k = back[0] + 1
        raise ResultsFolderError(path, f"row {k + 2}: t = {t[k]:.6g} s does not come after "
                                 f"the row before (t = {t[k - 1]:.6g} s): time must increase "
                                 f"({back.size} such rows)")
    if t[-1] - t[0] > MAX_DURATION_S:
        k = int(np.argmax(t - t[0] > MAX_DURATION_S))
        raise ResultsFolderError(path, f"row {k + 2}: t = {t[k]:.6g} s makes the run "
                                 f"{t[-1] - t[0]:.6g} s long; runs last at most "
                                 f"{MAX_DURATION_S:g} s")


def _need(table: dict[str, np.ndarray], cols: list[str], path: Path) -> np.ndarray:
    missing = [c for c in cols if c not in table]
    if missing:
        raise ResultsFolderError(path, f"missing columns {', '.join(missing)} (planar results "
                                 "have x, z, phi; spatial results x, y, z, qx, qy, qz, qw)")
    return np.column_stack([table[c] for c in cols])


def load_results(results_dir: Path | str):
    """(scenario, robot, table) of a results folder.

    Raises:
        ResultsFolderError: not a folder, scenario.yaml or trajectory.csv missing, or the
            robot of scenario.yaml cannot be built (ScenarioError propagates as it is).
    """
    d = Path(results_dir)
    if not d.is_dir():
        raise ResultsFolderError(d, "not a folder (expected a results folder written by "
                                 "`uamqp run`, with scenario.yaml and trajectory.csv)")
    sc_path = d / "scenario.yaml"
    if not sc_path.is_file():
        raise ResultsFolderError(sc_path, "no such file (a results folder holds the resolved "
                                 "scenario.yaml beside trajectory.csv)")
    table = read_table(d / "trajectory.csv")
    scenario = load_scenario(sc_path)  # any method name: the animation needs only the model
    try:
        robot = scenario.build_robot()
    except (ModelError, ParameterError) as e:
        raise ResultsFolderError(sc_path, f"cannot rebuild the robot: {e}") from e
    return scenario, robot, table


# -- kinematics ---------------------------------------------------------------------------------
def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Row indices nearest to t_0 + k / fps (k = 0, 1, ...) with the last row always included,
    without repeats.

    Raises:
        ParameterError(fps): not a finite number in (0, 240].
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise ParameterError("fps", fps, f"a number in (0, {MAX_FPS:g}] (frames per second of "
                             "simulated time)")
    span = float(t[-1] - t[0])
    if not (math.isfinite(span) and span >= 0):
        raise ParameterError("t", [float(t[0]), float(t[-1])], "an increasing, finite time")
    n_frames = int(math.floor(span * fps + 1e-9)) + 1
    if n_frames > MAX_FRAMES:
        top = MAX_FRAMES / max(span, 1e-300)
        raise ParameterError("fps", fps, f"at most {MAX_FRAMES} frames: {n_frames} frames over "
                             f"{span:.6g} s; lower --fps to <= {top:.3g}")
    targets = t[0] + np.arange(n_frames) / fps
    idx = np.clip(np.searchsorted(t, targets), 0, t.size - 1)
    left = np.clip(idx - 1, 0, t.size - 1)
    idx = np.where(np.abs(t[left] - targets) <= np.abs(t[idx] - targets), left, idx)
    return np.unique(np.append(idx, t.size - 1))


def _planar_pose(table: dict[str, np.ndarray], path: Path) -> np.ndarray:
    """(N, 3) (x, z, phi) of B for a planar-base robot: the planar columns, or (spatial-core
    results of a planar base) x, z and phi = log3(R) . (0, -1, 0) from the quaternion."""
    if "phi" in table or "qw" not in table:
        return _need(table, ["x", "z", "phi"], path)
    xz = _need(table, ["x", "z"], path)
    quat = _need(table, ["qx", "qy", "qz", "qw"], path)
    phi = [float(pin.log3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()) @ AXIS_PHI)
           for x, y, z, w in quat]
    return np.column_stack([xz, phi])


def base_configurations(robot: RobotModel, table: dict[str, np.ndarray], path: Path
                        ) -> np.ndarray:
    """(N, nq) Pinocchio configurations of every CSV row (base and arm columns).

    The base columns describe B (the frame ``uav_cog``); the root joint is placed so that
    ``uav_cog`` lands there: oM_root = oM_B * (rootM_B)^-1."""
    theta = _need(table, [f"q{i}" for i in range(1, robot.n + 1)], path)
    rootMB = robot.model.frames[robot.uav_frame].placement
    if robot.model.frames[robot.uav_frame].parentJoint != robot.uav_joint:
        raise ModelError("model.uav_frame", "uav_cog must be attached to the UAV joint")
    Q = np.empty((theta.shape[0], robot.nq))
    if robot.base == "planar":
        off = rootMB.translation
        for k, (x, z, phi) in enumerate(_planar_pose(table, path)):
            R = pin.AngleAxis(phi, AXIS_PHI).matrix()  # phi about (0, -1, 0), conventions.md
            p = np.array([x, 0.0, z]) - R @ off
            Q[k] = robot.configuration(theta[k], np.array([p[0], p[2], phi]))
        return Q
    pose = _need(table, ["x", "y", "z", "qx", "qy", "qz", "qw"], path)
    inv = rootMB.inverse()
    for k, row in enumerate(pose):
        oMB = pin.XYZQUATToSE3(np.concatenate([row[:3], row[3:] / np.linalg.norm(row[3:])]))
        Q[k] = robot.configuration(theta[k], pin.SE3ToXYZQUAT(oMB * inv))
    return Q


def _parents(robot: RobotModel) -> tuple[tuple[int, ...], int]:
    """Parent index of each arm joint (-1 = the UAV) and the joint carrying the EE."""
    pos = {j.joint_id: i for i, j in enumerate(robot.arm)}
    par = tuple(pos.get(robot.model.parents[j.joint_id], -1) for j in robot.arm)
    ee = pos.get(robot.model.frames[robot.ee_frame].parentJoint, -1)
    return par, ee


def _polyline(p: np.ndarray) -> np.ndarray:
    step = max(1, math.ceil(p.shape[0] / MAX_PATH_POINTS))
    idx = np.unique(np.append(np.arange(0, p.shape[0], step), p.shape[0] - 1))
    return p[idx]


def _xyz(table: dict[str, np.ndarray], stem: str, path: Path) -> np.ndarray:
    """(N, 3) from ``stem_x, stem_y, stem_z`` (planar results: no y, y = 0)."""
    if f"{stem}_y" in table:
        return _need(table, [f"{stem}_x", f"{stem}_y", f"{stem}_z"], path)
    xz = _need(table, [f"{stem}_x", f"{stem}_z"], path)
    return np.column_stack([xz[:, 0], np.zeros(xz.shape[0]), xz[:, 1]])


def sample_run(scenario, robot: RobotModel, table: dict[str, np.ndarray], fps: float,
               path: Path) -> RunFrames:
    """Sample the run at ``fps`` frames per second of simulated time; FK per frame (joint
    origins data.oMi, frames data.oMf) on one Pinocchio Data.

    Raises:
        ResultsFolderError(path): no finite rows, or the FK EE differs from the CSV's EE by
            more than 1e-6 m (scenario.yaml does not describe the run's robot)."""
    t = _need(table, ["t"], path)[:, 0]
    check_time(t, path)
    ee_csv, des = _xyz(table, "ee", path), _xyz(table, "ee_des", path)
    Q = base_configurations(robot, table, path)
    ok = np.isfinite(Q).all(axis=1) & np.isfinite(ee_csv).all(axis=1)
    if not ok.any():
        cols = [c for c, v in table.items() if not np.isfinite(v).any()]
        raise ResultsFolderError(path, f"none of the {t.size} rows (rows 2-{t.size + 1}) has "
                                 "a finite configuration and EE"
                                 + (f"; columns all NaN or inf: {', '.join(cols[:8])}"
                                    + (", ..." if len(cols) > 8 else "") if cols else ""))
    t, Q, ee_csv, des = t[ok], Q[ok], ee_csv[ok], des[ok]
    model, data = robot.model, robot.model.createData()
    ee_all, uav_all = np.empty((t.size, 3)), np.empty((t.size, 4, 4))
    joints_all = np.empty((t.size, robot.n, 3))
    for k, q in enumerate(Q):
        pin.framesForwardKinematics(model, data, q)
        ee_all[k] = data.oMf[robot.ee_frame].translation
        uav_all[k] = data.oMf[robot.uav_frame].homogeneous
        for i, j in enumerate(robot.arm):
            joints_all[k, i] = data.oMi[j.joint_id].translation
    check = float(np.max(np.linalg.norm(ee_all - ee_csv, axis=1)))
    if not check <= EE_CHECK_TOL_M:
        raise ResultsFolderError(path, f"the robot of scenario.yaml puts the EE up to {check:.3g}"
                                 f" m away from the CSV's ee columns (allowed {EE_CHECK_TOL_M:g}"
                                 " m): the folder's files do not belong to one run")
    idx = frame_indices(t, fps)
    par, ee_par = _parents(robot)
    des_ok = np.isfinite(des).all(axis=1)
    return RunFrames(
        t=t[idx] - t[0], uav=uav_all[idx], joints=joints_all[idx], ee=ee_all[idx],
        ee_des=np.where(des_ok[idx, None], des[idx], ee_all[idx]), parents=par, ee_parent=ee_par,
        path_ee=_polyline(ee_all), path_des=_polyline(des[des_ok]) if des_ok.any() else
        _polyline(ee_all), path_uav=_polyline(uav_all[:, :3, 3]), name=scenario.name,
        method=scenario.method.name, robot=robot.name, ee_check_m=check, q=Q[idx])


# -- the scene ----------------------------------------------------------------------------------
def _segments(fr: RunFrames) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, start (F, 3), end (F, 3)) of every drawn link; zero-length links are left out."""
    B = fr.uav[:, :3, 3]

    def at(i: int) -> np.ndarray:
        return B if i < 0 else fr.joints[:, i]

    segs = [(f"link_{i + 1}", at(p), fr.joints[:, i]) for i, p in enumerate(fr.parents)]
    segs.append(("link_ee", at(fr.ee_parent), fr.ee))
    return [s for s in segs if np.max(np.linalg.norm(s[2] - s[1], axis=1)) > 1e-6]


def robot_scale_m(fr: RunFrames) -> float:
    """Drawing scale: the largest distance from B to a joint or the EE over the run, m
    (at least 0.1 m)."""
    B = fr.uav[:, None, :3, 3]
    pts = np.concatenate([fr.joints, fr.ee[:, None]], axis=1)
    return max(0.1, float(np.max(np.linalg.norm(pts - B, axis=2))))


def _link_pose(a: np.ndarray, b: np.ndarray) -> tuple[list[float], list[float], list[float]]:
    """Position (midpoint), quaternion (x, y, z, w) turning the cylinder's y axis onto b - a,
    and scale (1, |b - a|, 1) of a unit-height cylinder from a to b."""
    d = b - a
    length = float(np.linalg.norm(d))
    quat = (pin.Quaternion.FromTwoVectors(_EY, d / length) if length > 1e-12
            else pin.Quaternion.Identity())
    return list(0.5 * (a + b)), list(quat.coeffs()), [1.0, max(length, 1e-9), 1.0]


def _uav_parts(s: float) -> list[tuple[str, object, np.ndarray]]:
    """(name, meshcat object, 4x4 placement in the uav_cog frame) of the UAV drawing: a flat hub,
    two crossed bars and four rotor discs, span ~1.1 s."""
    import meshcat.geometry as g
    import meshcat.transformations as tf

    hub = g.MeshLambertMaterial(color=COLORS["hub"])
    rot = g.MeshLambertMaterial(color=COLORS["rotor"], opacity=0.45)
    r = 0.38 * s
    parts = [("hub", g.Mesh(g.Box([0.3 * s, 0.3 * s, 0.06 * s]), hub), np.eye(4))]
    for k, ang in enumerate((math.pi / 4, -math.pi / 4)):
        parts.append((f"bar_{k + 1}", g.Mesh(g.Box([2 * r, 0.04 * s, 0.02 * s]), hub),
                      tf.rotation_matrix(ang, [0, 0, 1])))
    for k in range(4):
        ang = math.pi / 4 + k * math.pi / 2
        T = tf.translation_matrix([r * math.cos(ang), r * math.sin(ang), 0.03 * s])
        disc = g.Mesh(g.Cylinder(0.01 * s, radius=0.17 * s), rot)
        parts.append((f"rotor_{k + 1}", disc, T @ tf.rotation_matrix(math.pi / 2, [1, 0, 0])))
    return parts


def tube_mesh(points: np.ndarray, radius: float, sides: int = TUBE_SIDES
              ) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (P * sides, 3), triangles (2 * sides * (P - 1), 3)) of a tube of ``radius``
    around the polyline ``points`` (P, 3) (consecutive repeated points dropped; at most
    :data:`TUBE_POINTS` points kept). Each ring lies in the plane normal to the local tangent;
    its first axis is carried along the path by projection (no twist for smooth paths). A
    path of a single point gives a ring-less tube of one degenerate ring (no triangles)."""
    p = np.asarray(points, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])
    p = p[keep]
    step = max(1, math.ceil(p.shape[0] / TUBE_POINTS))
    p = p[np.unique(np.append(np.arange(0, p.shape[0], step), p.shape[0] - 1))]
    n_pts = p.shape[0]
    if n_pts < 2:
        return np.repeat(p, sides, axis=0), np.zeros((0, 3), dtype=np.uint32)
    tang = np.gradient(p, axis=0)
    tang /= np.maximum(np.linalg.norm(tang, axis=1, keepdims=True), 1e-300)
    ref = np.eye(3)[int(np.argmin(np.abs(tang[0])))]
    n = np.empty_like(p)
    n[0] = np.cross(tang[0], ref)
    n[0] /= np.linalg.norm(n[0])
    for k in range(1, n_pts):
        v = n[k - 1] - (n[k - 1] @ tang[k]) * tang[k]
        norm = np.linalg.norm(v)
        n[k] = v / norm if norm > 1e-9 else n[k - 1]
    b = np.cross(tang, n)
    ang = 2.0 * math.pi * np.arange(sides) / sides
    ring = np.cos(ang)[None, :, None] * n[:, None, :] + np.sin(ang)[None, :, None] * b[:, None]
    verts = (p[:, None, :] + radius * ring).reshape(-1, 3)
    k, j = np.meshgrid(np.arange(n_pts - 1), np.arange(sides), indexing="ij")
    a0, a1 = k * sides + j, k * sides + (j + 1) % sides
    b0, b1 = a0 + sides, a1 + sides
    faces = np.concatenate([np.stack([a0, b0, a1], -1).reshape(-1, 3),
                            np.stack([a1, b0, b1], -1).reshape(-1, 3)])
    return verts, faces.astype(np.uint32)


def _tube(points: np.ndarray, radius: float, color: int, opacity: float = 1.0,
          outside_only: bool = False):
    """An unlit (flat colour) tube mesh (path tubes carry no normals); ``outside_only`` draws
    the outer faces alone (three.js FrontSide: a translucent sleeve over one layer)."""
    import meshcat.geometry as g

    verts, faces = tube_mesh(points, radius)
    return g.Mesh(g.TriangularMeshGeometry(verts, faces),
                  g.MeshBasicMaterial(color=color, opacity=opacity,
                                      side=0 if outside_only else 2))


def scene_objects(fr: RunFrames) -> list[tuple[str, object, np.ndarray | None]]:
    """(meshcat path, object, fixed placement or None) of every drawn object: the UAV parts,
    the arm (``/meshcat/arm/joint_<i>/ball``, ``/meshcat/arm/<link>/rod``), the EE spheres
    (``/meshcat/ee/ball``, ``/meshcat/ee_des/ball``) - each under its animated node, so that a
    view can scale it (:func:`camera_views`) - and, per view of :data:`VIEWS`, the three path
    tubes ``/meshcat/paths/<view>/{desired_ee, actual_ee, uav_cog}``."""
    import meshcat.geometry as g

    s = robot_scale_m(fr)
    out: list[tuple[str, object, np.ndarray | None]] = [
        (f"/meshcat/uav/{n}", o, T) for n, o, T in _uav_parts(s)]
    joint_mat = g.MeshLambertMaterial(color=COLORS["joint"])
    link_mat = g.MeshLambertMaterial(color=COLORS["link"])
    for i in range(fr.joints.shape[1]):
        out.append((f"/meshcat/arm/joint_{i + 1}/ball", g.Mesh(g.Sphere(JOINT_BALL * s),
                                                                joint_mat), None))
    for name, _, _ in _segments(fr):
        out.append((f"/meshcat/arm/{name}/rod", g.Mesh(g.Cylinder(1.0, radius=LINK_RADIUS * s),
                                                       link_mat), None))
    ee_r = EE_BALL_TUBES * float(camera_views(fr)["fit_uav"]["tube_radius_m"])
    out.append(("/meshcat/ee/ball", g.Mesh(g.Sphere(ee_r), g.MeshLambertMaterial(
        color=COLORS["ee"])), None))
    out.append(("/meshcat/ee_des/ball", g.Mesh(g.Sphere(0.7 * ee_r),
                                               g.MeshLambertMaterial(color=COLORS["ee_des"],
                                                                     opacity=0.7)), None))
    for view, v in camera_views(fr).items():
        r = v["tube_radius_m"]
        out += [(f"/meshcat/paths/{view}/desired_ee",
                 _tube(fr.path_des, 2.0 * r, COLORS["path_des"], opacity=SLEEVE_OPACITY,
                       outside_only=True), None),
                (f"/meshcat/paths/{view}/actual_ee", _tube(fr.path_ee, r, COLORS["path_ee"]),
                 None),
                (f"/meshcat/paths/{view}/uav_cog", _tube(fr.path_uav, r, COLORS["path_uav"]),
                 None)]
    if fr.collision is not None:
        lo, hi = _ground_extent(fr)
        out += ac.shape_objects(fr.collision, lo, hi)[0] + ac.marker_objects(s)
    return out


def animation_tracks(fr: RunFrames) -> dict[str, dict[str, list]]:
    """``{meshcat path: {"position" | "quaternion" | "scale": values per frame}}`` for every
    moving object (one value per animation frame)."""
    F = fr.n_frames
    tracks: dict[str, dict[str, list]] = {"/meshcat/uav": {"position": [], "quaternion": []}}
    for k in range(F):
        T = fr.uav[k]
        tracks["/meshcat/uav"]["position"].append(list(T[:3, 3]))
        tracks["/meshcat/uav"]["quaternion"].append(list(pin.Quaternion(T[:3, :3]).coeffs()))
    for i in range(fr.joints.shape[1]):
        tracks[f"/meshcat/arm/joint_{i + 1}"] = {"position": [list(p) for p in fr.joints[:, i]]}
    for name, a, b in _segments(fr):
        poses = [_link_pose(a[k], b[k]) for k in range(F)]
        tracks[f"/meshcat/arm/{name}"] = {"position": [p[0] for p in poses],
                                          "quaternion": [p[1] for p in poses],
                                          "scale": [p[2] for p in poses]}
    tracks["/meshcat/ee"] = {"position": [list(p) for p in fr.ee]}
    tracks["/meshcat/ee_des"] = {"position": [list(p) for p in fr.ee_des]}
    if fr.collision is not None:
        tracks.update(ac.joint_tracks(fr.collision))
    return tracks


def _animation(fr: RunFrames, fps: float):
    """meshcat Animation: keys at frame numbers t * fps of one clip at ``fps`` (three.js
    divides by the clip's fps), so it plays in simulated time."""
    from meshcat.animation import Animation, AnimationClip, AnimationTrack
    from meshcat.path import Path as McPath

    keys = [float(v) for v in fr.t * fps]
    jstype = {"position": "vector3", "quaternion": "quaternion", "scale": "vector3"}
    anim = Animation(default_framerate=fps)
    for path, props in animation_tracks(fr).items():
        clip = AnimationClip(fps=fps)
        for prop, values in props.items():
            clip.tracks[prop] = AnimationTrack(prop, jstype[prop], list(keys),
                                               [[float(x) for x in v] for v in values])
        anim.clips[McPath(tuple(p for p in path.split("/") if p))] = clip
    return anim


def _bounds(fr: RunFrames) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners (3,) of everything drawn over the run, m."""
    s = robot_scale_m(fr)
    B = fr.uav[:, :3, 3]
    rotors = np.array([0.55 * s, 0.55 * s, 0.05 * s])  # the UAV drawing's half extents
    pts = [fr.path_ee, fr.path_des, fr.path_uav, fr.joints.reshape(-1, 3), B + rotors,
           B - rotors]
    if fr.collision is not None:
        pts += ac.shape_extent(fr.collision)
    pts = np.concatenate(pts)
    return pts.min(axis=0), pts.max(axis=0)


def _ground_z(fr: RunFrames) -> float | None:
    """Height of the collision model's ground plane, m (None: no ground)."""
    if fr.collision is None:
        return None
    zs = [float(sh.geometry.d) for sh in fr.collision.model.shapes if sh.kind == ac.GROUND]
    return zs[0] if zs else None


def _ground_extent(fr: RunFrames) -> tuple[np.ndarray, np.ndarray]:
    """Corners (x, y) of the ground patch: the run's footprint with half its span around."""
    lo, hi = _bounds(fr)
    margin = 0.5 * float(np.max(hi[:2] - lo[:2])) + 0.1
    return lo - margin, hi + margin


def _ee_bounds(fr: RunFrames) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners (3,) of the simulated and desired EE paths, m."""
    pts = np.concatenate([fr.path_ee, fr.path_des])
    return pts.min(axis=0), pts.max(axis=0)


def floor_grid(fr: RunFrames):
    """Grid of 0.1 m cells (0.5 m beyond 4 m) on a floor 0.2 s under the lowest point drawn
    (on the collision model's ground plane when it has one, above or at most a robot scale
    below that), covering the run's footprint with a margin: a scale reference."""
    import meshcat.geometry as g

    lo, hi = _bounds(fr)
    span = float(np.max(hi[:2] - lo[:2]))
    cell = 0.1 if span < 4.0 else 0.5
    margin = 0.5 * span + 2 * cell
    x0, x1 = (math.floor((lo[0] - margin) / cell) * cell, math.ceil((hi[0] + margin) / cell) * cell)
    y0, y1 = (math.floor((lo[1] - margin) / cell) * cell, math.ceil((hi[1] + margin) / cell) * cell)
    z = lo[2] - 0.2 * robot_scale_m(fr)  # a little below, so that nothing stands on it
    zg = _ground_z(fr)
    if zg is not None and zg >= z - robot_scale_m(fr):  # on the collision model's ground
        z = zg  # plane, unless it lies far below
    segs = [[(x, y0, z), (x, y1, z)] for x in np.arange(x0, x1 + 0.5 * cell, cell)]
    segs += [[(x0, y, z), (x1, y, z)] for y in np.arange(y0, y1 + 0.5 * cell, cell)]
    verts = np.asarray(segs, dtype=np.float32).reshape(-1, 3)
    return g.LineSegments(g.PointsGeometry(np.ascontiguousarray(verts.T)),
                          g.LineBasicMaterial(color=0x9aa3ad)), z


EE_BALL_TUBES = 2.5
"""EE sphere radius in path tube radii (every view): it marks the EE without hiding a path
of a few cm."""
JOINT_BALL = 0.035
LINK_RADIUS = 0.016
"""Joint sphere and link radius over the robot scale in the "fit UAV" view."""
MIN_EE_VIEW_M = 0.01
"""Smallest radius the "fit EE" view frames (an EE that hardly moves), m."""


def _view(lo: np.ndarray, hi: np.ndarray, min_radius_m: float,
          direction: tuple[float, float, float]) -> dict[str, object]:
    """Camera ``position`` and orbit ``target`` in three.js coordinates (y up: (x, z, -y) of
    the z-up world) aimed at the centre of the box [lo, hi] from ``direction`` (z-up world),
    at a distance that fits its bounding sphere in the viewer's 75 deg vertical
    field of view; ``radius_m`` the sphere's radius, ``tube_radius_m`` the path tubes' radius
    in this view."""
    c, radius = 0.5 * (lo + hi), max(0.5 * float(np.linalg.norm(hi - lo)), min_radius_m)
    unit = np.asarray(direction) / np.linalg.norm(direction)
    eye = c + unit * radius / math.sin(math.radians(75.0) / 2) * 0.85

    def three(p: np.ndarray) -> list[float]:
        return [float(p[0]), float(p[2]), float(-p[1])]

    return {"position": three(eye), "target": three(c), "radius_m": radius,
            "tube_radius_m": TUBE_FRACTION * radius}


def camera_views(fr: RunFrames) -> dict[str, dict[str, object]]:
    """The views of :data:`VIEWS`: "fit_uav" frames everything drawn (:func:`_bounds`) from
    the -y side, right and above; "fit_ee" the EE paths (at least :data:`MIN_EE_VIEW_M` in
    radius) from slightly below, so that the arm above the EE does not hide them; "inset" is
    "fit_ee" with thicker tubes. Each also gives
    ``scale``, ``{meshcat path: [sx, sy, sz]}`` of the EE spheres, joint spheres and link rods
    (1 in "fit_uav"; in "fit_ee" the EE spheres :data:`EE_BALL_TUBES` tube radii as in every
    view, the arm's spheres and rods about three, so that they do not hide a cm-scale
    path)."""
    s = robot_scale_m(fr)
    uav = _view(*_bounds(fr), 0.15, (0.5, -1.0, 0.8))
    ee = _view(*_ee_bounds(fr), MIN_EE_VIEW_M, (0.5, -1.0, -0.35))
    inset = dict(ee, tube_radius_m=INSET_THICKER * float(ee["tube_radius_m"]))
    views = []
    for view in (uav, ee, inset):
        r = float(view["tube_radius_m"])
        views.append((view, r / float(uav["tube_radius_m"]),
                      1.0 if view is uav else min(1.0, 3.0 * r / (LINK_RADIUS * s))))
    for view, ke, ka in views:
        view["scale"] = {"/meshcat/ee/ball": [ke] * 3, "/meshcat/ee_des/ball": [ke] * 3}
        view["scale"].update({f"/meshcat/arm/joint_{i + 1}/ball": [ka] * 3
                              for i in range(fr.joints.shape[1])})
        view["scale"].update({f"/meshcat/arm/{n}/rod": [ka, 1.0, ka] for n, _, _ in
                              _segments(fr)})
        if fr.collision is not None:  # the closest pair's marker as the arm's spheres (the
            # page places and stretches its nodes: the scale goes on their meshes)
            mark = "/meshcat/collision/closest"
            view["scale"].update({f"{mark}/rod/<object>": [ka, 1.0, ka],
                                  f"{mark}/a/<object>": [ka] * 3, f"{mark}/b/<object>": [ka] * 3})
    return {"fit_uav": uav, "fit_ee": ee, "inset": inset}


def _view_commands(fr: RunFrames, floor_z: float) -> list[dict]:
    """meshcat's own 10 m grid hidden (``floor_grid`` replaces it); world axes on the floor
    below the initial B, 0.5 s long."""
    import meshcat.transformations as tf

    B0 = fr.uav[0, :3, 3]
    s = robot_scale_m(fr)
    return [
        {"type": "set_property", "path": "/Grid", "property": "visible", "value": False},
        {"type": "set_transform", "path": "/Axes", "matrix": list(
            (tf.translation_matrix([B0[0], B0[1], floor_z]) @ np.diag([s] * 3 + [1.0])
             ).T.flatten())},
    ]


def scene_commands(fr: RunFrames, fps: float) -> list[dict]:
    """Every meshcat command of the animation, lowered to plain dicts (msgpack-ready)."""
    from meshcat.commands import SetAnimation, SetObject, SetTransform
    from meshcat.path import Path as McPath

    cmds: list[dict] = []
    for path, obj, T in scene_objects(fr):
        mp = McPath(tuple(p for p in path.split("/") if p))
        cmds.append(SetObject(obj, path=mp).lower())
        if T is not None:
            cmds.append(SetTransform(T, mp).lower())
    grid, floor_z = floor_grid(fr)
    cmds.append(SetObject(grid, path=McPath(("meshcat", "floor_grid"))).lower())
    cmds += _view_commands(fr, floor_z)
    cmds.append(SetAnimation(_animation(fr, fps), play=True, repetitions=1_000_000).lower())
    return cmds


# -- the HTML file ------------------------------------------------------------------------------
COMMANDS_ELEMENT_ID = "uamqp-commands"

CONTROL_IDS = {"play": "uamqp-play", "slider": "uamqp-slider", "time": "uamqp-time",
               "fit_uav": "uamqp-fit-uav", "fit_ee": "uamqp-fit-ee", "inset": "uamqp-inset"}
"""DOM ids of the page's own controls (play/pause, time slider, time, the two views) and of
the magnified inset's frame."""
INSET_MARGIN_PX = 10
COLLISION_ELEMENT_ID = ac.COLLISION_ELEMENT_ID
COLLISION_IDS = ac.COLLISION_IDS
_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#uamqp-panel {{ position: absolute; left: 10px; top: 10px; padding: 6px 10px;
  font: 13px/1.45 sans-serif; color: #222; background: rgba(255, 255, 255, 0.85);
  border-radius: 4px; }}
#uamqp-panel b {{ font-size: 14px; }}
#uamqp-controls {{ margin-top: 4px; display: flex; align-items: center; gap: 6px; }}
#uamqp-controls button {{ font: 12px sans-serif; padding: 2px 8px; cursor: pointer; }}
#uamqp-controls button.on {{ background: #2a6fd6; color: white; border-color: #2a6fd6; }}
#uamqp-slider {{ width: 260px; }}
#uamqp-inset {{ position: absolute; right: {inset_margin}px; bottom: {inset_margin}px;
  width: 34vw; height: 34vh; border: 2px solid white; box-sizing: border-box;
  pointer-events: none; }}
#uamqp-inset span {{ position: absolute; left: 6px; top: 4px; font: 12px sans-serif;
  color: white; text-shadow: 0 0 3px black; }}
.sw {{ display: inline-block; width: 18px; height: 4px; vertical-align: middle;
  margin-right: 5px; border: 1px solid #888; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="uamqp-inset"><span>EE path, magnified {magnification}</span></div>
<div id="uamqp-panel">{legend}
<div id="uamqp-controls">
<button id="uamqp-play" type="button">pause</button>
<input id="uamqp-slider" type="range" min="0" max="{duration}" step="{step}" value="0"
  aria-label="simulated time">
<span>t = <span id="uamqp-time">0.00</span> s</span>
<button id="uamqp-fit-uav" type="button">fit UAV</button>
<button id="uamqp-fit-ee" type="button">fit EE</button>{collision_button}
</div>{collision_readout}</div>
<script>
{viewer_js}
</script>
<script type="application/json" id="{cmd_id}">{commands}</script>{collision_json}
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var uamqpCommands = JSON.parse(document.getElementById("{cmd_id}").textContent);
for (var i = 0; i < uamqpCommands.length; i++) {{
  var bin = atob(uamqpCommands[i]);
  var bytes = new Uint8Array(bin.length);
  for (var k = 0; k < bin.length; k++) {{ bytes[k] = bin.charCodeAt(k); }}
  viewer.handle_command_bytearray(bytes);
}}
var uamqpViews = {views};
// meshcat 0.3's orbit controls look at a world point: set camera and target directly
var uamqpCurrent = "fit_uav";
function uamqpApply(name) {{  // the view's path tubes and marker sizes, on the 3-D objects
  var v = uamqpViews[name];
  for (var other in uamqpViews) {{
    viewer.scene_tree.find(["meshcat", "paths", other]).object.visible = other === name;
  }}
  for (var path in v.scale) {{
    var k = v.scale[path];
    viewer.scene_tree.find(path.split("/").filter(Boolean)).object.scale.set(k[0], k[1], k[2]);
  }}
}}
function uamqpFit(name) {{
  var v = uamqpViews[name];
  uamqpCurrent = name;
  viewer.camera.position.set(v.position[0], v.position[1], v.position[2]);
  viewer.controls.target.set(v.target[0], v.target[1], v.target[2]);
  viewer.controls.update();
  uamqpApply(name);
  ["fit_uav", "fit_ee"].forEach(function (b) {{
    document.getElementById("uamqp-" + b.replace("_", "-")).className = b === name ? "on" : "";
  }});
  document.getElementById("uamqp-inset").style.display = name === "fit_uav" ? "" : "none";
  document.body.setAttribute("data-uamqp-view", name);
  viewer.set_dirty();
}}
// the magnified inset: after meshcat's render of the main view, the "inset" view (the EE
// paths) in the inset's rectangle (bottom right), with its own tubes and marker sizes
var uamqpInsetCam = viewer.camera.clone(), uamqpMainRender = viewer.render.bind(viewer);
(function () {{
  var e = uamqpViews.inset;
  uamqpInsetCam.position.set(e.position[0], e.position[1], e.position[2]);
  uamqpInsetCam.lookAt(e.target[0], e.target[1], e.target[2]);
  uamqpInsetCam.near = 0.02 * e.radius_m;
}})();
viewer.render = function () {{
  uamqpMainRender();
  if (uamqpCurrent !== "fit_uav") {{ return; }}
  var r = viewer.renderer, box = document.getElementById("uamqp-inset");
  var w = r.domElement.clientWidth, h = r.domElement.clientHeight;
  var iw = box.clientWidth, ih = box.clientHeight, x = w - iw - {inset_margin}, y = {inset_margin};
  uamqpApply("inset");
  uamqpInsetCam.aspect = iw / ih;
  uamqpInsetCam.updateProjectionMatrix();
  r.setScissorTest(true);
  r.setScissor(x, y, iw, ih);
  r.setViewport(x, y, iw, ih);
  r.render(viewer.scene, uamqpInsetCam);
  r.setScissorTest(false);
  r.setViewport(0, 0, w, h);
  uamqpApply("fit_uav");
}};
document.getElementById("uamqp-fit-uav").onclick = function () {{ uamqpFit("fit_uav"); }};
document.getElementById("uamqp-fit-ee").onclick = function () {{ uamqpFit("fit_ee"); }};
var uamqpHash = window.location.hash.slice(1).split("&");
uamqpFit(uamqpHash.indexOf("fit-ee") >= 0 ? "fit_ee" : "fit_uav");
var uamqpAnim = viewer.animator, uamqpSlider = document.getElementById("uamqp-slider");
var uamqpPlay = document.getElementById("uamqp-play");
function uamqpSeek(t) {{
  uamqpAnim.seek(t);
  uamqpAnim.display_progress(t);
}}
uamqpPlay.onclick = function () {{
  if (uamqpAnim.playing) {{ uamqpAnim.pause(); }} else {{ uamqpAnim.play(); }}
}};
var uamqpDragging = false;
uamqpSlider.onpointerdown = function () {{ uamqpDragging = true; }};
uamqpSlider.onpointerup = function () {{ uamqpDragging = false; }};
uamqpSlider.oninput = function () {{
  if (uamqpAnim.playing) {{ uamqpAnim.pause(); }}
  uamqpSeek(parseFloat(uamqpSlider.value));
}};
uamqpHash.forEach(function (h) {{  // "#t=2.5": paused at 2.5 s
  if (h.slice(0, 2) === "t=") {{ uamqpAnim.pause(); uamqpSeek(parseFloat(h.slice(2))); }}
}});
(function clock() {{
  var t = uamqpAnim.time;
  document.getElementById("uamqp-time").textContent = t.toFixed(2);
  if (!uamqpDragging) {{ uamqpSlider.value = t; }}
  uamqpPlay.textContent = uamqpAnim.playing ? "pause" : "play";
  requestAnimationFrame(clock);
}})();
{collision_script}document.body.setAttribute("data-uamqp-ready", String(uamqpCommands.length));
</script>
</body>
</html>
"""


def viewer_bundle() -> str:
    """meshcat's three.js viewer bundle (main.min.js), to inline.

    Raises:
        ModelError(viz): meshcat is not installed (with the pip extra that adds it).
    """
    try:
        import meshcat
    except ImportError as e:
        raise ModelError("viz", "the animation needs meshcat: pip install 'uamqp-ik[viz]' (or "
                         "pip install meshcat)") from e
    js = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
    if not js.is_file():
        raise ModelError("viz", f"meshcat's viewer bundle is missing: {js}")
    return js.read_text(encoding="utf-8").replace("</script", "<\\/script")


def _legend(fr: RunFrames) -> str:
    """Scenario and method once (the robot only when its name differs from the scenario's),
    the run's length and the colour of each path."""
    def sw(key: str) -> str:
        return f'<span class="sw" style="background:#{COLORS[key]:06x}"></span>'

    e = html.escape
    robot = f" &middot; robot {e(fr.robot)}" if fr.robot != fr.name else ""
    return (f"<b>{e(fr.name)}</b> &middot; method {e(fr.method)}{robot}<br>"
            f"{fr.t[-1]:.2f} s simulated, {fr.n_frames} frames<br>"
            f"{sw('path_ee')}simulated EE path {sw('path_des')}desired EE path (white sleeve) "
            f"{sw('path_uav')}UAV CoG path" + _collision_legend(fr))


def _collision_legend(fr: RunFrames) -> str:
    """The shapes drawn (colour per kind, how many pairs are checked) and the closest pair's
    colour scale (d_i, d_s in mm); empty without a collision section."""
    cf = fr.collision
    if cf is None:
        return ""

    def sw(color: int) -> str:
        return f'<span class="sw" style="background:#{color:06x}"></span>'

    kinds = {sh.kind for sh in cf.model.shapes}
    names = {ac.ARM: "arm links", ac.UAV_BODY: "UAV body", ac.ROTOR: "rotors",
             ac.GROUND: "ground"}
    shapes = " ".join(f"{sw(ac.SHAPE_COLORS[k])}{names[k]}" for k in names if k in kinds)
    c = ac.PAIR_COLORS
    return (f"<br>collision shapes: {shapes} ({len(cf.model.pairs)} pairs checked, "
            f"{len(cf.model.excluded)} excluded)<br>closest pair: {sw(c['clear'])}"
            f"&gt; d<sub>i</sub> = {1e3 * cf.influence_m:.3g} mm {sw(c['influence'])}"
            f"{1e3 * cf.safety_m:.3g}-{1e3 * cf.influence_m:.3g} mm {sw(c['safety'])}"
            f"&lt; d<sub>s</sub> = {1e3 * cf.safety_m:.3g} mm")


def animation_html(fr: RunFrames, fps: float) -> str:
    """The self-contained page: viewer bundle, scene commands (msgpack, base64), legend,
    the page's controls (:data:`CONTROL_IDS`) and the camera views."""
    import umsgpack

    payload = [base64.b64encode(umsgpack.packb(c)).decode("ascii")
               for c in scene_commands(fr, fps)]
    views = camera_views(fr)
    mag = float(views["fit_uav"]["radius_m"]) / float(views["fit_ee"]["radius_m"])
    return _PAGE.format(title=html.escape(f"uamqp: {fr.name} ({fr.method})"),
                        legend=_legend(fr), viewer_js=viewer_bundle(), cmd_id=COMMANDS_ELEMENT_ID,
                        commands=json.dumps(payload), views=json.dumps(views),
                        duration=f"{float(fr.t[-1]):.6g}", step=f"{1.0 / fps:.6g}",
                        magnification=f"&times;{mag:.3g}", inset_margin=INSET_MARGIN_PX,
                        **_collision_page(fr))


def _collision_page(fr: RunFrames) -> dict[str, str]:
    """The page's collision parts (:data:`COLLISION_IDS`): the shapes toggle, the closest
    pair's readout, its per-frame data (JSON, :func:`~uamqp.reports.animate_collision.
    collision_data`) and the script that places the marker; all empty without a collision
    section, so that such a page is the one written before collisions were drawn."""
    if fr.collision is None:
        return dict.fromkeys(("collision_button", "collision_readout", "collision_json",
                              "collision_script"), "")
    lo, hi = _ground_extent(fr)
    objs, undrawn = ac.shape_objects(fr.collision, lo, hi)
    data = ac.collision_data(fr.collision, fr.t, [o[0] for o in objs], undrawn)
    cartoon = [f"/meshcat/uav/{n}" for n, _, _ in _uav_parts(robot_scale_m(fr))]
    has_uav = any(sh.kind in (ac.UAV_BODY, ac.ROTOR) for sh in fr.collision.model.shapes)
    return {"collision_button": '\n<button id="uamqp-shapes" type="button" class="on">'
                                "shapes</button>",
            "collision_readout": ac.PAGE_READOUT,
            "collision_json": (f'\n<script type="application/json" id="{COLLISION_ELEMENT_ID}">'
                               f"{json.dumps(data, allow_nan=False)}</script>"),
            "collision_script": ac.PAGE_SCRIPT.replace("@CARTOON@", json.dumps(
                cartoon if has_uav else [])).replace("@DATA_ID@", COLLISION_ELEMENT_ID)}


def collision_data_of(page: str) -> dict | None:
    """The collision data embedded in a page written by :func:`animation_html` (None: the
    run had no collision section)."""
    start_tag = f'id="{COLLISION_ELEMENT_ID}">'
    if start_tag not in page:
        return None
    i = page.index(start_tag) + len(start_tag)
    return json.loads(page[i:page.index("</script>", i)])


def decode_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in a page written by :func:`animation_html`."""
    import umsgpack

    start_tag = f'id="{COMMANDS_ELEMENT_ID}">'
    i = page.index(start_tag) + len(start_tag)
    j = page.index("</script>", i)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in json.loads(page[i:j])]


def animate_results(results_dir: Path | str, out: Path | str, fps: float = 30.0,
                    progress: Callable[[str, float], None] | None = None) -> RunFrames:
    """Write the animation of ``results_dir`` to the HTML file ``out``; returns the sampled
    frames.

    Args:
        results_dir: a folder written by ``uamqp run`` (scenario.yaml, trajectory.csv).
        out: HTML file to write (its folder is created).
        fps: animation frames per second of simulated time, in (0, 240].
        progress: ``progress(phase, fraction)``, called while the collision distances of a
            run with a ``collision:`` section are computed, once they take more than 2 s.

    Raises:
        ResultsFolderError: not a results folder, a missing or malformed file (names the path);
        ParameterError(fps); ModelError(viz): meshcat missing; ScenarioError: bad scenario.yaml.
    """
    frame_indices(np.zeros(1), fps)  # validates fps before any work
    d = Path(results_dir)
    scenario, robot, table = load_results(d)
    fr = sample_run(scenario, robot, table, fps, d / "trajectory.csv")
    model = ac.collision_model(scenario, robot)
    if model is not None:
        fr = replace(fr, collision=ac.closest_pairs(scenario, model, fr.q, progress))
    page = animation_html(fr, fps)
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(page, encoding="utf-8")
    except OSError as e:
        raise ResultsFolderError(out, f"cannot write the animation: {e}") from e
    return fr
