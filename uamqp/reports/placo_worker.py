"""Time placo's whole IK step on one robot and EE path: run by ``uamqp bench`` as a script.

placo 0.10.2 pins ``pin==3.8.0``, so it usually lives in an interpreter of its own: this file
imports nothing of uamqp (only the standard library, numpy and placo) and is run as
``python placo_worker.py`` with the case as JSON on stdin; it prints the timings as JSON.

The case (built by :mod:`uamqp.reports.placo_reference`): ``urdf`` (the robot as URDF text),
``ee_frame``, ``T_world_fbase`` (4x4, the UAV body's pose), ``joints`` ({name: q}),
``velocity_limits`` ({name: rad/s or m/s}), ``axes`` (e.g. "xyz"), ``targets_m`` (K x 3, the
EE position of every step), ``dt_s``, ``repeats``, ``warmup``, ``gc_off``.

One step = ``robot.update_kinematics()`` then ``solver.solve(True)`` (kinematics + QP, the
joints and the floating base integrated by placo); loop = one step's start to the next's.
"""

from __future__ import annotations

import gc
import json
import sys
import time

import numpy as np


def _solver(case, placo):
    robot = placo.RobotWrapper("", placo.Flags.ignore_collisions, case["urdf"])
    for name, value in case["joints"].items():
        robot.set_joint(name, value)
    robot.set_T_world_fbase(np.array(case["T_world_fbase"], dtype=float))
    for name, vmax in case["velocity_limits"].items():
        robot.set_velocity_limit(name, vmax)
    solver = placo.KinematicsSolver(robot)
    solver.dt = case["dt_s"]
    solver.mask_fbase(False)  # the base moves freely: no momentum rows
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(True)
    robot.update_kinematics()
    p0 = robot.get_T_world_frame(case["ee_frame"])[:3, 3].copy()
    task = solver.add_position_task(case["ee_frame"], p0)
    task.configure("ee", "soft", 1.0)
    task.mask.set_axises(case["axes"])
    return robot, solver, task, p0


def _run(case, placo):
    """(step_s (K,), loop_s (K,), largest EE error on the task axes after a step (m), the
    initial EE position (3,) m)."""
    robot, solver, task, p0 = _solver(case, placo)
    targets = np.array(case["targets_m"], dtype=float)
    axes = ["xyz".index(a) for a in case["axes"]]
    K = len(targets)
    step, loop = np.full(K, np.nan), np.full(K, np.nan)
    err = 0.0
    t_prev = time.perf_counter()
    for k in range(K):
        task.target_world = targets[k]
        t0 = time.perf_counter()
        robot.update_kinematics()
        solver.solve(True)
        t1 = time.perf_counter()
        step[k] = t1 - t0
        loop[k], t_prev = t1 - t_prev, t1
        if k:  # the kinematics of this step hold the answer of step k - 1
            p = robot.get_T_world_frame(case["ee_frame"])[:3, 3]
            err = max(err, float(np.abs(p[axes] - targets[k - 1][axes]).max()))
    return step, loop, err, p0


def main() -> int:
    case = json.load(sys.stdin)
    import pinocchio
    import placo

    steps, loops, errs = [], [], []
    for r in range(case["warmup"] + case["repeats"]):
        if case["gc_off"]:
            gc.collect()
            gc.freeze()
            gc.disable()
        try:
            st, lp, err, p0 = _run(case, placo)
        finally:
            if case["gc_off"]:
                gc.enable()
                gc.unfreeze()
        if r >= case["warmup"]:
            steps.append(st.tolist())
            loops.append(lp.tolist())
            errs.append(err)
    json.dump({"step_time_s": steps, "loop_time_s": loops, "ee_error_max_m": max(errs),
               "ee0_m": p0.tolist(),
               "placo": getattr(placo, "__version__", "0.10.2"),
               "pin": pinocchio.__version__}, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
