"""The command line and the results-folder contract."""

import csv
import json

import pytest

from uamqp.cli import main
from uamqp.scenarios.shipped import shipped_dir

PAPER = shipped_dir() / "paper"

SHORT = """
name: short_egj_line
model: {n_joints: 3}
initial: {q_rad: [0.6, -1.7333]}
trajectory: {type: line, displacement_m: [0.02, 0.01], half_duration_s: 0.5,
             accel_time_s: 0.2}
method: {name: egj}
output: {plots: true, strobe_frames: 4}
"""


@pytest.fixture
def short_file(tmp_path):
    p = tmp_path / "short.yaml"
    p.write_text(SHORT)
    return p


def test_run_writes_the_results_folder(short_file, tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["run", str(short_file), "--out", str(out), "--quiet"]) == 0
    for name in ("trajectory.csv", "steps.csv", "summary.json", "scenario.yaml", "strobe.png",
                 "time_series.png"):
        assert (out / name).is_file(), name
    with open(out / "trajectory.csv") as fh:
        header = next(csv.reader(fh))
    assert header[:7] == ["t", "q1", "q2", "q3", "dq1", "dq2", "dq3"]
    for col in ("x", "y", "z", "qw", "pitch", "ee_x", "ee_z", "ee_des_x", "ee_des_z",
                "tau_y", "tau_reaction", "U1", "U2", "U3", "U4"):
        assert col in header
    s = json.loads((out / "summary.json").read_text())
    for key in ("max_ee_error_m", "max_base_dx_m", "max_base_dz_m", "max_base_phi_rad",
                "max_reaction_torque_Nm", "ik_time_s", "median_step_us", "versions",
                "machine", "scenario_digest"):
        assert key in s
    assert s["status"] == "completed"
    assert s["max_ee_error_m"] < 1e-4
    assert "max_ee_error_m" in capsys.readouterr().out


def test_run_with_method_override_and_unknown_method(short_file, tmp_path, capsys):
    assert main(["run", str(short_file), "--out", str(tmp_path / "g"), "--method", "gj",
                 "--quiet", "--no-plots"]) == 0
    assert json.loads((tmp_path / "g" / "summary.json").read_text())["method"] == "gj"
    assert main(["run", str(short_file), "--method", "magic", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "magic" in err and "egj" in err


def test_bad_scenario_is_a_clear_error_not_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SHORT.replace("method: {name: egj}", "method: {name: egj, tol: 1}"))
    assert main(["run", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "method.tol" in err


def test_singular_start_is_a_named_status(tmp_path):
    """An arm stretched straight down is singular for the EE Jacobian: the run stops with
    status 'singular' in summary.json instead of producing NaN."""
    p = tmp_path / "sing.yaml"
    p.write_text(SHORT.replace("q_rad: [0.6, -1.7333]", "q_rad: [0.0, 0.0, 0.0]").replace(
        "initial: {", "initial: {solve_last_for_balance: false, "))
    out = tmp_path / "s"
    assert main(["run", str(p), "--out", str(out), "--quiet", "--no-plots"]) == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "singular"


def test_version_names_the_distribution_and_backends(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("uamqp-ik ") and "pin " in out and "proxsuite " in out


def test_scenarios_lists_every_shipped_name_with_its_description(capsys):
    import json

    from uamqp.scenarios.shipped import shipped_names

    assert main(["scenarios", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == shipped_names()
    s6 = next(r for r in rows if r["name"] == "paper/s6_egj_line")
    assert s6["description"].startswith("Sec. 6.2")


def test_methods_gives_the_install_hint_of_a_missing_backend(capsys):
    assert main(["methods"]) == 0
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines() if ln.strip()}
    assert "pip install" in lines["qp-clarabel"] or "available" in lines["qp-clarabel"]
    assert lines["egj"].split()[1] == "available"


def test_ctrl_c_in_any_command_is_one_line_and_exit_130(monkeypatch, capsys):
    import uamqp.cli.methods as methods_cmd

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(methods_cmd, "cmd_methods", interrupted)
    assert main(["methods"]) == 130
    err = capsys.readouterr().err
    assert err == "uamqp: interrupted\n"  # one line, no traceback
