"""The validated minimum collision distance in a run's results (issue 18 item 5) and the
shipped collision scenario spatial/arm7_rotor_strike (item 6): without the dampers the
validated arm strikes (d < 0), with them every checked sample keeps d >= d_s - 1e-6."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pinocchio as pin
import pytest
import yaml

from uamqp.methods import known_method_names
from uamqp.reports.results import write_results
from uamqp.run_metrics import collision_series
from uamqp.runner import run_scenario, validated_collision
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

NAME = "spatial/arm7_rotor_strike"


def scenario(collision: bool = True):
    data = yaml.safe_load((shipped_dir() / f"{NAME}.yaml").read_text())
    if not collision:
        del data["collision"]
    return load_scenario(yaml.safe_dump(data), methods=known_method_names())


def test_collision_series_is_min_distance_on_every_stride_th_sample_and_the_last():
    sc = scenario()
    robot = sc.build_robot()
    theta0 = sc.initial_theta(robot)
    q0 = robot.configuration(theta0)
    model = sc.collision.build(robot, q0).model
    N, rng = 23, np.random.default_rng(3)
    theta = theta0 + rng.uniform(-0.3, 0.3, (N, robot.n))
    q_base = np.tile(q0[:7], (N, 1))
    s = collision_series(model, theta, q_base, stride=5)
    checked = [0, 5, 10, 15, 20, 22]
    assert np.flatnonzero(np.isfinite(s.distance_m)).tolist() == checked
    data = robot.model.createData()
    for i in checked:
        pin.forwardKinematics(robot.model, data, robot.configuration(theta[i], q_base[i]))
        d, name = model.min_distance(data)
        assert s.distance_m[i] == pytest.approx(d, abs=1e-12)
        assert s.names[int(s.pair[i])] == name
    f = s.figures()
    i = checked[int(np.argmin(s.distance_m[checked]))]
    assert f["min_collision_distance_m"] == s.distance_m[i] and f["min_collision_sample"] == i
    assert f["min_collision_pair"] == s.names[int(s.pair[i])]
    assert f["collision_sample_stride"] == 5 and f["collision_pairs"] == list(s.names)


def test_no_collision_section_no_collision_record():
    sc = scenario(collision=False)
    assert validated_collision(sc, sc.build_robot(), np.zeros(7), None) is None


@pytest.mark.slow
def test_rotor_strike_without_dampers_keeps_the_margin_with_them(tmp_path):
    """The shipped scenario with and without its collision section: the validated minimum
    distance < 0 without (link_7 strikes), >= safety_m - 1e-6 with; the results files carry
    it only with the section."""
    on = scenario()
    run_on = run_scenario(on)
    assert run_on.status in ("completed", "degraded"), run_on.reason
    d_s = on.collision.safety_m
    m = run_on.metrics()
    assert m["min_collision_distance_m"] >= d_s - 1e-6
    assert np.nanmin(run_on.collision.distance_m) == m["min_collision_distance_m"]
    assert m["step_status_counts"].get("tracking_relaxed", 0) > 0  # the dampers bind

    off = scenario(collision=False)
    run_off = run_scenario(off)
    assert run_off.collision is None and "min_collision_distance_m" not in run_off.metrics()
    struck = validated_collision(on, run_off.robot, run_off.theta0, run_off.sim)
    assert np.nanmin(struck.distance_m) < 0
    assert "link_7" in struck.figures()["min_collision_pair"]

    paths = write_results(run_on, tmp_path / "on", plots=False)
    summary = json.loads(paths["summary"].read_text())
    assert summary["min_collision_distance_m"] == pytest.approx(m["min_collision_distance_m"])
    rows = list(csv.reader(open(paths["trajectory"], newline="", encoding="utf-8")))
    head = rows[0]
    assert head[-2:] == ["min_collision_distance", "min_collision_pair"]
    d = [float(r[-2]) for r in rows[1:]]
    assert min(x for x in d if math.isfinite(x)) == pytest.approx(
        summary["min_collision_distance_m"], rel=1e-9)
    assert summary["collision_pairs"][int(float(rows[1][-1]))]
    plain = write_results(run_off, tmp_path / "off", plots=False)
    off_head = next(csv.reader(open(plain["trajectory"], newline="", encoding="utf-8")))
    assert off_head == head[:-2]
    assert not [k for k in json.loads(plain["summary"].read_text()) if "collision" in k]
