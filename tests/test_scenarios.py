
import numpy as np
import pytest
import yaml

from uamqp.core.methods import ExactOptions
from uamqp.core.planner import PlanOptions
from uamqp.errors import ScenarioError
from uamqp.hover_pid import HoverPidParams
from uamqp.payload import PayloadParams
from uamqp.robot.table1 import UamParams
from uamqp.scenarios import Scenario, load_scenario
from uamqp.scenarios.shipped import shipped_dir
from uamqp.simulation.validation import SimulationSettings
from uamqp.trajectories import CircleTrajectory, LineTrajectory, LoadPickingTrajectory

PAPER_DIR = shipped_dir() / "paper"
PAPER_FILES = sorted(PAPER_DIR.glob("*.yaml"))
METHODS = {"trolley", "gj", "egj"}

EXPECTED = {  # name: (n_joints, method, trajectory type, validation mode, last joint)
    "s4_trolley_ideal": (2, "trolley", "line", "ideal", -1.3899),
    "s4_trolley_pid": (2, "trolley", "line", "pid", -1.3899),
    "s5_gj2_line": (2, "gj", "line", "pid", -1.3899),
    "s5_gj3_line": (3, "gj", "line", "pid", 1.0273),
    "s5_gj3_circle": (3, "gj", "circle", "pid", -1.9045),
    "s6_egj_line": (3, "egj", "line", "pid", 1.0273),
    "s6_egj_circle": (3, "egj", "circle", "pid", -1.9045),
    "s7_gj_load": (3, "gj", "load_picking", "pid", -2.5333),
    "s7_egj_load": (3, "egj", "load_picking", "pid", -2.5333),
}

MINIMAL = """\
name: t
model: {n_joints: 2}
initial: {q_rad: [0.3]}
trajectory: {type: line}
method: {name: gj}
"""


def problems_of(text, **kwargs):
    with pytest.raises(ScenarioError) as info:
        load_scenario(text, **kwargs)
    return info.value.problems


def keys_of(text, **kwargs):
    return [key for key, _ in problems_of(text, **kwargs)]


# --------------------------------------------------------------------------- paper scenarios


def test_all_nine_paper_scenarios_present():
    assert sorted(p.stem for p in PAPER_FILES) == sorted(EXPECTED)


@pytest.mark.parametrize("path", PAPER_FILES, ids=lambda p: p.stem)
def test_paper_scenario_loads_and_builds(path):
    s = load_scenario(path, methods=METHODS)
    assert s.name == path.stem
    n, method, traj, mode, last = EXPECTED[s.name]
    assert s.model.n_joints == n
    assert s.method.name == method
    assert s.trajectory.type == traj
    assert s.validation.mode == mode
    assert s.description and s.paper is not None and s.paper.section and s.paper.figures

    params = s.uam_params()
    assert isinstance(params, UamParams) and params.n_joints == n
    assert params == UamParams.table1(n)
    assert s.hover_params() == HoverPidParams()
    assert s.plan_options() == PlanOptions()
    assert s.simulation_settings() == SimulationSettings(mode=mode)
    assert s.exact_options() == ExactOptions()

    start = np.array([0.2, 0.0, -0.3])
    tr = s.build_trajectory(start)
    np.testing.assert_allclose(tr.sample(0.0).p, start)
    if traj == "load_picking":
        assert isinstance(tr.planar, LoadPickingTrajectory)
        assert s.payload_params() == PayloadParams()
        assert tr.grasp_time_s == 1.6
        assert tr.planar.lift_m == pytest.approx(0.2 * 9.81 / 200.0)
        assert tr.duration_s == 12.0
    else:
        assert s.payload_params() is None
        assert isinstance(tr.planar, LineTrajectory if traj == "line" else CircleTrajectory)
        assert tr.duration_s == 5.0

    q = s.initial_theta(s.build_robot())
    assert q.shape == (n,)
    np.testing.assert_allclose(q[:-1], s.initial.q_rad)
    assert q[-1] == pytest.approx(last, abs=1e-4)


@pytest.mark.parametrize("path", PAPER_FILES, ids=lambda p: p.stem)
def test_resolved_round_trips(path):
    s = load_scenario(path, methods=METHODS)
    resolved = s.resolved()
    again = load_scenario(yaml.safe_dump(resolved, sort_keys=False), methods=METHODS)
    assert again == s
    assert again.resolved() == resolved
    assert again.digest() == s.digest()
    assert len(s.digest()) == 12 and int(s.digest(), 16) >= 0


def test_paper_figures_filled():
    s = load_scenario(PAPER_DIR / "s5_gj3_line.yaml")
    assert s.paper.max_ee_error_m == 4e-5
    assert s.paper.computation_time_s == 3.96
    s = load_scenario(PAPER_DIR / "s7_egj_load.yaml")
    assert s.paper.max_reaction_torque_Nm == 1.5e-3
    assert s.paper.max_base_phi_rad == 5e-5


def test_digests_differ_between_scenarios():
    digests = {load_scenario(p).digest() for p in PAPER_FILES}
    assert len(digests) == len(PAPER_FILES)


# --------------------------------------------------------------------------- defaults


def test_minimal_scenario_gets_paper_defaults():
    s = load_scenario(MINIMAL)
    r = s.resolved()
    assert r["model"]["uav_mass_kg"] == 4.2
    assert len(r["model"]["links"]) == 2 and r["model"]["links"][1]["mass_kg"] == 1.0
    assert r["trajectory"] == {"type": "line", "displacement_m": [0.1, 0.06],
                               "half_duration_s": 2.5, "accel_time_s": 0.4}
    assert r["hover_pid"]["z"] == {"kp": 37.0, "kd": 18.0, "ki": 8.0}
    assert r["hover_pid"]["phi"] == {"kp": 40.0, "kd": 3.0, "ki": 35.0}
    assert r["ik"] == {"dt_s": 1e-3, "integrator": "euler", "ee_feedback_gain_per_s": 0.0,
                       "loop": "open"}
    assert r["validation"] == {"mode": "pid", "dt_s": 1e-3}
    assert r["method"] == {"name": "gj", "singular_condition": 1e8, "options": {}}
    assert r["payload"] is None and r["paper"] is None
    assert r["output"] == {"plots": True, "strobe_frames": 10}
    # omitted links and explicit default links are the same scenario
    explicit = MINIMAL.replace("{n_joints: 2}", "{n_joints: 2, links: [{}, {mass_kg: 1.0}]}")
    assert load_scenario(explicit) == s
    assert load_scenario(explicit).digest() == s.digest()


def test_partial_gains_keep_the_axis_defaults():
    s = load_scenario(MINIMAL + "hover_pid: {phi: {kp: 50}}\n")
    h = s.hover_params()
    assert (h.phi.kp, h.phi.kd, h.phi.ki) == (50.0, 3.0, 35.0)
    assert (h.z.kp, h.z.kd, h.z.ki) == (37.0, 18.0, 8.0)


def test_custom_links_and_full_initial_q():
    text = """\
name: custom
model:
  n_joints: 2
  links: [{mass_kg: 0.5, length_m: 0.2}, {}]
initial: {q_rad: [0.1, -0.2], solve_last_for_balance: false}
trajectory: {type: circle, diameter_m: 0.05}
method: {name: qp_osqp, options: {w_torque: 10.0, backend: osqp}}
ik: {dt_s: 2.0e-3, integrator: heun}
"""
    s = load_scenario(text)
    p = s.uam_params()
    assert p.links[0].mass_kg == 0.5 and p.links[0].length_m == 0.2
    assert p.links[1].mass_kg == 1.0
    np.testing.assert_allclose(s.initial_theta(s.build_robot()), [0.1, -0.2])
    assert s.method.options == {"w_torque": 10.0, "backend": "osqp"}
    assert s.plan_options() == PlanOptions(dt_s=2e-3, integrator="heun")
    assert s.build_trajectory(np.zeros(3)).planar.diameter == 0.05


def test_path_and_text_give_the_same_scenario():
    path = PAPER_DIR / "s5_gj2_line.yaml"
    assert load_scenario(path) == load_scenario(path.read_text())


def test_scenario_is_frozen():
    s = load_scenario(MINIMAL)
    with pytest.raises(Exception):  # noqa: B017 (pydantic's frozen-instance error)
        s.name = "other"


def test_direct_model_validate_works():
    data = yaml.safe_load(MINIMAL)
    assert Scenario.model_validate(data) == load_scenario(MINIMAL)


# --------------------------------------------------------------------------- bad files


def test_unknown_top_level_key():
    problems = problems_of(MINIMAL + "bogus: 1\n")
    assert [k for k, _ in problems] == ["bogus"]
    assert "unknown key 'bogus'" in problems[0][1]
    assert "allowed keys" in problems[0][1]


def test_unknown_nested_key_suggests_the_right_one():
    problems = problems_of(MINIMAL + "ik: {dtt_s: 1.0e-3}\n")
    assert [k for k, _ in problems] == ["ik.dtt_s"]
    assert "did you mean 'dt_s'" in problems[0][1]


def test_unknown_key_inside_the_trajectory_union():
    assert keys_of(MINIMAL.replace("{type: line}", "{type: line, diameter_m: 0.1}")) == [
        "trajectory.diameter_m"]


def test_wrong_type():
    problems = problems_of(MINIMAL + "ik: {dt_s: fast}\n")
    assert [k for k, _ in problems] == ["ik.dt_s"]
    assert "'fast'" in problems[0][1]


def test_boolean_is_not_a_number():
    assert keys_of(MINIMAL + "ik: {dt_s: true}\n") == ["ik.dt_s"]


def test_non_finite_rejected():
    assert keys_of(MINIMAL + "hover_pid: {z: {kp: .inf}}\n") == ["hover_pid.z.kp"]
    assert keys_of(MINIMAL.replace("[0.3]", "[.nan]")) == ["initial.q_rad.0"]
    text = MINIMAL.replace("name: gj}", "name: qp, options: {w: [1.0, {a: .inf}]}}")
    assert keys_of(text) == ["method.options.w.1.a"]


def test_wrong_length_of_initial_q():
    problems = problems_of(MINIMAL.replace("[0.3]", "[0.3, 0.2]"))
    assert [k for k, _ in problems] == ["initial.q_rad"]
    assert "needs 1" in problems[0][1]
    no_solve = MINIMAL.replace("{q_rad: [0.3]}", "{q_rad: [0.3], solve_last_for_balance: false}")
    assert keys_of(no_solve) == ["initial.q_rad"]


def test_unknown_method_lists_the_allowed_names():
    text = MINIMAL.replace("name: gj}", "name: gjx}")
    problems = problems_of(text, methods=METHODS)
    assert [k for k, _ in problems] == ["method.name"]
    assert "egj, gj, trolley" in problems[0][1]
    assert load_scenario(text).method.name == "gjx"  # no registry: any name


@pytest.mark.parametrize("section, key", [("ik", "ik.dt_s"), ("validation", "validation.dt_s")])
@pytest.mark.parametrize("dt", ["0", "-1.0e-3"])
def test_dt_must_be_positive(section, key, dt):
    problems = problems_of(MINIMAL + f"{section}: {{dt_s: {dt}}}\n")
    assert [k for k, _ in problems] == [key]
    assert "greater than 0" in problems[0][1]


def test_dt_upper_bounds():
    assert keys_of(MINIMAL + "ik: {dt_s: 0.5}\n") == ["ik.dt_s"]
    assert keys_of(MINIMAL + "validation: {dt_s: 0.05}\n") == ["validation.dt_s"]


def test_negative_link_mass():
    text = MINIMAL.replace("{n_joints: 2}", "{n_joints: 2, links: [{mass_kg: -1.0}, {}]}")
    problems = problems_of(text)
    assert [k for k, _ in problems] == ["model.links.0.mass_kg"]
    assert "-1.0" in problems[0][1]


def test_links_length_mismatch():
    text = MINIMAL.replace("{n_joints: 2}", "{n_joints: 2, links: [{}, {}, {}]}")
    problems = problems_of(text)
    assert [k for k, _ in problems] == ["model.links"]
    assert "3 links" in problems[0][1] and "n_joints = 2" in problems[0][1]


def test_payload_without_load_picking():
    problems = problems_of(MINIMAL + "payload: {mass_kg: 0.2}\n")
    assert [k for k, _ in problems] == ["payload"]
    assert "load_picking" in problems[0][1]


def test_load_picking_without_payload():
    text = MINIMAL.replace("{type: line}", "{type: load_picking}")
    assert keys_of(text) == ["payload"]
    assert load_scenario(text + "payload: {}\n").payload_params() == PayloadParams()


def test_grasp_outside_the_rest():
    text = MINIMAL.replace("{type: line}", "{type: load_picking}")
    assert keys_of(text + "payload: {grasp_time_s: 3.0}\n") == ["payload.grasp_time_s"]


def test_payload_too_heavy_for_the_return_leg_is_a_library_error():
    text = MINIMAL.replace("{type: line}", "{type: load_picking}")
    problems = problems_of(text + "payload: {mass_kg: 5.0}\n")
    assert [k for k, _ in problems] == ["payload"]
    assert "m_c g / k_S" in problems[0][1]


def test_inconsistent_durations():
    assert keys_of(MINIMAL.replace("{type: line}", "{type: line, accel_time_s: 2.0}")) == [
        "trajectory.accel_time_s"]
    bad = "{type: load_picking, contact_free_s: 2.1, end_s: 2.5}"
    keys = keys_of(MINIMAL.replace("{type: line}", bad) + "payload: {}\n")
    assert keys == ["trajectory.contact_free_s", "trajectory.end_s"]


def test_wrong_trajectory_length_and_type():
    assert keys_of(MINIMAL.replace("{type: line}", "{type: line, displacement_m: [1, 2, 3]}")
                   ) == ["trajectory.displacement_m"]
    problems = problems_of(MINIMAL.replace("{type: line}", "{type: spiral}"))
    assert [k for k, _ in problems] == ["trajectory.type"]
    assert "'line', 'circle', 'load_picking'" in problems[0][1]
    assert keys_of(MINIMAL.replace("{type: line}", "{}")) == ["trajectory.type"]


def test_missing_required_sections():
    keys = keys_of("name: t\n")
    assert keys == ["initial", "trajectory", "method"]


def test_bad_name_and_enum():
    assert keys_of(MINIMAL.replace("name: t", "name: Bad Name")) == ["name"]
    assert keys_of(MINIMAL + "ik: {integrator: rk4}\n") == ["ik.integrator"]
    assert keys_of(MINIMAL + "validation: {mode: adams}\n") == ["validation.mode"]


def test_initial_q_outside_limits_and_unbalanceable():
    assert keys_of(MINIMAL.replace("[0.3]", "[3.0]")) == ["initial.q_rad.0"]
    three = MINIMAL.replace("n_joints: 2", "n_joints: 3").replace("[0.3]", "[0.3, 0.5]")
    problems = problems_of(three)
    assert [k for k, _ in problems] == ["initial.q_rad"]
    assert "balances" in problems[0][1]


def test_several_problems_reported_at_once():
    text = MINIMAL.replace("name: gj}", "name: nope}") + "ik: {dt_s: 0}\nbogus: 1\n"
    assert set(keys_of(text, methods=METHODS)) == {"method.name", "ik.dt_s", "bogus"}


def test_yaml_syntax_error_has_line_and_column():
    with pytest.raises(ScenarioError) as info:
        load_scenario("name: t\ninitial: {q_rad: [0.3\n", source="broken.yaml")
    err = info.value
    assert err.path == "broken.yaml"
    [(key, msg)] = err.problems
    assert key == "<yaml>"
    assert "line 3" in msg and "column" in msg


def test_duplicate_keys_rejected():
    problems = problems_of(MINIMAL + "name: u\n")
    assert problems[0][0] == "<yaml>"
    assert "duplicate key 'name'" in problems[0][1]


@pytest.mark.parametrize("text", ["- a\n- b\n", "just text\n", "", "42\n"])
def test_non_mapping_top_level(text):
    problems = problems_of(text)
    assert [k for k, _ in problems] == ["<root>"]
    assert "mapping" in problems[0][1]


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "nope.yaml")
    assert info.value.problems[0][0] == "<file>"


def test_error_message_names_file_and_keys(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(MINIMAL + "ik: {dtt_s: 1}\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.path == str(path)
    assert "ik.dtt_s" in str(info.value) and str(path) in str(info.value)
