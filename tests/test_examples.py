"""Every example runs (short tasks) and shows what it claims, without the optional robots
extra: each script's ``main(argv)`` returns its figures."""

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_example_is_tested_here_and_is_short():
    """One short script per capability: each one named in this file, 30-100 lines."""
    text = Path(__file__).read_text()
    for p in sorted(EXAMPLES.glob("*.py")):
        assert f'_load("{p.stem}")' in text, f"{p.name} is not run by the tests"
        assert len(p.read_text().splitlines()) <= 100, p.name


def test_paper_case_reproduces_the_egj_line(capsys):
    s = _load("paper_case").main(["paper/s6_egj_line", "--duration", "2"])
    assert s["status"] == "completed"
    assert s["max_ee_error_m"] < 1e-3 and s["max_reaction_torque_Nm"] < 0.01
    assert "paper < 8e-05" in capsys.readouterr().out


def test_urdf_robot_runs_the_shipped_urdf_without_the_robots_extra(capsys):
    s = _load("urdf_robot").main(["--duration", "1"])
    assert s["status"] == "completed"
    assert s["max_ee_error_m"] < 1e-3 and s["max_reaction_torque_Nm"] < 0.1
    out = capsys.readouterr().out
    assert "quad_arm4: 4 arm joints" in out and "shoulder_yaw" in out


def test_qp_limits_keeps_the_wrist_limit_that_egj_breaks(capsys):
    runs = _load("qp_limits").main(["--duration", "1"])
    egj, qp = runs["egj"], runs["qp-proxqp"]
    assert egj["max_wrist_rad"] > 2.2 and egj["max_position_limit_violation_rad"] > 0.2
    assert qp["max_wrist_rad"] <= 2.0 and qp["max_position_limit_violation_rad"] == 0.0
    assert qp["status"] in ("completed", "degraded")


def test_own_loop_tracks_in_closed_loop(capsys):
    m = _load("own_loop").main(["--duration", "2"])
    assert m["steps"] == 2000 and set(m["statuses"]) == {"solved"}
    assert m["max_ee_error_m"] < 1e-4


def test_sweep_shows_the_unknown_payload_and_egj_against_gj(tmp_path, capsys):
    rows = _load("sweep").main(["--duration", "2", "--out", str(tmp_path / "sw")])
    assert len(rows) == 4 and all(r["status"] == "completed" for r in rows)
    by = {(r["method"], i % 2): r for i, r in enumerate(rows)}  # axes: method, then payload
    assert by["egj", 0]["max_reaction_torque_Nm"] * 100 < by["gj", 0]["max_reaction_torque_Nm"]
    assert by["egj", 1]["max_ee_error_m"] > 10 * by["egj", 0]["max_ee_error_m"]
    assert (tmp_path / "sw" / "sweep.csv").is_file()


def test_own_robot_example_qp_keeps_limits_and_tracks(capsys):
    pytest.importorskip("daqp", reason="qp-daqp needs the dense extra")
    m = _load("own_robot").main(["--method", "qp-daqp", "--duration", "5"])
    assert m["max_limit_violation_rad"] == 0.0
    assert m["max_ee_error_m"] < 1e-5
    assert "optimal" in capsys.readouterr().out


def test_own_urdf_robot_example_runs_the_qp_in_3d_on_the_shipped_urdf(capsys):
    """The URDF example on its default robot (the URDF uamqp ships: no extra needed): the
    closed loop tracks the 3-D line and keeps every joint limit."""
    m = _load("own_urdf_robot").main(["--duration", "1", "--method", "qp-proxqp"])
    assert m["max_limit_violation_rad"] == 0.0
    assert m["max_ee_error_m"] < 1e-4
    assert "quad_arm4 (4 DOF)" in capsys.readouterr().out


def test_own_urdf_robot_example_on_the_hextilt(capsys):
    from uamqp.robot.library import INSTALL_HINT, robots_available

    if not robots_available():
        pytest.skip(f"example-robot-data not installed: {INSTALL_HINT}")
    m = _load("own_urdf_robot").main(["--example-robot", "hextilt_flying_arm_5",
                                      "--duration", "2", "--method", "qp-proxqp"])
    assert m["max_limit_violation_rad"] == 0.0 and m["max_ee_error_m"] < 1e-4
    assert "hextilt_flying_arm_5 (5 DOF)" in capsys.readouterr().out


def test_own_urdf_robot_without_the_extra_is_one_line_not_a_traceback(capsys):
    with pytest.raises(SystemExit) as e:
        _load("own_urdf_robot").main(["--example-robot", "no_such_robot"])
    assert str(e.value).startswith("own_urdf_robot: model.example_robot")


def test_the_wheel_ships_the_urdf_and_py_typed():
    """The URDF the examples use and the py.typed marker are package data (so an installed
    wheel has them, not only a checkout)."""
    from importlib import resources

    tomllib = pytest.importorskip("tomllib", reason="tomllib is Python >= 3.11")

    data = tomllib.loads((EXAMPLES.parent / "pyproject.toml").read_text())
    pkg = data["tool"]["setuptools"]["package-data"]
    assert "py.typed" in pkg["uamqp"] and "data/*.urdf" in pkg["uamqp.robot"]
    assert (resources.files("uamqp") / "py.typed").is_file()
    assert (resources.files("uamqp.robot") / "data" / "quad_arm4.urdf").is_file()
