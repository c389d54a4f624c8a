"""Where the time of one core IK step goes, on a 7-DOF free flyer (issue 8 targets:
exact EGJ step <= 20 us median, whole IK loop <= 40 us per step), and with ``--planar`` on
the paper's Table 1 robot (3-DOF, PLANAR_TASK rows) on its planar base and on a free flyer.

    python scripts/profile_core_step.py [--repeats N] [--planar]
    python scripts/profile_core_step.py --scenarios paper/s6_egj_line,spatial/arm7_egj_line \
        --methods egj,qp-daqp,pink [--runs 3] [--routes whole,step]

Times (median and p90 over N calls, us) of: RobotState.update, the rows (RowBuilder.build:
Eqs. 23-25, 34), the solve alone (SVD min-norm), the method's whole solve (rows + solve +
residuals), the momentum model rates (Eqs. 27-28, 31), the Lie-group integration, and the
whole open-loop IK step (plan_open_loop's wall time / steps, Euler). With ``--scenarios``:
per shipped scenario and method, the step (build + solve) and the whole loop per step
(``Plan.loop_time_s``) median, mean, p90 and p99 over ``--runs`` runs after one warm-up,
every method in the same process, so the ratios (ours / pink, loop / step) compare like with
like; ``--routes whole,step`` adds the step-by-step route (``fast_path=False``) beside the
compiled whole step. Results go
to stdout; nothing is asserted.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
import pinocchio as pin

from uamqp.core.methods import min_norm_solve
from uamqp.core.momentum_model import RATE_SIZE, MomentumModel
from uamqp.core.planner import PlanOptions, TaskCommand, integrate_configuration, plan_open_loop
from uamqp.core.rows import RowBuilder, full_velocity
from uamqp.core.tasks import PLANAR_TASK, TaskSpec
from uamqp.hover_pid import HoverPidParams
from uamqp.kernel import kernel_name
from uamqp.methods import make_method
from uamqp.robot.initial import balance_joints
from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
from uamqp.robot.state import RobotState

AXES = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 1, 0), (1, 0, 0)]


def seven_dof_robot():
    """Hexarotor-class UAV (3 kg) with a 7-DOF arm: mixed axes, offsets, full inertias."""
    rng = np.random.default_rng(7)
    links = []
    for i, axis in enumerate(AXES):
        R = pin.exp3(rng.normal(size=3))
        inertia = R @ np.diag(4e-4 * (1 + rng.uniform(0, 0.5, 3))) @ R.T
        links.append(LinkSpec3D(axis=axis, offset_xyz_m=(0.0, 0.0, 0.0 if i == 0 else -0.12),
                                offset_rpy_rad=tuple(rng.uniform(-0.3, 0.3, 3).tolist()),
                                mass_kg=0.25 - 0.02 * i, com_xyz_m=(0.01, -0.005, -0.06),
                                inertia_kgm2=tuple(map(tuple, inertia))))
    spec = ParametricUam(links=tuple(links), ee_xyz_m=(0.0, 0.0, -0.08), uav_mass_kg=3.0,
                         uav_inertia_kgm2=(0.05, 0.06, 0.09), name="profile_7dof")
    return build_parametric(spec, "free_flyer")


class Sample3:
    __slots__ = ("p", "v", "a")

    def __init__(self, p, v, a):
        self.p, self.v, self.a = p, v, a


class Line3:
    """p = p0 + d s(t), s the quintic from 0 to 1 over T, s; 3-vectors p, v, a."""

    def __init__(self, p0, d, T):
        self.p0, self.d, self.duration_s = np.asarray(p0), np.asarray(d), T

    def sample(self, t):
        u = min(max(t / self.duration_s, 0.0), 1.0)
        s = 10 * u**3 - 15 * u**4 + 6 * u**5
        ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / self.duration_s
        dds = (60 * u - 180 * u**2 + 120 * u**3) / self.duration_s**2
        return Sample3(self.p0 + s * self.d, ds * self.d, dds * self.d)


def _time(fn, repeats: int) -> tuple[float, float]:
    for _ in range(min(200, repeats)):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return statistics.median(ts) * 1e6, ts[int(0.9 * len(ts))] * 1e6


def profile(robot, task, theta0, repeats: int, disp) -> None:
    state = RobotState(robot)
    q = robot.configuration(theta0)
    state.update(q)
    rng = np.random.default_rng(0)
    v0 = rng.normal(size=robot.nv) * 0.1
    h = state.A_B @ v0
    builder = RowBuilder(state, task)
    method = make_method("egj", robot, task, 1e-3)
    rows = builder.build(state, h)
    A = rows.A.copy()
    b = rng.normal(size=A.shape[0])
    v_task, target = np.zeros(task.n_ee), state.arm_gravity_moment * 1e-3
    model = MomentumModel(robot, HoverPidParams(), None, float(state.r_B[2]), state.R_B)
    res = method.solve(state, h, v_task, target)
    v = full_velocity(state, res.base_rate, res.dq)
    buf = np.zeros(RATE_SIZE)
    command = TaskCommand(task, Line3(state.ee, disp, 2.0), 0.0, state.R_e)
    items = [
        ("RobotState.update", lambda: state.update(q)),
        ("rows (RowBuilder.build)", lambda: builder.build(state, h)),
        ("solve only (SVD min-norm)", lambda: min_norm_solve(A, b)),
        ("egj method.solve (rows+solve+residuals)",
         lambda: method.solve(state, h, v_task, target)),
        ("momentum model rates_into", lambda: model.rates_into(state, v, h, np.zeros(4), 0.0,
                                                               np.zeros(3), buf)),
        ("task command (trajectory sample + rows)", lambda: command(0.5, state)),
        ("integrate_configuration", lambda: integrate_configuration(robot, q, v, 1e-3)),
    ]
    print(f"\n{robot.name}: base {robot.base}, n = {robot.n}, rows {task.n_ee} EE + "
          f"{task.n_torque} torque")
    for label, fn in items:
        med, p90 = _time(fn, repeats)
        print(f"  {label:42s} median {med:7.1f} us   p90 {p90:7.1f} us")
    traj = Line3(state.ee, disp, 2.0)
    for integ in ("euler", "heun"):
        plan = plan_open_loop(method, robot, traj, theta0,
                                   options=PlanOptions(integrator=integ))
        steps = max(plan.steps_completed, 1)
        step = np.median((plan.build_time_s + plan.solve_time_s)[:steps]) * 1e6
        loop = np.median(plan.loop_time_s[:steps]) * 1e6
        print(f"  whole IK loop ({integ}, {steps} steps, {plan.final_status}): median "
              f"{loop:7.1f} us/step; method part median {step:.1f} us")


def scenario_loops(scenarios: list[str], methods: list[str], runs: int,
                   routes: list[str]) -> None:
    """Step and loop statistics (us) of every (scenario, method, route), pooled over
    ``runs`` runs after one warm-up; ``routes``: ``whole`` (the compiled whole step where it
    applies, plan_open_loop's default) and/or ``step`` (``fast_path=False``), run one after
    the other per method in the same process."""
    from uamqp.methods import available_methods, options_for
    from uamqp.runner import hover_for, make_method_for, prepare
    from uamqp.scenarios import load_scenario
    from uamqp.scenarios.shipped import resolve_scenario

    have = set(available_methods())
    print(f"step kernel: {kernel_name()} (UAMQP_KERNEL=numpy forces the numpy reference)")
    print(f"{'scenario':34s} {'method':11s} {'route':5s} {'step':>7s} {'loop':>7s} "
          f"{'mean':>7s} {'p90':>7s} {'p99':>7s}  status")
    for name in scenarios:
        base = load_scenario(resolve_scenario(name))
        robot, th0, trajectory, payload = prepare(base)
        task, hover = base.task_spec(), hover_for(base, robot, th0)
        for m in methods:
            if m not in have:
                print(f"{name:34s} {m:11s} not installed")
                continue
            own = base.method.model_copy(update={
                "name": m, "options": options_for(m, base.method.name, base.method.options)})
            sc = base.model_copy(update={"method": own})
            for route in routes:
                plans = [plan_open_loop(make_method_for(sc, m, robot, task)[0], robot,
                                        trajectory, th0, task=task, options=sc.plan_options(),
                                        hover=hover, payload=payload,
                                        fast_path=route == "whole")
                         for _ in range(runs + 1)][1:]
                _print_route(name, m, route, plans)


def _print_route(name: str, method: str, route: str, plans: list) -> None:
    K = [p.steps_completed for p in plans]
    step = np.concatenate([(p.build_time_s + p.solve_time_s)[:k]
                           for p, k in zip(plans, K)]) * 1e6
    loop = np.concatenate([p.loop_time_s[:k] for p, k in zip(plans, K)]) * 1e6
    step, loop = step[np.isfinite(step)], loop[np.isfinite(loop)]
    head = f"{name:34s} {method:11s} {route:5s}"
    if not step.size:
        print(f"{head} {'-':>7s} {'-':>7s} {'-':>7s} {'-':>7s} {'-':>7s}  "
              f"{plans[-1].final_status}")
        return
    p90, p99 = np.percentile(loop, [90, 99])
    print(f"{head} {np.median(step):7.1f} {np.median(loop):7.1f} {loop.mean():7.1f} "
          f"{p90:7.1f} {p99:7.1f}  {plans[-1].final_status}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3000)
    ap.add_argument("--planar", action="store_true",
                    help="also the paper robot, planar base and free flyer")
    ap.add_argument("--scenarios", default="", help="comma-separated shipped scenarios: "
                    "step and whole-loop medians per method instead of the item profile")
    ap.add_argument("--methods", default="egj,qp-daqp,pink")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--routes", default="whole",
                    help="with --scenarios: comma-separated 'whole' (the compiled whole step "
                    "where it applies) and/or 'step' (the step-by-step route)")
    args = ap.parse_args()
    if args.scenarios:
        routes = args.routes.split(",")
        if not routes or set(routes) - {"whole", "step"}:
            ap.error(f"--routes {args.routes!r}: 'whole' and/or 'step', comma-separated")
        scenario_loops(args.scenarios.split(","), args.methods.split(","), args.runs, routes)
        return
    print(f"python {platform.python_version()}, pinocchio {pin.__version__}, numpy "
          f"{np.__version__}, {platform.processor() or platform.machine()}, step kernel "
          f"{kernel_name()}")
    robot = seven_dof_robot()
    # balanced (arm CoG under B, no weight moment about B): zero reaction torque is then
    # holdable; from an unbalanced posture egj's arm must keep accelerating (Eq. 31) and
    # the loop stops `diverged` after a few steps
    theta0 = balance_joints(robot, np.array([0.3, -0.5, 0.2, 0.8, -0.3, 0.6, 0.1]), [1, 2])
    profile(robot, TaskSpec(), theta0, args.repeats, [0.08, -0.05, 0.06])
    if args.planar:
        for base in ("planar", "free_flyer"):
            profile(paper_robot(base=base), PLANAR_TASK, np.array([0.6, -1.7333, 1.0273]),
                    args.repeats, [0.10, 0.0, 0.06])


if __name__ == "__main__":
    main()
