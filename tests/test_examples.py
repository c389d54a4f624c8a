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
