"""`uamqp bench` on one short scenario: the report is well formed (no timing is asserted)."""

import json

import pytest

from uamqp.cli import main
from uamqp.scenarios.shipped import shipped_dir

SHORT = """\
name: short_line
model:
  n_joints: 3
initial:
  q_rad: [0.6, -1.7333]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.02, 0.01]
  half_duration_s: 0.5
  accel_time_s: 0.2
method:
  name: egj
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-4
paper:
  computation_time_s: 3.89
"""

NUM = (int, float)


@pytest.fixture
def report(tmp_path):
    sc = tmp_path / "short_line.yaml"
    sc.write_text(SHORT)
    out = tmp_path / "out"
    doc = tmp_path / "docs" / "benchmarks.md"
    plot = tmp_path / "docs" / "figures" / "bench.png"
    pytest.importorskip("daqp", reason="the dense extra provides qp-daqp")
    rc = main(["bench", str(sc), "--methods", "gj,egj,qp-daqp:max_iter=50",
               "--repeats", "2", "--out", str(out),
               "--doc", str(doc), "--plot", str(plot), "--quiet"])
    assert rc == 0
    assert plot.is_file() and plot.stat().st_size > 0
    return json.loads((out / "bench.json").read_text()), doc.read_text()


def test_report_schema(report):
    data, _ = report
    assert set(data) >= {"machine", "records", "validation", "settings", "command"}
    m = data["machine"]
    assert isinstance(m["cpu"], str) and isinstance(m["cores"], int)
    assert isinstance(m["python"], str) and isinstance(m["packages"], dict)
    assert "numpy" in m["packages"]
    recs = data["records"]
    assert [r["method"] for r in recs] == ["gj", "egj", "qp-daqp:max_iter=50"]
    assert recs[2]["options"]["max_iter"] == 50  # the override reached the QP
    for r in recs:
        assert r["scenario"] == "short_line"
        assert r["status"] == "completed"
        assert r["repeats"] == 2 and isinstance(r["steps"], int) and r["steps"] > 0
        for k in ("median_us", "p95_us", "p99_us", "max_us", "build_median_us",
                  "solve_median_us", "loop_median_us_per_step", "total_s", "total_min_s",
                  "total_max_s", "task_duration_s", "real_time_factor"):
            assert isinstance(r[k], NUM), k
        assert isinstance(r["options"], dict)
    gj, egj = recs[:2]
    # The paper figure belongs to the scenario's own method only.
    assert gj["paper_s"] is None and gj["ratio_to_paper"] is None
    assert egj["paper_s"] == 3.89 and isinstance(egj["ratio_to_paper"], NUM)
    (v,) = data["validation"]
    assert v["scenario"] == "short_line" and v["mode"] == "pid"
    for k in ("dt_s", "simulated_s", "wall_s", "wall_s_per_simulated_s"):
        assert isinstance(v[k], NUM), k


def test_markdown_page(report):
    data, doc = report
    assert "uamqp bench" in doc
    assert "| short_line | gj |" in doc and "| short_line | egj |" in doc
    assert "How to read these numbers" in doc
    assert "Validation simulator" in doc


def test_default_methods_per_scenario():

    from uamqp.methods import known_method_names
    from uamqp.reports.bench import methods_for
    from uamqp.scenarios import load_scenario

    root = shipped_dir() / "paper"
    avail = ["trolley", "gj", "egj", "qp-osqp"]
    two = load_scenario(root / "s5_gj2_line.yaml", methods=known_method_names())
    assert methods_for(two, avail) == ["gj"]
    three = load_scenario(root / "s5_gj3_line.yaml", methods=known_method_names())
    assert methods_for(three, avail) == ["gj", "egj", "qp-osqp"]
    spatial = load_scenario(shipped_dir() / "spatial" / "arm7_egj_line.yaml")
    assert methods_for(spatial, avail + ["qp-daqp", "fixed-base"]) == [
        "egj", "gj", "qp-daqp", "fixed-base"]  # the same 3-D task, the ways people solve it
    trolley = load_scenario(root / "s4_trolley_ideal.yaml", methods=known_method_names())
    assert methods_for(trolley, avail) == ["trolley"]


def test_method_spec_overrides_and_bad_spec():
    from uamqp.errors import ParameterError
    from uamqp.reports.bench import parse_method_spec

    assert parse_method_spec("qp-daqp") == ("qp-daqp", {})
    assert parse_method_spec("qp-daqp:torque_mode=soft;max_iter=50") == (
        "qp-daqp", {"torque_mode": "soft", "max_iter": 50})
    with pytest.raises(ParameterError, match="--methods"):
        parse_method_spec("qp-daqp:kkt_shortcut")
