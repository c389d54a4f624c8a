"""``uamqp animate``: the HTML holds the scene and every frame, needs no network, and what it
draws is the simulated motion (FK of the CSV's configurations reproduces the CSV's EE and B,
the links join the joints, the planar and free-flyer runs of one task draw the same robot).
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

pytest.importorskip("meshcat", reason="the animation needs the viz extra: pip install "
                    "'uamqp-ik[viz]'")

from uamqp.errors import ParameterError, UamqpError  # noqa: E402
from uamqp.reports.animate import (  # noqa: E402
    ResultsFolderError,
    animate_results,
    decode_commands,
    frame_indices,
    read_table,
)
from uamqp.scenarios import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FPS = 30.0


def _short(path: Path):
    """The scenario at ``path`` with a 1 s line (half_duration 0.5 s, accel 0.1 s), its
    displacement shrunk by the same factor so the joint rates stay within their limits."""
    data = load_scenario(path).resolved()
    tr = data["trajectory"]
    k = 0.5 / tr["half_duration_s"]
    tr.update(half_duration_s=0.5, accel_time_s=0.1,
              displacement_m=[k * x for x in tr["displacement_m"]])
    return load_scenario(yaml.safe_dump(data, sort_keys=False))


def _write_folder(out: Path, scenario, names: list[str], data: np.ndarray) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(yaml.safe_dump(scenario.resolved(), sort_keys=False),
                                       encoding="utf-8")
    with open(out / "trajectory.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in data:
            w.writerow([f"{v:.10g}" for v in row])
    return out


@pytest.fixture(scope="module")
def spatial_dir(tmp_path_factory) -> Path:
    from uamqp.reports.results import trajectory_columns
    from uamqp.runner import run_scenario

    sc = _short(ROOT / "scenarios/spatial/paper_egj_line_free_flyer.yaml")
    run = run_scenario(sc)
    assert run.status == "completed"
    return _write_folder(tmp_path_factory.mktemp("ff"), sc, *trajectory_columns(run))


@pytest.fixture(scope="module")
def planar_dir(tmp_path_factory) -> Path:
    from uamqp.reports.results import trajectory_columns
    from uamqp.runner import run_scenario

    sc = _short(ROOT / "scenarios/paper/s6_egj_line.yaml")
    run = run_scenario(sc)
    assert run.status == "completed"
    return _write_folder(tmp_path_factory.mktemp("planar"), sc, *trajectory_columns(run))


@pytest.fixture(scope="module", params=["planar", "free_flyer"])
def animated(request, planar_dir, spatial_dir, tmp_path_factory):
    """(results dir, html path, page text, decoded commands, frames) per base kind."""
    d = planar_dir if request.param == "planar" else spatial_dir
    out = tmp_path_factory.mktemp("html") / "anim.html"
    fr = animate_results(d, out, fps=FPS)
    page = out.read_text(encoding="utf-8")
    return d, out, page, decode_commands(page), fr


def _tracks(cmds: list[dict]) -> dict[str, dict[str, list]]:
    """{object path: {property: [key values]}} of the one set_animation command."""
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1
    out: dict[str, dict[str, list]] = {}
    for a in anims[0]["animations"]:
        out[a["path"]] = {t["name"].lstrip("."): t["keys"] for t in a["clip"]["tracks"]}
    return out


# -- scene and frames -------------------------------------------------------------------------
def test_html_holds_the_scene_by_name(animated):
    _, out, _, cmds, _ = animated
    assert out.is_file() and out.stat().st_size < 3e6
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    expected = ({"/meshcat/uav/hub", "/meshcat/ee/ball", "/meshcat/ee_des/ball",
                 "/meshcat/floor_grid"}
                | {f"/meshcat/paths/{v}/{p}" for v in ("fit_uav", "fit_ee")
                   for p in ("desired_ee", "actual_ee", "uav_cog")}
                | {f"/meshcat/uav/rotor_{k}" for k in range(1, 5)}
                | {f"/meshcat/arm/joint_{i}/ball" for i in range(1, 4)}
                | {f"/meshcat/arm/link_{i}/rod" for i in range(1, 4)}
                | {"/meshcat/arm/link_ee/rod"})
    assert expected <= objects
    # every animated node is drawn (through its parts: the UAV, the arm's balls and rods)
    for path in _tracks(cmds):
        assert path in objects or any(o.startswith(path + "/") for o in objects)


def test_every_frame_is_in_the_animation(animated):
    d, _, _, cmds, fr = animated
    t = read_table(d / "trajectory.csv")["t"]
    n_frames = frame_indices(t, FPS).size
    assert n_frames == fr.n_frames == round((t[-1] - t[0]) * FPS) + 1  # 1 s at 30 fps: 31
    anim = [c for c in cmds if c["type"] == "set_animation"][0]
    for a in anim["animations"]:
        assert a["clip"]["fps"] == FPS
        for track in a["clip"]["tracks"]:
            times = np.array([k["time"] for k in track["keys"]])
            assert times.size == n_frames
            assert np.all(np.diff(times) > 0)
            # keys are frame numbers of a clip at FPS: the last one is the end of the run
            assert times[-1] / FPS == pytest.approx(t[-1] - t[0], abs=1e-12)


def test_drawn_ee_and_uav_are_the_simulated_ones(animated):
    """FK of the rebuilt robot at the CSV's configuration reproduces the CSV's EE (to its 10
    printed digits), and the UAV node sits at B with the CSV's attitude."""
    d, _, _, cmds, fr = animated
    tab = read_table(d / "trajectory.csv")
    idx = frame_indices(tab["t"], FPS)
    tr = _tracks(cmds)
    ee = np.array([k["value"] for k in tr["/meshcat/ee"]["position"]])
    y = tab["ee_y"][idx] if "ee_y" in tab else np.zeros(idx.size)
    np.testing.assert_allclose(ee, np.column_stack([tab["ee_x"][idx], y, tab["ee_z"][idx]]),
                               atol=1e-8)
    assert fr.ee_check_m < 1e-8
    B = np.array([k["value"] for k in tr["/meshcat/uav"]["position"]])
    quat = np.array([k["value"] for k in tr["/meshcat/uav"]["quaternion"]])  # x, y, z, w
    if "y" in tab:
        np.testing.assert_allclose(B, np.column_stack([tab[c][idx] for c in "xyz"]), atol=1e-12)
        q_csv = np.column_stack([tab[c][idx] for c in ("qx", "qy", "qz", "qw")])
        np.testing.assert_allclose(np.abs(np.sum(quat * q_csv, axis=1)), 1.0, atol=1e-9)
    else:
        np.testing.assert_allclose(B, np.column_stack([tab["x"][idx], np.zeros(idx.size),
                                                       tab["z"][idx]]), atol=1e-12)
        for q, phi in zip(quat, tab["phi"][idx]):  # rotation phi about (0, -1, 0)
            R = pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix()
            np.testing.assert_allclose(R, pin.AngleAxis(phi, np.array([0.0, -1.0, 0.0]))
                                       .matrix(), atol=1e-12)


def test_links_join_their_joints(animated):
    """Each unit cylinder (local axis y), scaled by (1, L, 1), rotated and centred as
    animated, has its ends on its two joints (B for the first link, the EE for the last)."""
    _, _, _, cmds, fr = animated
    tr = _tracks(cmds)
    pts = {f"joint_{i + 1}": np.array([k["value"] for k in tr[f"/meshcat/arm/joint_{i + 1}"]
                                       ["position"]]) for i in range(3)}
    pts["B"] = np.array([k["value"] for k in tr["/meshcat/uav"]["position"]])
    pts["ee"] = np.array([k["value"] for k in tr["/meshcat/ee"]["position"]])
    ends = {"link_1": ("B", "joint_1"), "link_2": ("joint_1", "joint_2"),
            "link_3": ("joint_2", "joint_3"), "link_ee": ("joint_3", "ee")}
    for name, (a, b) in ends.items():
        link = tr[f"/meshcat/arm/{name}"]
        for k in range(fr.n_frames):
            c = np.array(link["position"][k]["value"])
            x, y, z, w = link["quaternion"][k]["value"]
            half = 0.5 * link["scale"][k]["value"][1] * (pin.Quaternion(w, x, y, z)
                                                        .toRotationMatrix()[:, 1])
            np.testing.assert_allclose(c - half, pts[a][k], atol=1e-9)
            np.testing.assert_allclose(c + half, pts[b][k], atol=1e-9)


def test_planar_and_free_flyer_runs_draw_the_same_robot(planar_dir, spatial_dir, tmp_path):
    """The paper robot's line on a planar base and on a free flyer is one motion (spatial core
    equivalence, 1e-9): both animations put every joint at the same place."""
    tracks = []
    for i, d in enumerate((planar_dir, spatial_dir)):
        animate_results(d, tmp_path / f"{i}.html", fps=FPS)
        tracks.append(_tracks(decode_commands((tmp_path / f"{i}.html").read_text())))
    a, b = tracks
    for path in [f"/meshcat/arm/joint_{i}" for i in range(1, 4)] + ["/meshcat/ee",
                                                                     "/meshcat/uav"]:
        pa = np.array([k["value"] for k in a[path]["position"]])
        pb = np.array([k["value"] for k in b[path]["position"]])
        np.testing.assert_allclose(pa, pb, atol=1e-8)


# -- no network ----------------------------------------------------------------------------------
# Namespace URIs are identifiers handed to createElementNS / setAttributeNS, never fetched; they
# are the only http(s) strings allowed, and only outside any src=, href=, import, url( or fetch(.
NAMESPACE_PREFIXES = ("http://www.w3.org/",)
_FETCHING = [
    re.compile(r"""\b(?:src|href|action|poster|data)\s*=\s*["']?\s*(?:https?:)?//""", re.I),
    re.compile(r"""\bimport\s*(?:\(\s*)?["'`]\s*(?:https?:)?//""", re.I),
    re.compile(r"""\bfrom\s*["'`]\s*(?:https?:)?//""", re.I),
    re.compile(r"""url\(\s*["']?\s*(?:https?:)?//""", re.I),
    re.compile(r"""\bfetch\(\s*["'`]\s*(?:https?:)?//""", re.I),
    re.compile(r"""@import\s""", re.I),
]


def test_page_needs_no_network(animated):
    _, _, page, _, _ = animated
    for rx in _FETCHING:
        assert not rx.search(page), rx.pattern
    # no element loads anything: no src/href attribute on any tag of the page itself
    assert not re.search(r"<(?:script|link|img|iframe|source|video|audio)\b[^>]*\b(?:src|href)"
                         r"\s*=", page, re.I)
    for m in re.finditer(r"https?://[^\s\"'`<>)]*", page):
        assert m.group(0).startswith(NAMESPACE_PREFIXES), m.group(0)
    assert "viewer.connect(" not in page  # no websocket to a meshcat server


# -- errors ----------------------------------------------------------------------------------------
def test_folder_without_trajectory_is_a_named_error(spatial_dir, tmp_path):
    d = tmp_path / "no_csv"
    d.mkdir()
    (d / "scenario.yaml").write_text((spatial_dir / "scenario.yaml").read_text())
    with pytest.raises(ResultsFolderError) as e:
        animate_results(d, tmp_path / "x.html")
    assert isinstance(e.value, UamqpError)
    assert e.value.path == str(d / "trajectory.csv") and str(d / "trajectory.csv") in str(e.value)
    assert "\n" not in str(e.value)
    assert not (tmp_path / "x.html").exists()


def test_not_a_results_folder(spatial_dir, tmp_path):
    with pytest.raises(ResultsFolderError, match="not a folder"):
        animate_results(tmp_path / "missing", tmp_path / "x.html")
    d = tmp_path / "no_yaml"
    d.mkdir()
    (d / "trajectory.csv").write_text((spatial_dir / "trajectory.csv").read_text())
    with pytest.raises(ResultsFolderError) as e:
        animate_results(d, tmp_path / "x.html")
    assert e.value.path == str(d / "scenario.yaml")


def test_csv_problems_name_the_file_and_columns(spatial_dir, tmp_path):
    d = tmp_path / "bad"
    d.mkdir()
    (d / "scenario.yaml").write_text((spatial_dir / "scenario.yaml").read_text())
    rows = (spatial_dir / "trajectory.csv").read_text().splitlines()
    head = rows[0].split(",")
    keep = [i for i, h in enumerate(head) if h not in ("qw", "ee_y")]
    (d / "trajectory.csv").write_text("\n".join(",".join(r.split(",")[i] for i in keep)
                                                for r in rows[:50]) + "\n")
    with pytest.raises(ResultsFolderError, match="missing columns qw") as e:
        animate_results(d, tmp_path / "x.html")
    assert str(d / "trajectory.csv") in str(e.value)
    (d / "trajectory.csv").write_text(rows[0] + "\n")
    with pytest.raises(ResultsFolderError, match="at least one data row"):
        animate_results(d, tmp_path / "x.html")
    (d / "trajectory.csv").write_text(rows[0] + "\n" + rows[1].replace(",", ",abc,", 1) + "\n")
    with pytest.raises(ResultsFolderError, match="non-numeric|columns"):
        animate_results(d, tmp_path / "x.html")


def test_scenario_of_another_robot_is_refused(planar_dir, tmp_path):
    """scenario.yaml with longer links than the run's: the FK EE leaves the CSV's EE."""
    d = tmp_path / "other"
    d.mkdir()
    data = yaml.safe_load((planar_dir / "scenario.yaml").read_text())
    for link in data["model"]["links"]:
        link["length_m"] = 0.15
    (d / "scenario.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    (d / "trajectory.csv").write_text((planar_dir / "trajectory.csv").read_text())
    with pytest.raises(ResultsFolderError, match="do not belong to one run"):
        animate_results(d, tmp_path / "x.html")


@pytest.mark.parametrize("fps", [0.0, -5.0, float("nan"), 1000.0])
def test_bad_fps_is_a_parameter_error(spatial_dir, tmp_path, fps):
    with pytest.raises(ParameterError) as e:
        animate_results(spatial_dir, tmp_path / "x.html", fps=fps)
    assert e.value.field == "fps"


# -- sampling and size ---------------------------------------------------------------------------
@pytest.mark.parametrize("dt, fps", [(1e-3, 30.0), (1e-4, 24.0), (0.05, 30.0), (1e-3, 7.0)])
def test_frame_indices(dt, fps):
    t = np.arange(0, 2.0 + 0.5 * dt, dt)
    idx = frame_indices(t, fps)
    assert idx[0] == 0 and idx[-1] == t.size - 1
    assert np.all(np.diff(idx) > 0)
    if dt < 0.5 / fps:  # rows denser than frames: one row per frame, nearest to k / fps
        k = np.arange(idx.size - 1)
        assert np.max(np.abs(t[idx[:-1]] - k / fps)) <= 0.5 * dt + 1e-12


def test_twelve_second_run_stays_small(spatial_dir, tmp_path):
    """A 12 s run at 1 kHz (the rows of the short run repeated: each row stays a consistent
    configuration) gives 361 frames in a file of a few MB."""
    tab = (spatial_dir / "trajectory.csv").read_text().splitlines()
    head, rows = tab[0], tab[1:]
    d = tmp_path / "long"
    d.mkdir()
    (d / "scenario.yaml").write_text((spatial_dir / "scenario.yaml").read_text())
    lines = [head]
    for k in range(12001):
        r = rows[k % len(rows)].split(",")
        r[0] = f"{k * 1e-3:.10g}"
        lines.append(",".join(r))
    (d / "trajectory.csv").write_text("\n".join(lines) + "\n")
    fr = animate_results(d, tmp_path / "long.html")
    assert fr.n_frames == 361
    assert (tmp_path / "long.html").stat().st_size < 3e6


# -- command line ----------------------------------------------------------------------------------
def test_cli_writes_the_file(spatial_dir, tmp_path, capsys):
    from uamqp.cli.main import build_parser

    p = build_parser()
    out = tmp_path / "cli.html"
    args = p.parse_args(["animate", str(spatial_dir), "--out", str(out), "--fps", "10"])
    assert args.func(args) == 0
    assert out.is_file()
    assert "11 frames" in capsys.readouterr().err
    args = p.parse_args(["animate", str(tmp_path / "nothing")])
    with pytest.raises(ResultsFolderError):
        args.func(args)


def test_cli_main_one_line_error(tmp_path, capsys):
    from uamqp.cli.main import build_parser, main

    build_parser().parse_args(["animate", str(tmp_path)])
    assert main(["animate", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(tmp_path / "nothing") in err


# -- base reconstruction ---------------------------------------------------------------------
def test_planar_base_with_legacy_planar_columns(planar_dir, tmp_path):
    """A planar-base results folder of an earlier uamqp (planar columns x, z, phi of B, EE in
    x-z) draws exactly what the same run's spatial columns (B, quaternion of a rotation phi
    about (0, -1, 0)) draw."""
    tab = read_table(planar_dir / "trajectory.csv")
    d = tmp_path / "planar_legacy_columns"
    d.mkdir()
    (d / "scenario.yaml").write_text((planar_dir / "scenario.yaml").read_text())
    names = ["t", "q1", "q2", "q3", "x", "z", "phi", "ee_x", "ee_z", "ee_des_x", "ee_des_z"]
    phi = -tab["pitch"]
    assert np.abs(phi).max() > 1e-7  # the base really rotates: not vacuous
    cols = [tab["t"], tab["q1"], tab["q2"], tab["q3"], tab["x"], tab["z"], phi,
            tab["ee_x"], tab["ee_z"], tab["ee_des_x"], tab["ee_des_z"]]
    with open(d / "trajectory.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in np.column_stack(cols):
            w.writerow([f"{v:.17g}" for v in row])
    a = animate_results(planar_dir, tmp_path / "a.html")
    b = animate_results(d, tmp_path / "b.html")
    np.testing.assert_allclose(b.joints, a.joints, atol=1e-9)
    np.testing.assert_allclose(b.uav, a.uav, atol=1e-9)


def test_free_flyer_with_cog_off_the_root_origin(tmp_path):
    """hextilt_flying_arm_5: B (the root link's inertial origin) is 18 mm from the root frame;
    the root is placed from B and the quaternion (oM_root = oM_B rootM_B^-1), and the FK EE
    then reproduces the simulated EE."""
    from uamqp.robot.library import robots_available

    if not robots_available():
        pytest.skip("needs the robots extra: pip install 'uamqp-ik[robots]'")
    from uamqp.reports.results import trajectory_columns
    from uamqp.runner import run_scenario

    data = yaml.safe_load((ROOT / "scenarios/spatial/hextilt_gj_line.yaml").read_text())
    data["trajectory"].update(half_duration_s=0.25, accel_time_s=0.05)
    sc = load_scenario(yaml.safe_dump(data))
    run = run_scenario(sc)
    off = run.robot.model.frames[run.robot.uav_frame].placement.translation
    assert np.linalg.norm(off) > 0.01
    d = _write_folder(tmp_path / "hextilt", sc, *trajectory_columns(run))
    (d / "scenario.yaml").write_text(yaml.safe_dump(data))  # the file as given (see report)
    fr = animate_results(d, tmp_path / "h.html")
    assert fr.ee_check_m < 1e-8
    tab = read_table(d / "trajectory.csv")
    idx = frame_indices(tab["t"], FPS)
    np.testing.assert_allclose(fr.uav[:, :3, 3], np.column_stack([tab[c][idx] for c in "xyz"]),
                               atol=1e-12)


# -- what the page shows: thick paths, two views, its own controls, a legend -------------------
def _geometry(cmds: list[dict], path: str) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3), triangles (T, 3)) of the mesh set at ``path``."""
    (cmd,) = [c for c in cmds if c["type"] == "set_object" and c["path"] == path]
    data = cmd["object"]["geometries"][0]["data"]
    verts = np.frombuffer(data["attributes"]["position"]["array"].data, dtype=np.float32)
    tris = np.frombuffer(data["index"]["array"].data, dtype=np.uint32)
    return verts.reshape(-1, 3).astype(float), tris.reshape(-1, 3)


def _distance_to_polyline(pts: np.ndarray, line: np.ndarray) -> np.ndarray:
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("pkj,kj->pk", pts[:, None] - a[None], ab)
                / np.maximum(np.einsum("kj,kj->k", ab, ab), 1e-300), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(pts[:, None] - closest, axis=2), axis=1)


def test_tube_mesh_surrounds_its_path():
    from uamqp.reports.animate import tube_mesh

    s = np.linspace(0.0, 1.0, 50)
    path = np.column_stack([0.03 * np.cos(4 * s), 0.03 * np.sin(4 * s), 0.01 * s])
    path = np.vstack([path[:1], path])  # a repeated point is dropped, not a NaN ring
    verts, tris = tube_mesh(path, 1e-3, sides=8)
    assert verts.shape == (50 * 8, 3) and np.isfinite(verts).all()
    assert tris.shape == (2 * 8 * 49, 3) and tris.max() == verts.shape[0] - 1
    rings = verts.reshape(50, 8, 3)
    np.testing.assert_allclose(rings.mean(axis=1), path[1:], atol=1e-12)  # centred
    np.testing.assert_allclose(np.linalg.norm(rings - path[1:, None], axis=2), 1e-3,
                               rtol=1e-9)
    # each ring is normal to the path's local direction
    tang = np.gradient(path[1:], axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    np.testing.assert_allclose(np.einsum("kj,kij->ki", tang, rings - path[1:, None]), 0.0,
                               atol=1e-12)


def test_each_view_has_tubes_a_few_pixels_thick(animated):
    """The EE path drawn in each view is a tube of TUBE_FRACTION of the view's radius around
    the simulated path (about 3 px in an 800 px window; INSET_THICKER times that in the
    inset, a third of the window): visible at cm scale."""
    from uamqp.reports.animate import INSET_THICKER, TUBE_FRACTION, TUBE_SIDES, camera_views

    _, _, _, cmds, fr = animated
    views = camera_views(fr)
    assert set(views) == {"fit_uav", "fit_ee", "inset"}
    for view in ("fit_uav", "fit_ee"):
        assert views[view]["tube_radius_m"] == TUBE_FRACTION * views[view]["radius_m"]
    assert views["inset"]["tube_radius_m"] == INSET_THICKER * views["fit_ee"]["tube_radius_m"]
    for view, v in views.items():
        verts, _ = _geometry(cmds, f"/meshcat/paths/{view}/actual_ee")
        rings = verts.reshape(-1, TUBE_SIDES, 3)
        centres = rings.mean(axis=1)  # on the simulated path (float32 vertices)
        assert _distance_to_polyline(centres, fr.path_ee).max() < 1e-6
        np.testing.assert_allclose(np.linalg.norm(rings - centres[:, None], axis=2),
                                   v["tube_radius_m"], rtol=1e-4, atol=1e-6)
    assert views["fit_ee"]["tube_radius_m"] < 0.5 * views["fit_uav"]["tube_radius_m"]


def _in_view(points: np.ndarray, v: dict) -> np.ndarray:
    target = np.array(v["target"])  # three.js (x, z, -y)
    three = np.column_stack([points[:, 0], points[:, 2], -points[:, 1]])
    return np.linalg.norm(three - target, axis=1) <= v["radius_m"] * (1 + 1e-9)


def test_views_frame_the_robot_and_the_ee_path(animated):
    from uamqp.reports.animate import camera_views

    _, _, _, _, fr = animated
    views = camera_views(fr)
    uav, ee = views["fit_uav"], views["fit_ee"]
    for pts in (fr.path_ee, fr.path_des, fr.joints.reshape(-1, 3), fr.uav[:, :3, 3]):
        assert _in_view(pts, uav).all()
    assert _in_view(fr.path_ee, ee).all() and _in_view(fr.path_des, ee).all()
    span = np.ptp(np.concatenate([fr.path_ee, fr.path_des]), axis=0)
    assert ee["radius_m"] == pytest.approx(max(0.5 * np.linalg.norm(span), 0.01))
    for v in views.values():  # the camera sits outside the framed sphere, looking at it
        eye = np.array(v["position"])
        assert np.linalg.norm(eye - np.array(v["target"])) > v["radius_m"]
    # in the EE view the robot's spheres and rods shrink so as not to hide the path
    assert all(k == [1.0, 1.0, 1.0] for k in uav["scale"].values())
    assert ee["scale"]["/meshcat/ee/ball"][0] < 1.0
    assert set(ee["scale"]) == set(uav["scale"]) >= {"/meshcat/arm/link_ee/rod"}


def test_page_has_its_own_controls_and_names_the_run_once(animated):
    from uamqp.reports.animate import CONTROL_IDS

    _, _, page, _, fr = animated
    for element_id in CONTROL_IDS.values():
        assert page.count(f'id="{element_id}"') == 1
    slider = re.search(r'<input id="uamqp-slider"[^>]*>', page).group(0)
    assert f'max="{float(fr.t[-1]):.6g}"' in slider and 'type="range"' in slider
    assert "Open Controls" not in page.split("<script>")[0]  # no more "two clicks deep"
    panel = page[page.index('<div id="uamqp-panel">'):page.index('<div id="uamqp-controls">')]
    assert panel.count(fr.name) == 1 and panel.count(f"method {fr.method}") == 1
    assert ("robot " in panel) == (fr.robot != fr.name)
