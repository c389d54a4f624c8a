"""``uamqp animate`` on a run with a ``collision:`` section: the page draws every shape of the
run's collision model where the distances were measured (the closest pair's witness points
lie on the drawn surfaces), its per-frame closest pair is CollisionModel.min_distance at the
frame's configuration (and the run's own trajectory.csv figure), URDF meshes are drawn as
their convex hulls, and a run without the section gets no collision part at all.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

pytest.importorskip("meshcat", reason="the animation needs the viz extra: pip install "
                    "'uamqp-ik[viz]'")

from uamqp.reports import animate_collision as ac  # noqa: E402
from uamqp.reports.animate import (  # noqa: E402
    COLLISION_ELEMENT_ID,
    COLLISION_IDS,
    animate_results,
    base_configurations,
    collision_data_of,
    decode_commands,
    frame_indices,
    read_table,
)
from uamqp.robot.collision import CollisionModel  # noqa: E402
from uamqp.scenarios import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FPS = 30.0


def _write(out: Path, scenario, names: list[str], rows: np.ndarray) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(yaml.safe_dump(scenario.resolved(), sort_keys=False),
                                       encoding="utf-8")
    with open(out / "trajectory.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in rows:
            w.writerow([f"{v:.10g}" for v in row])
    return out


def _model(scenario, robot) -> CollisionModel:
    """The run's collision model, built here from the section's own fields (not through the
    animation's helper)."""
    c = scenario.collision
    return CollisionModel.from_robot(
        robot, q0=robot.configuration(scenario.initial_theta(robot)), uav=c.uav,
        link_radius_m=c.link_radius_m, ground_z_m=c.ground_z_m)


@pytest.fixture(scope="module")
def strike_dir(tmp_path_factory) -> Path:
    """arm7_rotor_strike shortened to 1.2 s (the line out to 0.3 of its length and back)."""
    from uamqp.reports.results import trajectory_columns
    from uamqp.runner import run_scenario

    data = load_scenario(ROOT / "scenarios/spatial/arm7_rotor_strike.yaml").resolved()
    data["trajectory"].update(half_duration_s=0.6, accel_time_s=0.15, displacement_m=[
        0.3 * x for x in data["trajectory"]["displacement_m"]])
    sc = load_scenario(yaml.safe_dump(data, sort_keys=False))
    run = run_scenario(sc)
    assert run.collision is not None
    return _write(tmp_path_factory.mktemp("strike"), sc, *trajectory_columns(run))


@pytest.fixture(scope="module")
def strike(strike_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("html") / "strike.html"
    fr = animate_results(strike_dir, out, fps=FPS)
    page = out.read_text(encoding="utf-8")
    return strike_dir, fr, page, decode_commands(page), collision_data_of(page)


def _frames_q(d: Path):
    sc = load_scenario(d / "scenario.yaml")
    robot = sc.build_robot()
    tab = read_table(d / "trajectory.csv")
    idx = frame_indices(tab["t"], FPS)
    return sc, robot, tab, idx, base_configurations(robot, tab, d / "trajectory.csv")[idx]


def _tracks(cmds: list[dict]) -> dict[str, dict[str, list]]:
    anim = [c for c in cmds if c["type"] == "set_animation"][0]
    return {a["path"]: {t["name"].lstrip("."): [k["value"] for k in t["keys"]]
                        for t in a["clip"]["tracks"]} for a in anim["animations"]}


def _fixed(cmds: list[dict]) -> dict[str, np.ndarray]:
    """{path: 4x4} of every set_transform (meshcat sends column-major matrices)."""
    return {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds
            if c["type"] == "set_transform"}


def _pose(tracks, path: str, k: int) -> np.ndarray:
    x, y, z, w = tracks[path]["quaternion"][k]
    T = np.eye(4)
    T[:3, :3] = pin.Quaternion(w, x, y, z).toRotationMatrix()
    T[:3, 3] = tracks[path]["position"][k]
    return T


# -- the data ----------------------------------------------------------------------------------
def test_every_shape_and_pair_is_in_the_page(strike):
    d, fr, page, cmds, data = strike
    sc, robot, _, idx, _ = _frames_q(d)
    model = _model(sc, robot)
    assert [s["name"] for s in data["shapes"]] == [s.name for s in model.shapes]
    # 7 capsules, the body, 6 rotors (no ground in this scenario)
    assert len(data["shapes"]) == 7 + 1 + 6 and all(s["drawn"] for s in data["shapes"])
    assert data["pairs"] == [p.name for p in model.pairs]
    assert data["pair_shapes"] == [[p.a, p.b] for p in model.pairs]
    assert [tuple(e) for e in data["excluded"]] == model.excluded
    assert data["influence_m"] == sc.collision.influence_m
    assert data["safety_m"] == sc.collision.safety_m
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert {s["path"] for s in data["shapes"]} <= objects
    assert {f"/meshcat/collision/closest/{n}" for n in ("rod", "a", "b")} <= objects
    tracks = _tracks(cmds)
    for s in model.shapes:  # each under the animated node of its joint
        assert f"/meshcat/collision/shapes/j{s.joint}" in tracks
    assert len(data["t"]) == len(data["pair"]) == len(data["distance_m"]) == idx.size
    assert len(data["p_a"]) == len(data["p_b"]) == fr.n_frames == idx.size
    np.testing.assert_array_equal(data["t"], fr.t)
    for element_id in COLLISION_IDS.values():
        assert f'id="{element_id}"' in page


def _frame_distances(model, robot, Q, data):
    """(frame, distance) of CollisionModel.min_distance at every frame's configuration,
    after asserting the page's pair and distance (1e-9) at that frame are the same."""
    pdata = robot.model.createData()
    for k, q in enumerate(Q):
        pin.forwardKinematics(robot.model, pdata, q)
        dist, name = model.min_distance(pdata)
        assert data["pairs"][data["pair"][k]] == name
        assert abs(data["distance_m"][k] - dist) <= 1e-9
        yield k, dist


def test_closest_pair_is_min_distance_at_each_frame(strike):
    """Per frame: the distance and pair CollisionModel.min_distance gives at the frame's
    configuration (1e-9), witness points |p_b - p_a| = d apart."""
    d, _, _, _, data = strike
    sc, robot, _, _, Q = _frames_q(d)
    for k, dist in _frame_distances(_model(sc, robot), robot, Q, data):
        gap = np.linalg.norm(np.subtract(data["p_b"][k], data["p_a"][k]))
        assert gap == pytest.approx(abs(dist), abs=1e-9)


def test_closest_pair_matches_the_runs_own_figures(strike):
    """At the frames whose CSV row carries the run's min_collision_distance (every 10th
    sample), the animation's distance and pair are the run's (the CSV's configurations have
    10 digits: 1e-7 m)."""
    d, _, _, _, data = strike
    _, _, tab, idx, _ = _frames_q(d)
    checked = 0
    for k, row in enumerate(idx):
        if math.isfinite(tab["min_collision_distance"][row]):
            assert abs(data["distance_m"][k] - tab["min_collision_distance"][row]) < 1e-7
            assert data["pair"][k] == int(tab["min_collision_pair"][row])
            checked += 1
    assert checked >= 3


def test_witness_points_lie_on_the_drawn_capsules(strike):
    """The drawn link capsule, placed by its joint's animation track and its fixed transform,
    has the closest pair's witness point p_a on its surface (radius from its axis)."""
    d, _, _, cmds, data = strike
    sc, robot, _, _, _ = _frames_q(d)
    model = _model(sc, robot)
    tracks, fixed = _tracks(cmds), _fixed(cmds)
    for k, p in enumerate(data["pair"]):
        shape = model.shapes[model.pairs[p].a]
        T = _pose(tracks, f"/meshcat/collision/shapes/j{shape.joint}", k) @ fixed[
            f"/meshcat/collision/shapes/j{shape.joint}/{shape.name}"]
        local = np.linalg.solve(T, np.append(data["p_a"][k], 1.0))[:3]
        L, r = float(shape.geometry.halfLength), float(shape.geometry.radius)
        axis = np.array([0.0, 0.0, np.clip(local[2], -L, L)])
        assert np.linalg.norm(local - axis) == pytest.approx(r, abs=1e-6)


def test_drawn_meshes_are_the_shapes():
    """Capsule vertices at the radius from the axis segment, cylinder vertices inside
    (radius, half-length) with both caps, convex hull triangles wound outward."""
    v, f = ac.capsule_mesh(0.03, 0.1)
    seg = np.column_stack([np.zeros((len(v), 2)), np.clip(v[:, 2], -0.1, 0.1)])
    np.testing.assert_allclose(np.linalg.norm(v - seg, axis=1), 0.03, atol=1e-12)
    assert f.max() < len(v)
    v, f = ac.cylinder_mesh(0.12, 0.005)
    assert np.all(np.hypot(v[:, 0], v[:, 1]) <= 0.12 + 1e-12)
    assert set(np.round(v[:, 2], 12)) == {-0.005, 0.005}
    pts = np.random.default_rng(3).normal(size=(60, 3))
    v, f = ac.hull_mesh(pts)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert np.all(np.einsum("ij,kj->ik", n, pts) <= np.einsum("ij,ij->i", n, v[f[:, 0]])
                  [:, None] + 1e-9)  # every point behind every face
    assert {tuple(x) for x in v} <= {tuple(x) for x in pts}


# -- the hull of a URDF mesh -------------------------------------------------------------------
@pytest.fixture(scope="module")
def hextilt(tmp_path_factory):
    """A synthetic Hextilt record (the arm swept, B fixed) with a collision section and a
    ground plane: 1 s, 101 rows."""
    from uamqp.robot.library import robots_available

    if not robots_available():
        pytest.skip("the Hextilt needs example-robot-data: pip install 'uamqp-ik[robots]'")
    data = load_scenario(ROOT / "scenarios/spatial/hextilt_qp_line.yaml").resolved()
    data["collision"] = {"ground_z_m": -0.6}
    sc = load_scenario(yaml.safe_dump(data, sort_keys=False))
    robot = sc.build_robot()
    th0 = sc.initial_theta(robot)
    t = np.linspace(0.0, 1.0, 101)
    pdata = robot.model.createData()
    rows = []
    for tk in t:
        th = th0 + 0.4 * np.sin(2 * math.pi * tk) * np.array([1.0, 0.5, -0.5, 1.0, 1.0])
        pin.framesForwardKinematics(robot.model, pdata, robot.configuration(th))
        B, ee = pdata.oMf[robot.uav_frame], pdata.oMf[robot.ee_frame].translation
        quat = pin.Quaternion(B.rotation).coeffs()
        rows.append([tk, *th, *B.translation, *quat, *ee, *ee])
    names = (["t"] + [f"q{i}" for i in range(1, 6)] + ["x", "y", "z", "qx", "qy", "qz", "qw"]
             + ["ee_x", "ee_y", "ee_z", "ee_des_x", "ee_des_y", "ee_des_z"])
    d = _write(tmp_path_factory.mktemp("hextilt"), sc, names, np.array(rows))
    out = d / "anim.html"
    fr = animate_results(d, out, fps=FPS)
    page = out.read_text(encoding="utf-8")
    return d, sc, robot, fr, out, decode_commands(page), collision_data_of(page)


def test_meshes_are_drawn_as_their_hulls(hextilt):
    d, sc, robot, fr, out, cmds, data = hextilt
    import coal

    model = _model(sc, robot)
    objects = {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}
    hulls = [s for s in model.shapes if isinstance(s.geometry, coal.ConvexBase)]
    assert len(hulls) == 7  # the Hextilt body, the arm's base and its five links
    for s in hulls:
        geom = objects[f"/meshcat/collision/shapes/j{s.joint}/{s.name}"]["geometries"][0]
        pos = np.frombuffer(geom["data"]["attributes"]["position"]["array"].data,
                            dtype=np.float32)
        drawn = pos.reshape(-1, 3)
        hull = np.asarray(s.geometry.points(), dtype=float)
        # the drawn vertices are hull vertices (float32), never the raw mesh's
        gap = np.min(np.linalg.norm(drawn[:, None] - hull[None], axis=2), axis=1)
        assert np.all(gap < 1e-6) and len(drawn) <= len(hull)
    ground = [s for s in data["shapes"] if s["kind"] == "ground"]
    assert len(ground) == 1 and ground[0]["path"] in objects
    assert out.stat().st_size < 4e6


def test_hextilt_closest_pair_is_min_distance(hextilt):
    d, sc, robot, fr, _, _, data = hextilt
    model = _model(sc, robot)
    pdata = robot.model.createData()
    tab = read_table(d / "trajectory.csv")
    Q = base_configurations(robot, tab, d)[frame_indices(tab["t"], FPS)]
    for k, q in enumerate(Q):
        pin.forwardKinematics(robot.model, pdata, q)
        dist, name = model.min_distance(pdata)
        assert data["pairs"][data["pair"][k]] == name
        assert abs(data["distance_m"][k] - dist) <= 1e-9


# -- runs without a collision section, progress --------------------------------------------------
def test_run_without_collision_section_is_unchanged(tmp_path):
    from uamqp.reports.results import trajectory_columns
    from uamqp.runner import run_scenario

    data = load_scenario(ROOT / "scenarios/spatial/paper_egj_line_free_flyer.yaml").resolved()
    data["trajectory"].update(half_duration_s=0.2, accel_time_s=0.05, displacement_m=[
        0.2 * x for x in data["trajectory"]["displacement_m"]])
    sc = load_scenario(yaml.safe_dump(data, sort_keys=False))
    assert sc.collision is None
    d = _write(tmp_path / "run", sc, *trajectory_columns(run_scenario(sc)))
    fr = animate_results(d, tmp_path / "a.html", fps=FPS)
    page = (tmp_path / "a.html").read_text(encoding="utf-8")
    assert fr.collision is None and collision_data_of(page) is None
    assert COLLISION_ELEMENT_ID not in page and "uamqpCol" not in page
    assert not any(f'id="{i}"' in page for i in COLLISION_IDS.values())
    assert "collision" not in page.split("<script>")[0]  # no legend line, no readout
    cmds = decode_commands(page)
    assert not any("collision" in c.get("path", "") for c in cmds)
    assert not any("collision" in a["path"] for c in cmds if c["type"] == "set_animation"
                   for a in c["animations"])


def test_progress_is_reported_once_it_takes_long(strike_dir, monkeypatch, tmp_path):
    calls = []
    monkeypatch.setattr(ac, "PROGRESS_AFTER_S", -1.0)  # "long" from the first frame
    animate_results(strike_dir, tmp_path / "a.html", fps=FPS,
                    progress=lambda phase, f: calls.append((phase, f)))
    assert calls and calls[-1] == ("collision distances", 1.0)
    assert all(a[1] <= b[1] for a, b in zip(calls, calls[1:]))
    calls.clear()
    monkeypatch.setattr(ac, "PROGRESS_AFTER_S", 1e9)
    animate_results(strike_dir, tmp_path / "b.html", fps=FPS,
                    progress=lambda phase, f: calls.append((phase, f)))
    assert calls == []


def test_cli_names_the_closest_pair(strike, tmp_path, capsys):
    from uamqp.cli import main

    d, _, _, _, data = strike
    assert main(["animate", str(d), "--out", str(tmp_path / "a.html")]) == 0
    err = capsys.readouterr().err
    dist = [np.inf if x is None else x for x in data["distance_m"]]
    k = int(np.argmin(dist))
    assert (f"closest pair over the frames: {data['pairs'][data['pair'][k]]} at "
            f"{1e3 * dist[k]:.1f} mm") in err
    assert collision_data_of((tmp_path / "a.html").read_text()) == data


# -- penetration: the arm sinks into the ground --------------------------------------------------
def _lowest_link_z(sc, robot, th) -> float:
    """The lowest point of the arm's capsules at the initial posture (ground far below)."""
    model = _model(sc, robot)
    pdata = robot.model.createData()
    pin.forwardKinematics(robot.model, pdata, robot.configuration(th))
    low = math.inf
    for s in model.shapes:
        if s.kind == "arm":
            W = pdata.oMi[s.joint] * s.placement
            L, r = float(s.geometry.halfLength), float(s.geometry.radius)
            low = min(low, *(W.act(np.array([0.0, 0.0, z]))[2] - r for z in (-L, L)))
    return low


SINK_LINK_RADIUS_M = 0.01


@pytest.fixture(scope="module")
def sinking(tmp_path_factory):
    """The arm7_rotor_strike robot at its initial posture, its UAV lowered 0.15 m in 1 s onto a
    ground 3.3 cm under its lowest link at the start (a synthetic record): the arm ends inside
    it. Link capsules r = 0.01 m: the nearest self pair (link_5 / link_7, across link 6's
    0.06 m) then stays at 0.04 m, so the ground pair is the nearest on every frame."""
    data = load_scenario(ROOT / "scenarios/spatial/arm7_rotor_strike.yaml").resolved()
    data["collision"]["link_radius_m"] = SINK_LINK_RADIUS_M
    sc = load_scenario(yaml.safe_dump(data, sort_keys=False))
    robot = sc.build_robot()
    th = sc.initial_theta(robot)
    data["collision"]["ground_z_m"] = float(_lowest_link_z(sc, robot, th)) - 0.033
    sc = load_scenario(yaml.safe_dump(data, sort_keys=False))
    pdata = robot.model.createData()
    rows = []
    for tk in np.linspace(0.0, 1.0, 101):
        q = robot.configuration(th, np.array([0.0, 0.0, -0.15 * tk, 0.0, 0.0, 0.0, 1.0]))
        pin.framesForwardKinematics(robot.model, pdata, q)
        B, ee = pdata.oMf[robot.uav_frame], pdata.oMf[robot.ee_frame].translation
        rows.append([tk, *th, *B.translation, *pin.Quaternion(B.rotation).coeffs(), *ee, *ee])
    names = (["t"] + [f"q{i}" for i in range(1, 8)] + ["x", "y", "z", "qx", "qy", "qz", "qw"]
             + ["ee_x", "ee_y", "ee_z", "ee_des_x", "ee_des_y", "ee_des_z"])
    d = _write(tmp_path_factory.mktemp("sinking"), sc, names, np.array(rows))
    fr = animate_results(d, d / "anim.html", fps=FPS)
    return d, sc, robot, fr, collision_data_of((d / "anim.html").read_text(encoding="utf-8"))


def test_penetration_depth_is_the_capsules_lowest_point(sinking):
    """Capsule against the half-space z <= z_g: d = min(z of the capsule's two ends) - r - z_g
    (negative inside), the pair that of the lowest capsule on every frame (the other pairs,
    arm-arm and arm-UAV, fixed with the posture, stay farther: checked)."""
    d, sc, robot, fr, data = sinking
    model = _model(sc, robot)
    pdata = robot.model.createData()
    pin.forwardKinematics(robot.model, pdata, fr.q[0])
    internal = [pd.distance_m for pd in model.distances(pdata)
                if not model.pairs[pd.pair].name.endswith("/ ground")]
    assert min(internal) > 0.034  # the ground pair (0.033 m at the start) is nearer
    z_g = sc.collision.ground_z_m
    pdata = robot.model.createData()
    for k, q in enumerate(fr.q):
        pin.forwardKinematics(robot.model, pdata, q)
        depth = {}
        for s in model.shapes:
            if s.kind == "arm":
                W = pdata.oMi[s.joint] * s.placement
                L, r = float(s.geometry.halfLength), float(s.geometry.radius)
                ends = [W.act(np.array([0.0, 0.0, z]))[2] for z in (-L, L)]
                depth[s.name] = min(ends) - r - z_g
        lowest = min(depth, key=depth.get)
        name = data["pairs"][data["pair"][k]]
        assert name == f"{lowest} / ground"
        assert data["distance_m"][k] == pytest.approx(depth[lowest], abs=1e-9)
    assert data["distance_m"][0] == pytest.approx(0.033, abs=1e-9)
    assert data["distance_m"][-1] < -0.04 and data["pairs"][data["pair"][-1]].endswith("ground")
    assert data["distance_m"][-1] < data["safety_m"]  # drawn red


PLANAR = """\
name: short_egj_line_collision
model: {n_joints: 3}
initial: {q_rad: [0.6, -1.7333]}
trajectory: {type: line, displacement_m: [0.02, 0.01], half_duration_s: 0.3,
             accel_time_s: 0.1}
method: {name: egj}
collision:
  uav:
    body: {type: box, size_m: [0.3, 0.3, 0.06]}
    rotors:
      - {xyz_m: [0.25, 0.0, 0.03], radius_m: 0.1}
      - {xyz_m: [-0.25, 0.0, 0.03], radius_m: 0.1}
  ground_z_m: -1.0
"""


def test_planar_run_with_a_box_body(tmp_path):
    """The paper robot on its planar base, a box body, two rotors and a ground: every shape
    drawn (the box flat-shaded), the closest pair min_distance at every frame and the run's
    own figure where the CSV has it."""
    from uamqp.reports.results import trajectory_columns
    from uamqp.runner import run_scenario

    sc = load_scenario(PLANAR)
    d = _write(tmp_path / "run", sc, *trajectory_columns(run_scenario(sc)))
    animate_results(d, tmp_path / "a.html", fps=FPS)
    page = (tmp_path / "a.html").read_text(encoding="utf-8")
    data, cmds = collision_data_of(page), decode_commands(page)
    sc, robot, tab, idx, Q = _frames_q(d)
    model = _model(sc, robot)
    assert [s["kind"] for s in data["shapes"]] == ["arm"] * 3 + ["uav_body"] + ["rotor"] * 2 + [
        "ground"]
    box = [c for c in cmds if c["type"] == "set_object" and c["path"].endswith("/uav_body")][0]
    assert box["object"]["materials"][0]["flatShading"] is True
    for k, dist in _frame_distances(model, robot, Q, data):
        if math.isfinite(tab["min_collision_distance"][idx[k]]):
            assert abs(dist - tab["min_collision_distance"][idx[k]]) < 1e-7
