"""Robustness sweeps (issue 11): model mismatch, sweep files, executors, resume, failures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import uamqp.runner as runner_mod
import uamqp.sweeps.execute as execute_mod
from uamqp.cli import main
from uamqp.errors import ScenarioError
from uamqp.runner import run_scenario
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir
from uamqp.sweeps import load_sweep, run_sweep
from uamqp.sweeps.report import TIMING_KEYS, figures_of

PAPER_LINE = shipped_dir() / "paper" / "s6_egj_line.yaml"
ARM7 = shipped_dir() / "spatial" / "arm7_egj_line.yaml"
# 5x faster on a 5x shorter path: the shipped case's joint rates (within their limits)
SHORT = {"trajectory.half_duration_s": 0.5, "trajectory.accel_time_s": 0.1,
         "trajectory.displacement_m": [0.02, 0.012]}


def write_sweep(tmp_path: Path, axes: dict, *, base: Path = PAPER_LINE, name: str = "t",
                short: dict = SHORT, **extra) -> Path:
    doc = {"name": name, "base": str(base), "set": short, "axes": axes, **extra}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


GRID = {"method.name": ["gj", "egj"], "validation.model.ee_payload_kg": [0.0, 0.05]}


def short_scenario(base: Path = PAPER_LINE, validation_model: dict | None = None):
    data = yaml.safe_load(base.read_text())
    tr = data["trajectory"]
    k = 0.5 / tr["half_duration_s"]  # the path shrunk with the time (SHORT): the same rates
    tr.update(half_duration_s=0.5, accel_time_s=0.1,
              displacement_m=[round(k * x, 12) for x in tr["displacement_m"]])
    if validation_model is not None:
        data.setdefault("validation", {})["model"] = validation_model
    return load_scenario(yaml.safe_dump(data))


# ---------------------------------------------------------------------------------------------
# model mismatch


def test_zero_mismatch_reproduces_the_plain_run_exactly():
    plain = run_scenario(short_scenario())
    zero = run_scenario(short_scenario(validation_model={
        "ee_payload_kg": 0.0, "arm_mass_scale": 1.0, "link_mass_scale": {1: 1.0}}))
    for a, b in ((plain.sim.q_base, zero.sim.q_base), (plain.sim.ee, zero.sim.ee),
                 (plain.sim.tau, zero.sim.tau), (plain.sim.theta, zero.sim.theta)):
        assert np.array_equal(a, b)
    assert zero.model_record()["simulated"] == plain.model_record()["nominal"]


def test_zero_mismatch_in_a_sweep_equals_the_plain_run(tmp_path):
    path = write_sweep(tmp_path, {"validation.model.ee_payload_kg": [0.0],
                                  "validation.model.arm_mass_scale": [1.0]})
    sr = run_sweep(path, tmp_path / "out", progress=False, plots=False)
    plain = figures_of(run_scenario(short_scenario()).summary)
    assert figures_of(sr.summaries[0]) == plain


def test_mismatch_changes_the_simulated_robot_only():
    """An unmodelled EE mass: the IK's plan is bit for bit the nominal one, the simulated
    last link carries the mass at the tip (first moment m a + m_p l), and the EE error grows
    with the mass, about linearly (a small static perturbation of the hover)."""
    nominal = run_scenario(short_scenario())
    runs = {m: run_scenario(short_scenario(validation_model={"ee_payload_kg": m}))
            for m in (0.05, 0.1)}
    p_nom = nominal.scenario.uam_params()
    length = p_nom.links[-1].length_m
    for m, run in runs.items():
        assert np.array_equal(run.plan.theta, nominal.plan.theta)
        assert run.robot.total_mass_kg == nominal.robot.total_mass_kg
        rec = run.model_record()
        sim, nom = rec["simulated"], rec["nominal"]
        m_sim, m_nom = sim["link_mass_kg"][-1], nom["link_mass_kg"][-1]
        assert m_sim == pytest.approx(m_nom + m, abs=1e-15)
        assert m_sim * np.linalg.norm(sim["link_com_m"][-1]) == pytest.approx(
            m_nom * np.linalg.norm(nom["link_com_m"][-1]) + m * length, rel=1e-12)
        assert sim["total_mass_kg"] == pytest.approx(p_nom.total_mass_kg + m)
        assert nom["total_mass_kg"] == pytest.approx(p_nom.total_mass_kg, rel=1e-12)
        assert rec["mismatch"] == {"ee_payload_kg": m}
    e0 = nominal.metrics()["max_ee_error_m"]
    e1, e2 = (runs[m].metrics()["max_ee_error_m"] for m in (0.05, 0.1))
    assert e0 < e1 < e2
    assert (e2 - e0) / (e1 - e0) == pytest.approx(2.0, rel=0.1)


def test_spatial_mismatch_scales_the_simulated_arm_only():
    sc = short_scenario(ARM7, {"arm_mass_scale": 1.1, "link_com_offset_m": {0: [0.0, 0.01, 0.0]}})
    nominal = run_scenario(short_scenario(ARM7))
    run = run_scenario(sc)
    assert np.array_equal(run.plan.theta, nominal.plan.theta)
    rec = run.model_record()
    for m_sim, m_nom in zip(rec["simulated"]["link_mass_kg"], rec["nominal"]["link_mass_kg"]):
        assert m_sim == pytest.approx(1.1 * m_nom, rel=1e-12)
    assert rec["nominal"]["link_mass_kg"] == pytest.approx([0.35, 0.30, 0.25, 0.25, 0.15,
                                                             0.12, 0.08])
    assert rec["simulated"]["link_com_m"][0][1] == pytest.approx(
        rec["nominal"]["link_com_m"][0][1] + 0.01)
    assert rec["simulated"]["uav_mass_kg"] == rec["nominal"]["uav_mass_kg"]
    # the heavier, offset arm is not what EGJ balanced: the reaction torque is no longer ~0
    assert (run.metrics()["max_reaction_torque_Nm"]
            > 10 * nominal.metrics()["max_reaction_torque_Nm"])


URDF = Path(__file__).parent / "data" / "urdf" / "uam_fixture.urdf"


def test_urdf_mismatch_scales_offsets_and_adds_the_payload_at_the_ee():
    """On a URDF robot (fixed links merged into their joint's body): link 0's mass and
    inertia x 1.2, the UAV body to 2 kg, link 2's CoM moved 1 cm along z, then 0.1 kg at
    the EE frame: the body's mass grows by 0.1 kg and its first moment by 0.1 kg x p_EE."""
    from uamqp.scenarios.mismatch import simulated_robot

    sc = load_scenario(yaml.safe_dump({
        "name": "u", "model": {"urdf": str(URDF), "ee_frame": "tool"},
        "initial": {"q_rad": [0.3, 0.0, 0.02]},
        "trajectory": {"type": "line", "displacement_m": [0.01, 0.0, 0.01],
                       "half_duration_s": 0.5, "accel_time_s": 0.1},
        "method": {"name": "egj"},
        "validation": {"model": {"link_mass_scale": {0: 1.2}, "uav_mass_kg": 2.0,
                                 "ee_payload_kg": 0.1,
                                 "link_com_offset_m": {2: [0.0, 0.0, 0.01]}}}}))
    robot = sc.build_robot()
    sim = simulated_robot(sc, robot)
    nom, new = robot.model.inertias, sim.model.inertias
    j0, j1, j2 = (a.joint_id for a in robot.arm)
    assert new[j0].mass == pytest.approx(1.2 * nom[j0].mass)
    assert np.allclose(new[j0].inertia, 1.2 * nom[j0].inertia)
    assert new[robot.uav_joint].mass == pytest.approx(2.0)
    assert new[j1] == nom[j1]
    fr = robot.model.frames[robot.ee_frame]
    assert fr.parentJoint == j2
    first = nom[j2].mass * (nom[j2].lever + [0.0, 0.0, 0.01]) + 0.1 * fr.placement.translation
    assert new[j2].mass == pytest.approx(nom[j2].mass + 0.1)
    assert np.allclose(new[j2].mass * new[j2].lever, first, atol=1e-15)
    assert sim.total_mass_kg == pytest.approx(robot.total_mass_kg + 0.2 + 0.2 * 0.2 + 0.1)
    assert sc.build_robot().model.inertias[j0] == nom[j0]  # the IK's model is untouched


def test_a_dotted_axis_reaches_a_mismatch_link_by_index(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, {"validation.model.links.1.mass_kg": [0.9, 1.1]}))
    assert [c.scenario.validation.model.links[1].mass_kg for c in sw.cases] == [0.9, 1.1]
    assert [c.scenario.model.links[1].mass_kg for c in sw.cases] == [1.0, 1.0]


def test_mismatch_fields_the_model_does_not_have_are_rejected():
    with pytest.raises(ScenarioError) as e:
        short_scenario(ARM7, {"links": {0: {"mass_kg": 0.4}}, "link_mass_scale": {9: 1.1}})
    keys = [k for k, _ in e.value.problems]
    assert "validation.model.links" in keys
    with pytest.raises(ScenarioError) as e:
        short_scenario(validation_model={"link_mass_scale": {3: 1.1}})
    assert [k for k, _ in e.value.problems] == ["validation.model.link_mass_scale.3"]


# ---------------------------------------------------------------------------------------------
# sweep files


@pytest.mark.parametrize("axes, key", [
    ({"model.links.1.mas_kg": [1.0]}, "axes.model.links.1.mas_kg"),
    ({"model.uav_mass_kg": ["heavy"]}, "axes.model.uav_mass_kg"),
    ({"model.uav_mass_kg": []}, "axes.model.uav_mass_kg"),
    ({"model.links.7.mass_kg": [1.0]}, "axes.model.links.7.mass_kg"),
    ({"validation.model.ee_payload_kg": {"start": 0.0, "stop": -1.0, "num": 3}},
     "axes.validation.model.ee_payload_kg"),
    ({"method.name": ["egj", "gjj"]}, "axes.method.name"),
    ({"model.uav_mass_kg": {"distribution": "normal", "mean": 4.2, "std": 0.0}},
     "axes.model.uav_mass_kg.std"),
])
def test_a_bad_axis_is_rejected_before_anything_runs(tmp_path, monkeypatch, axes, key):
    def never(*a, **k):
        raise AssertionError("a case ran")

    monkeypatch.setattr(execute_mod, "run_scenario", never)
    path = write_sweep(tmp_path, {"method.name": ["egj"], **axes} if "method.name" not in axes
                       else axes, samples=None)
    with pytest.raises(ScenarioError) as e:
        run_sweep(path, tmp_path / "out", progress=False)
    assert key in [k for k, _ in e.value.problems], e.value.problems
    assert not (tmp_path / "out").exists()


def test_every_problem_names_the_case(tmp_path):
    path = write_sweep(tmp_path, {"model.uav_mass_kg": [4.2, -1.0]})
    with pytest.raises(ScenarioError) as e:
        load_sweep(path)
    (key, msg), = e.value.problems
    assert key == "axes.model.uav_mass_kg" and "case 1: model.uav_mass_kg = -1.0" in msg


def test_monte_carlo_draws_are_seeded_and_shared_by_the_grid(tmp_path):
    axes = {"method.name": ["gj", "egj"],
            "validation.model.arm_mass_scale": {"distribution": "normal", "mean": 1.0,
                                                "std": 0.05}}
    a = load_sweep(write_sweep(tmp_path, axes, samples=4, seed=7))
    b = load_sweep(write_sweep(tmp_path, axes, samples=4, seed=7, name="u"))
    c = load_sweep(write_sweep(tmp_path, axes, samples=4, seed=8, name="v"))
    key = "validation.model.arm_mass_scale"
    va = [x.values[key] for x in a.cases]
    assert len(a.cases) == 8 and va == [x.values[key] for x in b.cases]
    assert va[:4] == va[4:]  # gj and egj see the same model errors
    assert va != [x.values[key] for x in c.cases]
    assert [x.scenario.validation.model.arm_mass_scale for x in a.cases] == va


def test_samples_required_exactly_with_a_distribution(tmp_path):
    with pytest.raises(ScenarioError, match="samples"):
        load_sweep(write_sweep(tmp_path, {"model.uav_mass_kg": {
            "distribution": "uniform", "low": 4.0, "high": 4.4}}))
    with pytest.raises(ScenarioError, match="samples"):
        load_sweep(write_sweep(tmp_path, {"model.uav_mass_kg": [4.2]}, samples=3))


@pytest.mark.parametrize("name", sorted(p.stem for p in (shipped_dir() / "sweeps").glob(
    "*.yaml")))
def test_the_shipped_sweeps_validate(name):
    sw = load_sweep(shipped_dir() / "sweeps" / f"{name}.yaml")
    assert len(sw.cases) >= 4
    assert len({c.digest for c in sw.cases}) == len(sw.cases)


# ---------------------------------------------------------------------------------------------
# execution


@pytest.fixture
def dask_client():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_local_processes_and_dask_give_identical_tables(tmp_path, dask_client):
    path = write_sweep(tmp_path, GRID)
    a = run_sweep(path, tmp_path / "a", progress=False, plots=False)
    run_sweep(path, tmp_path / "b", jobs=2, progress=False, plots=False)
    c = run_sweep(path, tmp_path / "c", client=dask_client, progress=False, plots=False)
    text = (tmp_path / "a" / "sweep.csv").read_text()
    assert text == (tmp_path / "b" / "sweep.csv").read_text()
    assert text == (tmp_path / "c" / "sweep.csv").read_text()
    assert c.executor == "dask" and a.executor == "in-process"
    head = text.splitlines()[0].split(",")
    assert head[:6] == ["case", "digest", "method.name", "validation.model.ee_payload_kg",
                        "status", "message"]
    assert not TIMING_KEYS & set(head) and "max_ee_error_m" in head
    assert len(text.splitlines()) == 5


def test_an_interrupted_sweep_resumes_without_recomputing(tmp_path, monkeypatch):
    path = write_sweep(tmp_path, GRID)
    real = execute_mod.run_case
    calls: list[str] = []

    def interrupted(sc, *a):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(sc.digest())
        return real(sc, *a)

    monkeypatch.setattr(execute_mod, "run_case", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(path, tmp_path / "out", progress=False, plots=False)
    first = list(calls)
    done = {d: (tmp_path / "out" / "cases" / d / "summary.json").stat().st_mtime_ns
            for d in first}
    calls.clear()
    monkeypatch.setattr(execute_mod, "run_case", lambda sc, *a: (calls.append(sc.digest()),
                                                                  real(sc, *a))[1])
    sr = run_sweep(path, tmp_path / "out", progress=False, plots=False)
    assert len(calls) == 2 and not set(calls) & set(first)
    assert sr.skipped.count(True) == 2
    for d, t in done.items():
        assert (tmp_path / "out" / "cases" / d / "summary.json").stat().st_mtime_ns == t
    monkeypatch.setattr(execute_mod, "run_case", real)
    run_sweep(path, tmp_path / "fresh", progress=False, plots=False)
    assert ((tmp_path / "out" / "sweep.csv").read_text()
            == (tmp_path / "fresh" / "sweep.csv").read_text())


def test_a_failing_case_is_recorded_and_the_others_complete(tmp_path, monkeypatch):
    real = runner_mod.run_scenario

    def flaky(sc, **kw):
        mm = sc.validation.model
        if sc.method.name == "gj" and mm is not None and mm.ee_payload_kg == 0.05:
            raise RuntimeError("solver crashed")
        return real(sc, **kw)

    monkeypatch.setattr(execute_mod, "run_scenario", flaky)
    path = write_sweep(tmp_path, GRID)
    sr = run_sweep(path, tmp_path / "out", progress=False, plots=False)
    statuses = [s["status"] for s in sr.summaries]
    assert statuses == ["completed", "error", "completed", "completed"]
    bad = sr.sweep.cases[1]
    rec = json.loads((tmp_path / "out" / "cases" / bad.digest / "summary.json").read_text())
    assert rec["message"] == "RuntimeError: solver crashed"
    assert "solver crashed" in (tmp_path / "out" / "cases" / bad.digest /
                                "traceback.txt").read_text()
    row = (tmp_path / "out" / "sweep.csv").read_text().splitlines()[2]
    assert ",error,RuntimeError: solver crashed," in row
    # the recorded failure is kept on resume, and run again on request
    monkeypatch.setattr(execute_mod, "run_scenario", real)
    again = run_sweep(path, tmp_path / "out", progress=False, plots=False)
    assert again.summaries[1]["status"] == "error" and all(again.skipped)
    retried = run_sweep(path, tmp_path / "out", progress=False, plots=False,
                        retry_failed=True)
    assert retried.summaries[1]["status"] == "completed" and retried.skipped.count(False) == 1


def test_cli_writes_table_json_and_plots(tmp_path, capsys):
    path = write_sweep(tmp_path, {
        "method.name": ["egj"],
        "validation.model.arm_mass_scale": [0.95, 1.05],
        "validation.model.ee_payload_kg": [0.0, 0.05]})
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    assert "4 cases (0 skipped, 0 failed" in capsys.readouterr().out
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["n_cases"] == 4 and doc["timing"]["cases_run"] == 4
    assert doc["axes"]["validation.model.ee_payload_kg"] == [0.0, 0.05]
    names = {p.name for p in out.iterdir()}
    assert "max_ee_error_m_vs_validation_model_arm_mass_scale.png" in names
    assert "max_reaction_torque_Nm_heatmap.png" in names
    assert "| 0.95 |" in (out / "sweep.md").read_text()
    # a second run skips every case and rewrites the same table
    before = (out / "sweep.csv").read_text()
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    assert "4 cases (4 skipped" in capsys.readouterr().out
    assert (out / "sweep.csv").read_text() == before


def test_cli_monte_carlo_plots_distributions(tmp_path):
    path = write_sweep(tmp_path, {"method.name": ["egj"], "validation.model.uav_mass_kg": {
        "distribution": "uniform", "low": 4.0, "high": 4.4}}, samples=3, seed=1)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    assert (out / "max_ee_error_m_distribution.png").is_file()
    head = (out / "sweep.csv").read_text().splitlines()[0].split(",")
    assert head[2:5] == ["method.name", "validation.model.uav_mass_kg", "sample"]


def test_cli_rejects_a_bad_sweep_with_one_error(tmp_path, capsys):
    path = write_sweep(tmp_path, {"model.uav_mass_kg": []})
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "axes.model.uav_mass_kg: an empty list" in err
