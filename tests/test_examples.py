"""The user-facing example runs and shows what it claims: the QP keeps the joint limit."""

import importlib.util
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "own_robot.py"


def _load():
    spec = importlib.util.spec_from_file_location("own_robot", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_own_robot_example_qp_keeps_limits_and_tracks(capsys):
    pytest.importorskip("daqp", reason="qp-daqp needs the dense extra")
    m = _load().main(["--method", "qp-daqp", "--duration", "5"])
    assert m["max_limit_violation_rad"] == 0.0
    assert m["max_ee_error_m"] < 1e-5
    assert "optimal" in capsys.readouterr().out


def test_own_urdf_robot_example_runs_the_qp_in_3d(capsys):
    """The URDF example on its default robot (the Hextilt's URDF from example-robot-data):
    the closed loop tracks the 3-D line and keeps every joint limit."""
    pytest.importorskip("daqp", reason="qp-daqp needs the dense extra")
    from uamqp.robot.library import INSTALL_HINT, robots_available

    if not robots_available():
        pytest.skip(f"example-robot-data not installed: {INSTALL_HINT}")
    spec = importlib.util.spec_from_file_location(
        "own_urdf_robot", EXAMPLE.with_name("own_urdf_robot.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    m = mod.main(["--duration", "2"])
    assert m["max_limit_violation_rad"] == 0.0
    assert m["max_ee_error_m"] < 1e-4
    assert "hextilt_flying_arm_5 (5 DOF)" in capsys.readouterr().out
