"""Issue 10, "Nothing lost, nothing hidden": one test per defect, numbered as in the issue."""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from paper_paths import SHORT

from uamqp.cli import main
from uamqp.errors import ScenarioError
from uamqp.methods import known_method_names
from uamqp.scenarios import load_scenario


def problems(text: str) -> dict[str, str]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(text, methods=known_method_names())
    return dict(info.value.problems)


def write(tmp_path: Path, text: str, name: str = "sc.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def alias_bomb(levels: int) -> str:
    """``levels`` nested anchors of nine aliases each: 9**levels values once expanded."""
    lines = ['a0: &a0 ["x","x","x","x","x","x","x","x","x"]']
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- defect 1


def test_1_alias_bomb_is_rejected_before_it_is_expanded():
    from uamqp.scenarios.loader import MAX_YAML_NODES

    p = problems(alias_bomb(9) + SHORT)
    assert list(p) == ["<yaml>"]
    assert f"more than {MAX_YAML_NODES} values" in p["<yaml>"] and "alias" in p["<yaml>"]


def test_1_unknown_key_message_never_renders_a_large_value():
    from uamqp.scenarios.loader import _short

    rendered = []

    class Item:
        def __repr__(self) -> str:
            rendered.append(1)
            return "item"

    text = _short({"k": [Item()] * 10_000})
    assert text.startswith("{'k': [item, item") and text.endswith("...") and len(text) == 80
    assert len(rendered) < 20  # only what the message shows is rendered
    p = problems(alias_bomb(5) + SHORT)  # 59 049 values: allowed, but unknown keys
    assert set(p) == {f"a{i}" for i in range(5)}
    assert all(len(msg) < 400 for msg in p.values())


def test_1_recursive_alias_is_an_error():
    p = problems("loop: &l [*l]\n" + SHORT)
    assert "refers to itself" in p["<yaml>"]


@pytest.mark.parametrize("prefix", ["deep: " + "[" * 5000 + "]" * 5000 + "\n",
                                    "deep: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n"])
def test_1_deep_nesting_is_an_error_not_a_recursion_error(prefix):
    p = problems(prefix + SHORT)
    assert list(p) == ["<yaml>"] and "nested more than 50 levels" in p["<yaml>"]


# ------------------------------------------------------------------------------- defect 2


def test_2_n_joints_is_bounded_at_load_time():
    q = ", ".join(["0.1"] * 9999)
    text = SHORT.replace("model: {n_joints: 3}", "model: {n_joints: 10000}").replace(
        "q_rad: [0.6, -1.7333]", f"q_rad: [{q}]")
    p = problems(text)
    assert "less than or equal to 10" in p["model.n_joints"]


def test_2_run_size_is_bounded():
    text = SHORT.replace("method: {name: egj}", "method: {name: egj}\n"
                         "validation: {dt_s: 1.0e-9}\nik: {dt_s: 1.0e-9}")
    p = problems(text)
    assert "at most 500000" in p["validation.dt_s"] and "at most 500000" in p["ik.dt_s"]


# ------------------------------------------------------------------------------ defect 12


@pytest.mark.parametrize("old,new,key", [
    ("model: {n_joints: 3}", "model: {n_joints: 3, uav_mass_kg: 1.0e308}", "model.uav_mass_kg"),
    ("model: {n_joints: 3}", "model: {n_joints: 3, links: [{}, {length_m: 1.0e308}, {}]}",
     "model.links.1.length_m"),
    ("model: {n_joints: 3}", "model: {n_joints: 3, gravity_mps2: 1.0e308}",
     "model.gravity_mps2"),
    ("half_duration_s: 0.3", "half_duration_s: 1.0e308", "trajectory.half_duration_s"),
    ("displacement_m: [0.02, 0.01]", "displacement_m: [1.0e308, 0.01]",
     "trajectory.displacement_m.0"),
])
def test_12_huge_values_name_their_own_field(old, new, key):
    p = problems(SHORT.replace(old, new))
    assert list(p) == [key]
    assert "less than or equal to" in p[key]


def test_12_huge_method_options_name_their_own_field():
    p = problems(SHORT.replace("method: {name: egj}",
                               "method: {name: qp-proxqp, options: {torque_weight: 1e308}}"))
    assert list(p) == ["method.options.torque_weight"]
    assert "[0, 1e12]" in p["method.options.torque_weight"]


def test_12_exponent_without_a_dot_is_a_number_everywhere():
    sc = load_scenario(SHORT.replace("method: {name: egj}",
                                     "method: {name: qp-proxqp, options: {tau_max_Nm: 1e-3}}\n"
                                     "ik: {dt_s: 1e-3}\nvalidation: {dt_s: 5e-4}"),
                       methods=known_method_names())
    assert sc.ik.dt_s == 1e-3 and sc.validation.dt_s == 5e-4
    assert sc.method.options == {"tau_max_Nm": 1e-3}


def test_12_yaml_1_2_scalars_off_is_a_string_where_a_string_is_expected():
    sc = load_scenario(SHORT.replace("method: {name: egj}",
                                     "method: {name: qp-proxqp, options: {torque_mode: off}}")
                       .replace("plots: false", "plots: no"), methods=known_method_names())
    assert sc.method.options == {"torque_mode": "off"} and sc.output.plots is False


def one_error_line(capsys) -> str:
    """The CLI's stderr: exactly one ``uamqp: error:`` line, no traceback."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uamqp: error: "), err
    return err[0]




# ------------------------------------------------------------------------------- defect 3


@pytest.mark.parametrize("method", ["egj", "gj"])
def test_3_options_an_exact_method_does_not_take_are_an_error(method):
    p = problems(SHORT.replace("method: {name: egj}",
                               f'method: {{name: {method}, options: {{torque_mode: "off"}}}}'))
    assert list(p) == ["method.options.torque_mode"]
    assert f"method {method!r} takes none" in p["method.options.torque_mode"]


def test_3_qp_options_are_checked_at_load_time():
    p = problems(SHORT.replace("method: {name: egj}",
                               "method: {name: qp-proxqp, options: {torque_mod: hard}}"))
    assert list(p) == ["method.options.torque_mod"]


def test_3_bench_method_spec_options_are_checked(tmp_path, capsys, no_run):
    sc = write(tmp_path, SHORT)
    out = tmp_path / "bench"
    rc = main(["bench", str(sc), "--methods", "egj:torque_mode=off", "--out", str(out),
               "--doc", "", "--quiet"])
    assert rc == 2
    assert "method.options.torque_mode" in one_error_line(capsys)
    assert not out.exists()


# ------------------------------------------------------------------------------- defect 4


def _bad_outs(tmp_path: Path) -> list[tuple[Path, str]]:
    f = tmp_path / "a_file"
    f.write_text("x")
    return [(f, "it is an existing file, not a folder"),
            (f / "sub", f"{str(f)!r} is a file, not a folder")]


@pytest.mark.parametrize("command", ["run", "compare", "bench", "reproduce"])
def test_4_bad_out_is_one_line_before_any_computation(command, tmp_path, capsys, no_run,
                                                      monkeypatch):
    import uamqp.reports.reproduction

    monkeypatch.setattr(uamqp.reports.reproduction, "_run_case", lambda *a: 1 / 0)
    sc = write(tmp_path, SHORT)
    argv = {"run": ["run", str(sc), "--quiet"],
            "compare": ["compare", str(sc), "--methods", "egj"],
            "bench": ["bench", str(sc), "--methods", "egj", "--doc", "", "--quiet"],
            "reproduce": ["reproduce", "--doc", str(tmp_path / "r.md"), "--quiet"]}[command]
    for out, reason in _bad_outs(tmp_path):
        assert main([*argv, "--out", str(out)]) == 2
        assert f"cannot write {str(out)!r}: {reason}" in one_error_line(capsys)


def test_4_doc_and_plot_paths_are_checked_too(tmp_path, capsys, no_run):
    sc = write(tmp_path, SHORT)
    (tmp_path / "a_file").write_text("x")
    bad = str(tmp_path / "a_file" / "bench.md")
    assert main(["bench", str(sc), "--methods", "egj", "--out", str(tmp_path / "b"),
                 "--doc", bad, "--quiet"]) == 2
    assert f"cannot write {bad!r}" in one_error_line(capsys)
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--doc", bad, "--quiet"]) == 2
    assert f"cannot write {bad!r}" in one_error_line(capsys)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root may write into a read-only folder")
def test_4_read_only_parent(tmp_path, capsys, no_run):
    sc = write(tmp_path, SHORT)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert main(["run", str(sc), "--out", str(ro / "x"), "--quiet"]) == 2
        assert "no permission to write in" in one_error_line(capsys)
    finally:
        ro.chmod(0o755)


def test_4_no_write_permission_is_named(tmp_path, capsys, no_run, monkeypatch):
    import uamqp.reports.output as output

    monkeypatch.setattr(output.os, "access", lambda path, mode: False)
    sc = write(tmp_path, SHORT)
    assert main(["run", str(sc), "--out", str(tmp_path / "x"), "--quiet"]) == 2
    assert f"no permission to write in {str(tmp_path)!r}" in one_error_line(capsys)


# ------------------------------------------------------------------------------- defect 5


@pytest.mark.parametrize("loop", ["open", "closed"])
def test_5_singular_first_step_is_a_named_status_in_both_loops(loop, tmp_path, capsys):
    sc = write(tmp_path, SHORT.replace("q_rad: [0.6, -1.7333]", "q_rad: [0.0, 0.0]")
               + f"ik: {{loop: {loop}}}\n")
    out = tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out), "--quiet"]) == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "singular" and s["step_status_counts"] == {"singular": 1}
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) >= 2  # the header and at least the initial state
    assert "singular" in capsys.readouterr().out


# ------------------------------------------------------------------------------- defect 6


def test_6_a_rerun_replaces_the_whole_folder(tmp_path):
    sc = write(tmp_path, SHORT.replace("plots: false", "plots: true, strobe_frames: 3"))
    out = tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out), "--quiet"]) == 0
    assert (out / "strobe.png").is_file() and (out / "steps.csv").is_file()
    closed = write(tmp_path, SHORT + "ik: {loop: closed}\n", "closed.yaml")
    assert main(["run", str(closed), "--out", str(out), "--quiet", "--no-plots"]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {".uamqp-results", "trajectory.csv", "summary.json", "scenario.yaml"}
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_6_compare_folder_holds_one_comparison(tmp_path, capsys):
    sc = write(tmp_path, SHORT)
    out = tmp_path / "cmp"
    assert main(["compare", str(sc), "--methods", "egj,gj", "--out", str(out)]) == 0
    assert (out / "gj" / "summary.json").is_file()
    assert main(["compare", str(sc), "--methods", "egj,qp-nosuch", "--out", str(out)]) == 2
    assert (out / "gj").is_dir()  # a usage error leaves the earlier comparison untouched
    assert main(["compare", str(sc), "--methods", "egj", "--out", str(out)]) == 0
    assert not (out / "gj").exists()
    assert list(json.loads((out / "comparison.json").read_text())["methods"]) == ["egj"]


def test_6_a_crash_leaves_the_earlier_folder_untouched(tmp_path, monkeypatch):
    import uamqp.reports.results as results

    sc = write(tmp_path, SHORT)
    out = tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    monkeypatch.setattr(results, "scenario_yaml", lambda *a: 1 / 0)  # after trajectory.csv
    with pytest.raises(ZeroDivisionError):
        main(["run", str(sc), "--out", str(out), "--quiet"])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "sc.yaml"]


def test_6_refuses_to_replace_a_folder_uamqp_did_not_write(tmp_path, capsys, no_run):
    sc = write(tmp_path, SHORT)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    assert main(["run", str(sc), "--out", str(mine), "--quiet"]) == 2
    assert "a folder that uamqp did not write" in one_error_line(capsys)
    assert (mine / "thesis.tex").read_text() == "precious"


# ------------------------------------------------------------------------------- defect 7


@pytest.mark.parametrize("methods,needle", [
    ("", "none empty"), (",,", "none empty"), ("egj,,gj", "none empty"),
    ("egj,qp-nosuch", "'qp-nosuch' is unknown"), ("egj,egj", "'egj' is repeated"),
])
def test_7_compare_methods_are_validated_up_front(methods, needle, tmp_path, capsys, no_run):
    sc = write(tmp_path, SHORT)
    out = tmp_path / "cmp"
    assert main(["compare", str(sc), "--methods", methods, "--out", str(out)]) == 2
    line = one_error_line(capsys)
    assert "--methods" in line and needle in line
    assert not out.exists()


@pytest.mark.parametrize("args,needle", [
    (["--methods", "nosuch"], "'nosuch' is unknown"),
    (["--methods", ""], "none empty"),
    (["--warmup", "-1"], "--warmup = -1 is invalid: expected an integer >= 0"),
    (["--repeats", "0"], "--repeats = 0 is invalid: expected an integer >= 1"),
])
def test_7_bench_arguments_are_validated_up_front(args, needle, tmp_path, capsys, no_run):
    sc = write(tmp_path, SHORT)
    out = tmp_path / "bench"
    assert main(["bench", str(sc), *args, "--out", str(out), "--doc", "", "--quiet"]) == 2
    assert needle in one_error_line(capsys)
    assert not out.exists()


def test_7_run_method_and_reproduce_jobs(tmp_path, capsys, no_run):
    sc = write(tmp_path, SHORT)
    assert main(["run", str(sc), "--method", "eg", "--quiet"]) == 2
    assert "did you mean 'egj'" in one_error_line(capsys)
    assert main(["reproduce", "--jobs", "0", "--out", str(tmp_path / "r")]) == 2
    assert "--jobs = 0" in one_error_line(capsys)


# ------------------------------------------------------------------------------- defect 8


def test_8_shipped_scenarios_run_by_name_from_any_directory(tmp_path, monkeypatch, capsys):
    from uamqp.scenarios.shipped import resolve_scenario, shipped_dir

    monkeypatch.chdir(tmp_path)
    path = resolve_scenario("paper/s4_trolley_ideal")
    assert path == shipped_dir() / "paper" / "s4_trolley_ideal.yaml" and path.is_file()
    assert resolve_scenario("qp/qp_egj_limits_3dof.yaml").is_file()
    assert main(["run", "paper/s4_trolley_ideal", "--out", "o", "--no-plots", "--quiet"]) == 0
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["status"] == "completed"
    capsys.readouterr()
    assert main(["run", "paper/s6_nosuch", "--quiet"]) == 2
    assert "paper/s6_egj_line" in capsys.readouterr().err


def test_8_reproduce_that_finds_no_case_is_an_error(tmp_path, monkeypatch, capsys):
    import uamqp.cli.reproduce as reproduce_cmd

    (tmp_path / "empty" / "paper").mkdir(parents=True)
    monkeypatch.setattr(reproduce_cmd, "shipped_dir", lambda: tmp_path / "empty")
    out, doc = tmp_path / "rep", tmp_path / "docs" / "reproduction.md"
    assert main(["reproduce", "--out", str(out), "--doc", str(doc), "--quiet"]) == 2
    assert "no scenario files" in capsys.readouterr().err
    assert not out.exists() and not doc.exists()


def test_8_the_wheel_ships_every_scenario_file():
    """pyproject maps uamqp.scenario_files to scenarios/ and lists every package."""
    tomllib = pytest.importorskip("tomllib")
    from uamqp.scenarios.shipped import shipped_dir

    root = Path(__file__).resolve().parents[1]
    conf = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    on_disk = {".".join(p.parent.relative_to(root).parts)
               for p in (root / "uamqp").rglob("__init__.py")}
    assert set(conf["packages"]) == on_disk | {"uamqp.scenario_files"}
    assert conf["package-dir"] == {"uamqp.scenario_files": "scenarios"}
    shipped = {p.relative_to(root / "scenarios") for p in (root / "scenarios").glob(
        conf["package-data"]["uamqp.scenario_files"][0])}
    assert shipped == {p.relative_to(root / "scenarios")
                       for p in (root / "scenarios").rglob("*.yaml")}
    assert shipped_dir() == root / "scenarios"  # the source of truth in a checkout


# ------------------------------------------------------------------------------- defect 9

LIMITED = SHORT.replace(
    "model: {n_joints: 3}", "model: {n_joints: 3, links: [{dq_max_rad_s: 0.3}, "
    "{dq_max_rad_s: 0.3}, {dq_max_rad_s: 0.3}]}").replace(
    "displacement_m: [0.02, 0.01]", "displacement_m: [0.04, 0.02]").replace(
    "method: {name: egj}", "method: {name: qp-proxqp}")


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    rows = path.read_text().splitlines()
    return rows[0].split(","), np.array([r.split(",") for r in rows[1:]], dtype=float)


@pytest.mark.parametrize("loop", ["open", "closed"])
def test_9_dq_columns_are_the_commanded_rates(loop, tmp_path):
    pytest.importorskip("proxsuite")
    sc = write(tmp_path, LIMITED + f"ik: {{loop: {loop}}}\n")
    out = tmp_path / "out"
    main(["run", str(sc), "--out", str(out), "--quiet"])
    names, d = _csv(out / "trajectory.csv")
    q, dq = d[:, 1:4], d[:, 4:7]
    assert names[4:7] == ["dq1", "dq2", "dq3"]
    np.testing.assert_allclose(np.diff(q, axis=0), dq[:-1] * 1e-3, rtol=0, atol=1e-8)
    assert np.abs(dq).max() == pytest.approx(0.3, abs=1e-8)  # at the limit, never past it
    s = json.loads((out / "summary.json").read_text())
    assert s["max_velocity_limit_violation_rad_s"] < 1e-8
    replay = [n for n in names if n.endswith("_replay")]
    if loop == "open":  # the simulator's spline overshoots; its columns say so
        assert replay == ["dq1_replay", "dq2_replay", "dq3_replay"]
        assert np.abs(d[:, [names.index(n) for n in replay]]).max() > 0.3 + 1e-4
        assert s["max_replay_velocity_limit_violation_rad_s"] > 1e-4
    else:  # the closed loop holds each command: no interpolation to report
        assert replay == [] and "max_replay_velocity_limit_violation_rad_s" not in s


# ------------------------------------------------------------------------------ defect 10


def test_10_free_floating_is_one_line_and_drives_both_models(tmp_path):
    from uamqp.runner import run_scenario

    text = SHORT.replace("method: {name: egj}", "method: {name: gj}\nvalidation: {mode: free}")
    sc = load_scenario(text, methods=known_method_names())
    assert sc.model.gravity_mps2 == 0.0
    h = sc.hover_params()  # what the IK's momentum model and the simulator both use
    assert (h.z.kp, h.z.kd, h.z.ki, h.phi.kp, h.phi.kd, h.phi.ki) == (0,) * 6
    assert not h.gravity_feedforward
    m = run_scenario(sc).metrics()
    assert m["status"] == "completed" and m["max_ee_error_m"] < 1e-4  # 4 mm before


@pytest.mark.parametrize("old,new,key", [
    ("method: {name: egj}", "method: {name: egj}\nvalidation: {mode: free}\n"
     "model: {gravity_mps2: 9.81}", "model.gravity_mps2"),
    ("method: {name: egj}", "method: {name: egj}\nvalidation: {mode: free}\n"
     "hover_pid: {z: {kp: 10}}", "hover_pid"),
    ("method: {name: egj}", "method: {name: egj}\nvalidation: {mode: ideal}", "validation.mode"),
])
def test_10_a_controller_mismatch_names_the_setting(old, new, key):
    text = SHORT.replace(old, new)
    if "gravity_mps2: 9.81" in new:
        text = text.replace("model: {n_joints: 3}\n", "")
    p = problems(text)
    assert list(p) == [key]


def test_10_method_override_is_checked_against_the_mode(tmp_path, capsys):
    assert main(["run", "paper/s4_trolley_ideal", "--method", "gj", "--out",
                 str(tmp_path / "o"), "--quiet"]) == 2
    assert "validation.mode = 'ideal'" in one_error_line(capsys)


# ------------------------------------------------------------------------------ defect 11


def test_11_relaxed_tracking_is_a_degraded_run_with_its_own_exit_code(tmp_path, capsys):
    pytest.importorskip("proxsuite")
    sc = write(tmp_path, LIMITED.replace("0.3}", "1.0e-6}"))
    out = tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out), "--quiet"]) == 4
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "degraded"
    relaxed = s["step_status_counts"]["tracking_relaxed"]
    assert s["degraded_steps"] == relaxed > 0.9 * s["steps_attempted"]
    assert "degraded" in capsys.readouterr().out
