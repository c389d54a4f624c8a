"""The paper's open-loop IK (Sec. 5.1) over any :class:`~uamqp.robot.model.RobotModel`.

State X = (q on the configuration Lie group, h = [L; K_B] (6), hover integrators
(int (z - z_0), int e_R) (4), K_arm target (3)). At (X, t_k):

    dq, v_b = method(state(q), h, v_task, K_target)            Eq. 26 (gj) / Eqs. 29, 34 (egj)
    h', integ', K_arm' from the momentum model                 Eqs. 27-28, 31
    euler: q+ = q (+) v dt,  h+ = h + h' dt,  K_target+ = K_arm + K_arm' dt         (Eq. 33)
    heun:  predictor at q1 = q (+) v dt, then q+ = q (+) (v + v1)/2 dt (tangent space at q)

(+) is Pinocchio's Lie-group integrate for the arm joints; a free-flyer base steps on
R^3 x SO(3): p+ = p + R v_lin dt (the root's world velocity), R+ = R exp3(w dt) -- the paper's
Euler on (x, z, phi), which the planar base does exactly. SE(3)'s exp6 (``pin.integrate`` of a
free flyer) couples translation with rotation, another first-order scheme: on the s5 GJ line
it moves the joints 3e-5 rad away from the planar run. In Heun, v1's linear part is carried
from q1's frame to q's (R^T R1 v1_lin), so the two stages' world velocities are averaged.

with the task rows v_task = S [v_d; 0] + K [(p_d - p); log3(R_d R^T)] (K = 0 in the paper;
R_d the initial EE orientation). K_target starts at the arm's weight moment times dt (the
arm at rest, K_arm,-1 = 0, Eq. 33).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import pinocchio as pin

from uamqp import kernel
from uamqp.core.methods import IkMethod, StepResult
from uamqp.core.momentum_model import K_ARM, K_RATE, RATE_SIZE, MomentumModel
from uamqp.core.result import StepStatus
from uamqp.core.tasks import TaskSpec
from uamqp.errors import ParameterError
from uamqp.hover_pid import HoverPidParams
from uamqp.payload import Payload
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState

Integrator = Literal["euler", "heun"]


@dataclass(frozen=True)
class PlanOptions:
    """How the open-loop IK integrates its internal model.

    Attributes:
        dt_s: control step, s (paper: 1e-3 s).
        integrator: ``euler`` (paper) or ``heun`` (second order, two solves per step).
        ee_feedback_gain_per_s: K in v_task = v_d + K (p_d - p_model), 1/s (0 = paper).
    """

    dt_s: float = 1e-3
    integrator: Integrator = "euler"
    ee_feedback_gain_per_s: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.dt_s, (int, float)) and math.isfinite(self.dt_s)
                and 0 < self.dt_s <= 0.1):
            raise ParameterError("ik.dt_s", self.dt_s, "a number in (0, 0.1] s")
        if self.integrator not in ("euler", "heun"):
            raise ParameterError("ik.integrator", self.integrator, "'euler' or 'heun'")
        g = self.ee_feedback_gain_per_s
        if not (isinstance(g, (int, float)) and math.isfinite(g) and 0 <= g <= 0.5 / self.dt_s):
            raise ParameterError("ik.ee_feedback_gain_per_s", g,
                                 f"a number in [0, {0.5 / self.dt_s:g}] 1/s (0.5/dt)")


class Sample3(Protocol):
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


class Trajectory3(Protocol):
    """A 3-D EE trajectory: ``sample(t)`` gives p (m), v (m/s), a (m/s^2) as 3-vectors."""

    duration_s: float

    def sample(self, t: float) -> Sample3: ...


@dataclass(frozen=True)
class Plan:
    """Record of an open-loop core IK run (K = steps + 1 samples).

    Attributes:
        t, q, theta: (K,) s; (K, nq) the model's configuration; (K, n) arm coordinates.
        dtheta: (K, n) commanded arm rates, theta_{k+1} = theta_k + dtheta_k dt (the last row
            repeats the one before).
        h, ee_model, ee_des: (K, 6) model momentum; (K, 3) m, (K, 3) m.
        status: (K,) StepStatus values.
        tracking_residual, torque_residual, condition, build_time_s, solve_time_s: (K,).
        loop_time_s: (K,) the whole loop per step, s (perf_counter from one step's start to
            the next's, the last step's until the loop ends; NaN past the last step run).
        qp_source, qp_iterations: (K,) the index into ``uamqp.qp.formulation.QP_SOURCES``
            (shortcut, warm set, backend, polish, fallback) of the step's answer and the backend's
            iterations (both NaN for a method that is not a QP, iterations NaN when the
            shortcut answered; Heun: the later source of its two solves, their summed
            iterations).
        steps_completed, final_status, reason, ik_time_s: the steps done; ``completed`` or
            the status that stopped the run; why it stopped (else ""); the IK loop's wall
            time, s (the sum of ``loop_time_s``; its set-up, such as the compiled step's
            vectorised sampling of the whole path, is not in it).
    """

    t: np.ndarray
    q: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    h: np.ndarray
    ee_model: np.ndarray
    ee_des: np.ndarray
    status: np.ndarray
    tracking_residual: np.ndarray
    torque_residual: np.ndarray
    condition: np.ndarray
    build_time_s: np.ndarray
    solve_time_s: np.ndarray
    loop_time_s: np.ndarray
    qp_source: np.ndarray
    qp_iterations: np.ndarray
    steps_completed: int
    final_status: str
    reason: str
    ik_time_s: float


_SO3 = pin.liegroups.SO3()
_USABLE = frozenset(s for s in StepStatus if s.usable)
_VALUE = {s: s.value for s in StepStatus}  # a dict lookup is 5x faster than Enum.value


class ConfigurationIntegrator:
    """q (+) v dt (nq,) for one robot: arm joints by ``pin.integrate``; a free-flyer base on
    R^3 x SO(3) (module docstring); a planar base by ``pin.integrate`` (x, z, phi add
    exactly). Where every joint but a free-flyer base has nq = nv (revolute and prismatic
    joints, the base joints of a planar base), ``pin.integrate`` of those joints is q + v dt
    and is written so (one numpy call instead of a Lie-group pass)."""

    def __init__(self, robot: RobotModel) -> None:
        self.model = robot.model
        self.ff = robot.base == "free_flyer"
        nq, nv = robot.model.nq, robot.model.nv
        self.additive = (nq - 7 == nv - 6) if self.ff else (nq == nv)
        # a free flyer with additive joints: the compiled kernel's same steps (uamqp.kernel)
        self._compiled = (kernel.COMPILED.integrate_free_flyer
                          if kernel.COMPILED is not None and self.ff and self.additive else None)

    def __call__(self, q: np.ndarray, v: np.ndarray, dt: float,
                 R_root: np.ndarray | None = None) -> np.ndarray:
        """``R_root``: the free-flyer root's rotation at ``q`` if the caller holds it (else
        it is computed from q's quaternion)."""
        if self._compiled is not None:
            return self._compiled(q, v, dt, R_root)
        if not self.ff:
            return q + v * dt if self.additive else pin.integrate(self.model, q, v * dt)
        if self.additive:
            out = np.empty(q.shape[0])
            np.add(q[7:], v[6:] * dt, out=out[7:])
        else:
            va = v * dt
            va[:6] = 0.0
            out = pin.integrate(self.model, q, va)
        R = (pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix() if R_root is None
             else R_root)
        out[:3] = q[:3] + np.dot(R, v[:3]) * dt
        out[3:7] = _SO3.integrate(q[3:7], v[3:6] * dt)
        return out


def integrate_configuration(robot: RobotModel, q: np.ndarray, v: np.ndarray, dt: float
                            ) -> np.ndarray:
    """q (+) v dt (nq,) (:class:`ConfigurationIntegrator`; build one to step many times)."""
    return ConfigurationIntegrator(robot)(q, v, dt)


def transport_velocity(robot: RobotModel, q_to: np.ndarray, q_from: np.ndarray,
                       v: np.ndarray) -> np.ndarray:
    """v (nv,) given at ``q_from`` with its free-flyer linear part re-expressed in the root
    frame at ``q_to`` (same world velocity); other entries unchanged."""
    if robot.base != "free_flyer":
        return v
    out = v.copy()
    R_to = pin.Quaternion(q_to[6], q_to[3], q_to[4], q_to[5]).toRotationMatrix()
    R_from = pin.Quaternion(q_from[6], q_from[3], q_from[4], q_from[5]).toRotationMatrix()
    out[:3] = R_to.T @ (R_from @ v[:3])
    return out


class _Record:
    """Preallocated per-step arrays of a :class:`Plan`."""

    def __init__(self, K: int, nq: int, n: int) -> None:
        nan = np.nan
        self.q = np.full((K, nq), nan)
        self.theta = np.full((K, n), nan)
        self.dtheta = np.full((K, n), nan)
        self.h = np.full((K, 6), nan)
        self.ee = np.full((K, 3), nan)
        self.des = np.full((K, 3), nan)
        self.status = np.array([StepStatus.FAILED.value] * K, dtype=object)
        # per step: (tracking residual, torque residual, condition, build, solve) as a tuple
        # of floats (rows 0..k stored in order; numpy at the end), and the loop time
        self.steps: list[tuple[float, float, float, float, float]] = []
        self.loop_time = [nan] * K
        self.qp_source, self.qp_iter = np.full(K, nan), np.full(K, nan)

    def store_qp(self, k: int, info: dict[str, float], add: bool = False) -> None:
        """The QP answer's source and iterations of step k (``add``: a second solve)."""
        src = info.get("qp_source")
        if src is None and "qp_shortcut" in info:  # the keys before QP_SOURCES existed
            # (indices of uamqp.qp.formulation.QP_SOURCES: shortcut 0, backend 2, fallback 4)
            src = 0.0 if info["qp_shortcut"] else (4.0 if info["qp_fallback"] else 2.0)
        if src is None:
            return
        it = info.get("qp_iterations", math.nan)
        if add:
            src, it = max(src, self.qp_source[k]), it + self.qp_iter[k]
        self.qp_source[k], self.qp_iter[k] = src, it

    def store(self, k: int, state: RobotState, h: np.ndarray,
              p_des: np.ndarray, res: StepResult) -> None:
        """Step k's record (steps are stored in order, 0, 1, ..., each once)."""
        self.q[k] = state.q
        self.h[k] = h
        self.ee[k] = state.ee
        self.des[k] = p_des
        self.status[k] = _VALUE[res.status]
        self.steps.append((res.tracking_residual, res.torque_residual, res.condition,
                           res.build_time_s, res.solve_time_s))
        if res.info:
            self.store_qp(k, res.info)

    def add_times(self, k: int, res: StepResult) -> None:
        """Add a second solve's build and solve times to step k's (Heun)."""
        tr, tau, cond, build, solve = self.steps[k]
        self.steps[k] = (tr, tau, cond, build + res.build_time_s, solve + res.solve_time_s)

    def columns(self) -> np.ndarray:
        """(6, K): the five per-step scalars of ``steps`` and the loop time (NaN past the
        last step stored), each row contiguous."""
        out = np.full((6, len(self.loop_time)), np.nan)
        if self.steps:
            out[:5, : len(self.steps)] = np.array(self.steps).T
        out[5] = self.loop_time
        return out


class TaskCommand:
    """v_task of the task rows at one state: S [v_d; 0] + K [(p_d - p); log3(R_d R^T)]."""

    def __init__(self, task: TaskSpec, trajectory: Trajectory3, gain_per_s: float,
                 R_des: np.ndarray) -> None:
        self.task, self.trajectory, self.gain = task, trajectory, float(gain_per_s)
        self.R_des = np.array(R_des, dtype=float)
        self.pos = task.position_rows
        i = self.pos.tolist()  # a run of axes is a view, not a copy
        self._pos = (slice(i[0], i[-1] + 1) if i and i == list(range(i[0], i[-1] + 1))
                     else self.pos)
        self._plain = not task.orientation and not self.gain  # v_task = S v_d (the paper)
        self._all3 = i == [0, 1, 2]  # S = I: v_task is v_d itself

    def __call__(self, t: float, state: RobotState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p_d (3,), v_task (n_ee,), a_d (3,)) at time t (s); the sample's float arrays
        themselves (or views of them) in the paper's case (no gain, no orientation rows)."""
        s = self.trajectory.sample(t)
        if self._plain:
            v = s.v
            return s.p, (v if self._all3 else v[self._pos]), s.a
        p_d, a_d = np.asarray(s.p, dtype=float), np.asarray(s.a, dtype=float)
        v = np.asarray(s.v, dtype=float)
        if self.gain:
            v = v + self.gain * (p_d - state.ee)
        parts = [v[self._pos]]
        if self.task.orientation:
            w = self.gain * pin.log3(self.R_des @ state.R_e.T) if self.gain else np.zeros(3)
            parts.append(w)
        return p_d, np.concatenate(parts), a_d


def _check_inputs(method: IkMethod, robot: RobotModel, task: TaskSpec | None,
                  theta0: np.ndarray) -> tuple[TaskSpec, np.ndarray]:
    task = task or method.task
    if task != method.task:
        raise ParameterError("task", task, f"the method's own task {method.task}")
    if method.robot is not robot:
        raise ParameterError("robot", robot.name, "the robot the method was made for")
    th = np.asarray(theta0, dtype=float).reshape(-1)
    if th.shape != (robot.n,) or not np.isfinite(th).all():
        raise ParameterError("theta0", np.asarray(theta0).tolist(),
                             f"{robot.n} finite arm coordinates (rad or m)")
    return task, th


def plan_open_loop(method: IkMethod, robot: RobotModel, trajectory: Trajectory3,
                        theta0: np.ndarray, *, task: TaskSpec | None = None,
                        options: PlanOptions | None = None,
                        hover: HoverPidParams | None = None, payload: Payload | None = None,
                        base0: np.ndarray | None = None,
                        progress: Callable[[float], None] | None = None,
                        fast_path: bool = True) -> Plan:
    """Run ``method`` over ``trajectory`` on its internal momentum model (module docstring).

    Args:
        theta0: (n,) initial arm coordinates; base0: base pose (see
            :meth:`RobotModel.base_configuration`); hover: gains (Table 2 by default);
        payload: the load (its force from the grasp on); progress: called with a fraction.
        fast_path: let the compiled kernel take each whole Euler step where it can
            (:func:`compiled_loop`); False keeps the step-by-step route, the reference that
            tests/test_fast_path.py pins it to.

    Stops at the first step whose status is not usable, or whose state is not finite
    (``failed``), with ``final_status`` and ``reason`` naming why.
    """
    task, th0 = _check_inputs(method, robot, task, theta0)
    opts = options or PlanOptions()
    dt = opts.dt_s
    n_steps = int(round(trajectory.duration_s / dt))
    state = RobotState(robot)
    q = robot.configuration(th0, base0)
    state.update(q)
    model = MomentumModel(robot, hover or HoverPidParams(), payload,
                              z_ref_m=float(state.r_B[2]), R_ref=state.R_B)
    command = TaskCommand(task, trajectory, opts.ee_feedback_gain_per_s, state.R_e)
    K = n_steps + 1
    rec = _Record(K, robot.nq, robot.n)
    loop = _Loop(method, robot, state, model, command, dt, opts.integrator == "heun")
    if fast_path:
        loop.fast = compiled_loop(method, state, model, command, opts)
    x = np.zeros(STATE_SIZE)  # X = (h, integ, K_target) (module docstring)
    x[K_TARGET] = state.arm_gravity_moment * dt  # at rest: K_arm,-1 = 0 (Eq. 33)
    method.reset()
    final, reason, completed, ik_time = _drive(loop, rec, q, x, n_steps, progress)
    for k in range(completed if completed == K else completed + 1):
        rec.theta[k] = robot.arm_coordinates(rec.q[k])
    track, torque, cond, build, solve, loop = rec.columns()
    return Plan(t=dt * np.arange(K), q=rec.q, theta=rec.theta, dtheta=rec.dtheta, h=rec.h,
                ee_model=rec.ee, ee_des=rec.des, status=rec.status,
                tracking_residual=track, torque_residual=torque, condition=cond,
                build_time_s=build, solve_time_s=solve, loop_time_s=loop,
                qp_source=rec.qp_source, qp_iterations=rec.qp_iter,
                steps_completed=completed, final_status=final, reason=reason,
                ik_time_s=ik_time)


def _drive(loop: _Loop, rec: _Record, q: np.ndarray, x: np.ndarray, n_steps: int,
           progress: Callable[[float], None] | None) -> tuple[str, str, int, float]:
    """Steps 0..n_steps of ``loop`` from (q, X), the compiled whole step (``loop.fast``) taking
    every run of steps it can and the Python route the others (a step the kernel declined,
    the last one). Each step's loop time runs from its start to the next's (the last one's
    to the end). Returns (final status, reason, steps completed, wall time s)."""
    K = n_steps + 1
    final, reason, completed = "completed", "", 0
    report = max(1, n_steps // 50)
    loop_time = rec.loop_time
    clock = time.perf_counter
    fast, declined, samples = loop.fast, -1, None
    if fast is not None:  # the whole path at once, vectorised: set-up, before the loop
        samples = command_samples(loop.command.trajectory, loop.dt, K)
        kin, jac = loop.state.compute_kinematics, loop.state.uav_joint_jacobian
        arrays = (rec.q, rec.h, rec.ee, rec.des, rec.dtheta, rec.status, rec.qp_source,
                  rec.qp_iter)
    t_start = t_k = clock()  # t_k: the start of step k
    k = 0
    while k < K:
        if fast is not None and k < n_steps and k != declined:
            k_next, t_k = fast.run(k, n_steps, q, x, samples, arrays, rec.steps, loop_time,
                                   kin, jac, progress, report, n_steps, t_k)
            if k_next > k:  # the method told the last rate applied (QP: dq_prev)
                loop.method.commit(rec.dtheta[k_next - 1])
                q, x = fast.q_next, fast.x_next
                completed = k_next
            k = declined = k_next  # the Python route takes step k_next
            continue
        out = loop.step(k, q, x, rec, k == n_steps)
        if isinstance(out, str):  # the step could not be used
            final, reason = out, loop.reason
            break
        if out is None:  # last sample recorded
            completed = K
            break
        q, x = out
        completed = k + 1
        if progress is not None and k % report == 0:
            progress(k / max(n_steps, 1))
        t_now = clock()
        loop_time[k] = t_now - t_k
        t_k = t_now
        k += 1
    t_end = clock()
    loop_time[min(completed, K - 1)] = t_end - t_k
    if progress is not None:
        progress(1.0)
    return final, reason, completed, t_end - t_start


def command_samples(trajectory: Trajectory3, dt: float, K: int) -> np.ndarray:
    """(K, 9): (p_d, v_d, a_d) of ``trajectory`` at t = k dt, k = 0..K-1, through its
    ``sample_many`` where it has one (vectorised; equal to ``sample`` to rounding), else
    ``sample`` per step."""
    t = dt * np.arange(K)
    many = getattr(trajectory, "sample_many", None)
    if many is not None:
        P, V, A = many(t)
        return np.ascontiguousarray(np.hstack((P, V, A)), dtype=float)
    out = np.empty((K, 9))
    for k, tk in enumerate(t.tolist()):
        s = trajectory.sample(tk)
        out[k, :3], out[k, 3:6], out[k, 6:] = s.p, s.v, s.a
    return out


# the planner's model state X = (h (6), hover integrators (4), K_arm target (3)); its rate is
# the first STATE_SIZE entries of a MomentumModel.rates_into buffer (same layout)
STATE_SIZE = 13
H, INTEG, K_TARGET = slice(0, 6), slice(6, 10), slice(10, 13)


def compiled_loop(method: IkMethod, state: RobotState, model: MomentumModel,
                  command: TaskCommand, options: PlanOptions):
    """The compiled whole Euler step (``kernel.COMPILED.PlanLoop``, src/kernel/step_kernel.cpp)
    of ``method`` bound to this run's state and model, or None where it does not apply: the
    numpy reference, a method without a compiled step (``method.compiled_step``: gj and egj,
    and the QPs without limit objects or a posture term), Heun, a payload, orientation rows,
    or a joint whose q is not additive. It composes the same compiled pieces the
    step-by-step route calls (State, the method's rows and solve, the rate check, Rates, the
    integrator, Eq. 33), Pinocchio's calls made in Python (``state.compute_kinematics``) and,
    for a QP past a rejected KKT shortcut, the method's own ``StepQp.solve``: one kernel call
    per run of steps instead of some twenty Python calls per step. A step it does not
    plainly take it leaves to the step-by-step route."""
    robot = state.robot
    if (kernel.COMPILED is None or options.integrator != "euler" or command.task.orientation
            or not ConfigurationIntegrator(robot).additive):
        return None
    step, rates = method.compiled_step(state), model.compiled_rates(state)
    if step is None or rates is None:
        return None
    data = state.data
    return kernel.COMPILED.PlanLoop(
        state.kernel_state, step, rates, float(options.dt_s), command.gain,
        [int(i) for i in command.pos], state.R_root is not None,
        data.oMf[robot.uav_frame].rotation, data.oMf[robot.uav_frame].translation,
        data.oMf[robot.ee_frame].translation, robot.nq)


class _Loop:
    """One step of the open-loop IK (Euler or Heun); every workspace built once. ``fast``:
    the compiled whole step (:func:`compiled_loop`), tried first, or None."""

    def __init__(self, method: IkMethod, robot: RobotModel, state: RobotState,
                 model: MomentumModel, command: TaskCommand, dt: float, heun: bool) -> None:
        self.method, self.robot, self.state, self.model = method, robot, state, model
        self.command, self.dt, self.heun = command, dt, heun
        self.reason = ""
        self.integrate = ConfigurationIntegrator(robot)
        nb = robot.nb
        self._v, self._v1 = np.zeros(robot.nv), np.zeros(robot.nv)
        self._rates, self._rates1 = np.zeros(RATE_SIZE), np.zeros(RATE_SIZE)
        self._nb = nb
        self.fast = None

    def _stage(self, t: float, q: np.ndarray, x: np.ndarray, v: np.ndarray,
               rates: np.ndarray) -> tuple[StepResult, np.ndarray, bool]:
        """Solve at (q, X, t): v (nv,) and the model's rates written into ``v`` and
        ``rates`` if the step is usable (the third value)."""
        state = self.state
        state.update(q)
        p_des, v_task, a_des = self.command(t, state)
        if self.model.payload is not None:  # the load's force, for limits that need it
            self.method.set_ee_force(self.model.load_force(state, t, a_des))
        h = x[H]
        res = self.method.solve(state, h, v_task, x[K_TARGET])
        usable = res.status in _USABLE
        if usable:
            v[: self._nb] = res.base_rate
            v[self._nb:] = res.dq
            self.model.rates_into(state, v, h, x[INTEG], t, a_des, rates)
        return res, p_des, usable

    @staticmethod
    def _advance(x: np.ndarray, rates: np.ndarray, dt: float) -> np.ndarray:
        """X + X' dt; K_target+ = K_arm + K_arm' dt (Eq. 33). On Python floats (13 products
        and sums: numpy's per-call overhead is the whole cost at this size), a new array."""
        r, xs = rates.tolist(), x.tolist()
        return np.array([r[0] * dt + xs[0], r[1] * dt + xs[1], r[2] * dt + xs[2],
                         r[3] * dt + xs[3], r[4] * dt + xs[4], r[5] * dt + xs[5],
                         r[6] * dt + xs[6], r[7] * dt + xs[7], r[8] * dt + xs[8],
                         r[9] * dt + xs[9],  # h, integ
                         r[10] * dt + r[13], r[11] * dt + r[14], r[12] * dt + r[15]])  # Eq. 33

    def step(self, k: int, q: np.ndarray, x: np.ndarray, rec: _Record, last: bool):
        """Record step k; returns the next (q, X), None after the last sample, or the status
        string that stops the run."""
        dt, robot = self.dt, self.robot
        t = k * dt
        v, rates = self._v, self._rates
        res, p_des, usable = self._stage(t, q, x, v, rates)
        rec.store(k, self.state, x[H], p_des, res)
        if not usable:
            self.reason = res.reason
            return res.status.value
        if last:  # nothing follows: hold the last applied rate
            rec.dtheta[k] = rec.dtheta[k - 1] if k > 0 else res.dq
            return None
        if not self.heun:
            rec.dtheta[k] = dq = res.dq
            q_next = self.integrate(q, v, dt, self.state.R_root)
            x_next = self._advance(x, rates, dt)
        else:
            q1 = self.integrate(q, v, dt)
            res1, _, usable1 = self._stage(t + dt, q1, self._advance(x, rates, dt),
                                           self._v1, self._rates1)
            if not usable1:
                rec.status[k] = res1.status.value
                self.reason = res1.reason
                return res1.status.value
            rec.add_times(k, res1)
            if res1.info:
                rec.store_qp(k, res1.info, add=True)
            vm = 0.5 * (v + transport_velocity(robot, q, q1, self._v1))
            rec.dtheta[k] = dq = vm[self.state.iv_arm]
            q_next = self.integrate(q, vm, dt)
            x_next = self._advance(x, 0.5 * (rates + self._rates1), dt)
            x_next[K_TARGET] = rates[K_ARM] + 0.5 * (rates[K_RATE] + self._rates1[K_RATE]) * dt
        self.method.commit(dq)
        # finite check of q and the whole model state X through two dot products (inf or NaN
        # anywhere makes them non-finite)
        if not math.isfinite(np.dot(q_next, q_next) + np.dot(x_next, x_next)):
            rec.status[k] = StepStatus.FAILED.value
            self.reason = f"the model state is not finite after step {k} (t = {t:g} s)"
            return StepStatus.FAILED.value
        return q_next, x_next
