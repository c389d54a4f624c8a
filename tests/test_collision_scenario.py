"""The validated minimum collision distance in a run's results (issue 18 item 5) and every
shipped collision scenario (item 6, issue 18 Tests): with the dampers the plan keeps every
pair at d >= d_s - 1e-6 after every step and so does every checked validated sample,
without them the validated arm strikes (d < 0); a step the dampers bind names the pair."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from uamqp.core.planner import plan_open_loop
from uamqp.methods import known_method_names
from uamqp.reports.results import write_results
from uamqp.run_metrics import collision_series
from uamqp.runner import hover_for, make_method_for, prepare, run_scenario, validated_collision
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_dir

NAME = "spatial/arm7_rotor_strike"


def collision_scenarios() -> list[str]:
    """Every shipped scenario with a ``collision:`` section, as ``folder/name``."""
    root = shipped_dir()
    return sorted(str(p.relative_to(root).with_suffix("")) for p in root.rglob("*.yaml")
                  if "collision" in (yaml.safe_load(p.read_text()) or {}))


def scenario(collision: bool = True, name: str = NAME):
    data = yaml.safe_load((shipped_dir() / f"{name}.yaml").read_text())
    if not collision:
        del data["collision"]
    return load_scenario(yaml.safe_dump(data), methods=known_method_names())


def test_the_shipped_collision_scenarios_are_found():
    names = collision_scenarios()
    assert NAME in names and all(Path(shipped_dir(), f"{n}.yaml").is_file() for n in names)


class _Stop(Exception):
    pass


def test_a_step_the_dampers_bind_names_the_pair():
    """Planning the rotor strike up to 50 steps after the first binding row: every status
    reason that names a collision pair names checked pairs within d_i at that step, the
    first names link_7 / rotor_1 (the EE link against the rotor it is driven into); the
    same plan without the collision section names none in those steps."""
    reasons = {}
    for collision in (True, False):
        sc = scenario(collision)
        robot, theta0, traj, payload = prepare(sc)
        ik, _ = make_method_for(sc, sc.method.name, robot, sc.task_spec())
        solve, seen = ik.solve, []

        def named(state, *rest, solve=solve, seen=seen):
            out = solve(state, *rest)
            seen.append((state.q.copy(), out.status.value, out.reason))
            hits = [k for k, (_, _, r) in enumerate(seen) if "collision " in r]
            if hits and len(seen) > hits[0] + 50 or len(seen) >= reasons.get("stop", 10**9):
                raise _Stop
            return out

        ik.solve = named
        with pytest.raises(_Stop):  # without the section: at the same step
            plan_open_loop(ik, robot, traj, theta0, task=sc.task_spec(),
                           options=sc.plan_options(), hover=hover_for(sc, robot, theta0),
                           payload=payload)
        reasons[collision] = seen
        reasons["stop"] = len(seen)
        if collision:
            model = sc.collision.build(robot, robot.configuration(theta0)).model
            d_i = sc.collision.influence_m
    bound = [(q, st, r) for q, st, r in reasons[True] if "collision " in r]
    assert bound and bound[0][2].split(": ", 1) == [bound[0][1], "collision link_7 / rotor_1"]
    data = model.robot.model.createData()
    for q, status, reason in bound:
        assert status in ("tracking_relaxed", "torque_relaxed")
        pin.forwardKinematics(model.robot.model, data, q)
        near = {model.pairs[pd.pair].name for pd in model.distances(data) if pd.distance_m < d_i}
        for part in reason.split(": ", 1)[1].split(", "):
            assert part.startswith("collision ") and part[len("collision "):] in near
    assert not [r for _, _, r in reasons[False] if "collision" in r]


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


def plan_distances(model, plan) -> np.ndarray:
    """The smallest distance over every checked pair at every planned configuration (the
    start and the state after each completed step)."""
    data = model.robot.model.createData()
    out = []
    for q in plan.q[: plan.steps_completed + 1]:
        pin.forwardKinematics(model.robot.model, data, q)
        out.append(model.min_distance(data)[0])
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize("name", collision_scenarios())
def test_collision_scenario_keeps_the_margin_with_dampers_and_strikes_without(name, tmp_path):
    """Every shipped collision scenario with and without its collision section: with it the
    planned model state keeps every pair at d >= safety_m - 1e-6 after every step (what the
    dampers constrain) and so does every validated sample; without it the validated
    arm strikes (d < 0); the results files carry the distance only with the section. The
    7-DOF rotor strike also ends tracking again (sub-mm EE error, plan and validation)."""
    on = scenario(name=name)
    run_on = run_scenario(on)
    assert run_on.status in ("completed", "degraded"), run_on.reason
    d_s = on.collision.safety_m
    model = on.collision.build(run_on.robot, run_on.robot.configuration(run_on.theta0)).model
    d_plan = plan_distances(model, run_on.plan)
    assert d_plan.size == len(run_on.plan.q) and np.all(d_plan >= d_s - 1e-6)
    m = run_on.metrics()
    assert m["min_collision_distance_m"] >= d_s - 1e-6
    assert np.nanmin(run_on.collision.distance_m) == m["min_collision_distance_m"]
    every = collision_series(model, run_on.sim.theta, run_on.sim.q_base, stride=1)
    assert np.all(np.isfinite(every.distance_m)) and np.all(every.distance_m >= d_s - 1e-6)
    assert m["step_status_counts"].get("tracking_relaxed", 0) > 0  # the dampers bind
    if name == NAME:
        plan = run_on.plan
        assert np.linalg.norm(plan.ee_model[-1] - plan.ee_des[-1]) < 1e-3
        assert run_on.sim.ee_error[-1] < 1e-3

    off = scenario(collision=False, name=name)
    run_off = run_scenario(off)
    assert run_off.collision is None and "min_collision_distance_m" not in run_off.metrics()
    struck = validated_collision(on, run_off.robot, run_off.theta0, run_off.sim)
    assert np.nanmin(struck.distance_m) < 0

    paths = write_results(run_on, tmp_path / "on", plots=False)
    summary = json.loads(paths["summary"].read_text())
    assert summary["min_collision_distance_m"] == pytest.approx(m["min_collision_distance_m"])
    rows = list(csv.reader(open(paths["trajectory"], newline="", encoding="utf-8")))
    head = rows[0]  # the joint torques follow the distance where the URDF has efforts
    c = head.index("min_collision_distance")
    assert head[c: c + 2] == ["min_collision_distance", "min_collision_pair"]
    d = [float(r[c]) for r in rows[1:]]
    assert min(x for x in d if math.isfinite(x)) == pytest.approx(
        summary["min_collision_distance_m"], rel=1e-9)
    assert summary["collision_pairs"][int(float(rows[1][c + 1]))]
    plain = write_results(run_off, tmp_path / "off", plots=False)
    off_head = next(csv.reader(open(plain["trajectory"], newline="", encoding="utf-8")))
    assert off_head == head[:c] + head[c + 2:]
    assert not [k for k in json.loads(plain["summary"].read_text()) if "collision" in k]
