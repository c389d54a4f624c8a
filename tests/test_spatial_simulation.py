"""Physics and contracts of the 3-D validation simulator (uamqp.simulation.validation):
equivalence with the planar simulator, momentum conservation, statics, the UAV's own
Newton-Euler equation, Lie-group convergence order, payload, named errors."""

import numpy as np
import pinocchio as pin
import pytest

from uamqp.errors import ParameterError, SimulationError
from uamqp.hover_pid import HoverPidParams, PidGains, SpatialHover
from uamqp.payload import PayloadParams
from uamqp.robot.initial import balanced_last_joint
from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
from uamqp.robot.table1 import UamParams
from uamqp.simulation import SimulationSettings
from uamqp.simulation.validation import ValidationSimulator, arm_configuration, dexpinv_se3

PARAMS = UamParams.table1(3)
Q0 = balanced_last_joint(paper_robot(PARAMS), [0.6, -1.7333])
G = 9.81


def _inertia(diag, off):
    inertia = np.diag(diag)
    inertia[0, 1] = inertia[1, 0] = off
    inertia[1, 2] = inertia[2, 1] = -off / 2
    return inertia.tolist()


def seven_dof(gravity: float = G):
    """A 7-DOF arm with z, y, x and oblique joint axes, offsets, full 3x3 inertias, on a
    free flyer whose UAV inertia is not diagonal either."""
    axes = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0), (0.6, 0.0, 0.8)]
    links = tuple(LinkSpec3D(
        joint_type="revolute", axis=ax,
        offset_xyz_m=(0.02 * (i % 2), -0.015 * (i % 3 == 1), -0.08 if i else -0.02),
        offset_rpy_rad=(0.1 * (i % 2), -0.05 * (i % 3), 0.2 * (i == 4)),
        mass_kg=0.6 - 0.05 * i, com_xyz_m=(0.01, -0.005 * i, -0.04),
        inertia_kgm2=_inertia([2e-3 + 5e-5 * i, 1.8e-3, 1.2e-3], 2e-4))
        for i, ax in enumerate(axes))
    spec = ParametricUam(links=links, ee_xyz_m=(0.0, 0.01, -0.06), uav_mass_kg=3.0,
                         uav_inertia_kgm2=_inertia([0.05, 0.06, 0.09], 0.004),
                         mount_xyz_m=(0.03, -0.02, -0.05), gravity_mps2=gravity, name="seven")
    return build_parametric(spec, "free_flyer")


def off_centre(robot):
    """``robot`` with a mounting plate fixed to the UAV (Pinocchio merges it into the root
    body) and B moved off the root joint origin."""
    from dataclasses import replace

    from uamqp.robot.model import UAV_COG_FRAME

    model = robot.model.copy()
    model.appendBodyToJoint(robot.uav_joint, pin.Inertia(
        0.4, np.array([0.05, -0.03, -0.04]), np.diag([4e-4, 3e-4, 5e-4])), pin.SE3.Identity())
    B = model.addFrame(pin.Frame(UAV_COG_FRAME + "_moved", robot.uav_joint, pin.SE3(
        np.eye(3), np.array([0.01, -0.02, 0.015])), pin.FrameType.OP_FRAME))
    return replace(robot, model=model, uav_frame=B)


def robot_named(name: str, gravity: float = G):
    """``seven`` (the 7-DOF arm with B off the root CoG) or a shipped example robot (skipped
    when the optional ``robots`` extra is absent), with gravity |g| = ``gravity``."""
    from dataclasses import replace

    from uamqp.robot import example_robot, robots_available

    if name == "seven":
        return off_centre(seven_dof(gravity))
    if not robots_available():
        pytest.skip("example-robot-data is not installed (pip install 'uamqp[robots]')")
    robot = example_robot(name)
    model = robot.model.copy()
    model.gravity = pin.Motion(np.array([0.0, 0.0, -gravity]), np.zeros(3))
    return replace(robot, model=model)


def swing(n: int, duration_s: float, sample_dt_s: float, amp: float = 0.9, seed: int = 1):
    """Smooth joint motion starting at rest: theta_i = a_i (1 - cos w_i t)."""
    t = np.arange(0.0, duration_s + sample_dt_s / 2, sample_dt_s)
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.4, 1.0, n) * amp * np.cos(rng.uniform(0.0, 6.0, n))
    w = rng.uniform(2.0, 5.0, n)
    return t, (1.0 - np.cos(np.outer(t, w))) * a


def paper_swing(duration_s: float = 1.0):
    """A smooth swing of the paper's 3-DOF arm from its canonical line start (1 ms samples)."""
    t = np.linspace(0.0, duration_s, int(round(duration_s * 1000)) + 1)
    s = np.sin(np.pi * t / (2 * duration_s)) ** 2
    return t, Q0 + s[:, None] * np.array([0.8, -0.6, 0.5])


def yawed_base(yaw: float, p=(0.4, -0.3, 1.5)):
    quat = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, 0.0, yaw)).coeffs()
    return np.r_[p, quat]


def full_state(robot, res, k):
    """(q, v) of the simulated robot at record k."""
    q = np.r_[res.q_base[k], arm_configuration(robot, res.theta[k][None])[0]]
    return q, np.r_[res.v_base[k], res.dtheta_replay[k]]


def world_momentum(robot, res):
    """(N, 9): world linear momentum, angular momentum about the world origin, system CoG."""
    model, data = robot.model, robot.model.createData()
    out = []
    for k in range(res.t.size):
        q, v = full_state(robot, res, k)
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        c = data.com[0]
        out.append(np.r_[hg.linear, hg.angular + np.cross(c, hg.linear), c])
    return np.array(out)


# -- planar equivalence ---------------------------------------------------------------------
# The planar base is pinned to the deleted planar simulator's outputs by tests/test_one_core.py;
# here the free flyer, started in the x-z plane, must reproduce the planar base.
DESIRED = np.tile([0.15, 0.0, -0.35], (1, 1))


@pytest.fixture(scope="module")
def planar_reference():
    t, th = paper_swing(1.0)
    return t, th, {mode: ValidationSimulator(paper_robot(PARAMS, "planar"),
                                             SimulationSettings(mode=mode)).run(
        t, th, desired=lambda ts: np.tile(DESIRED, (ts.size, 1)))
        for mode in ("pid", "ideal")}


def _assert_planar_equal(res, ref):
    """res (free flyer) equals ref (planar base) in the plane; nothing leaves the plane."""
    for key in ("r_B", "ee", "reaction_force", "U", "tau", "rpy"):
        np.testing.assert_allclose(getattr(res, key), getattr(ref, key), rtol=0, atol=1e-9,
                                   err_msg=key)
    np.testing.assert_allclose(res.theta, ref.theta, rtol=0, atol=1e-12)
    for out_of_plane in (res.r_B[:, 1], res.rpy[:, 0], res.rpy[:, 2], res.ee[:, 1],
                         res.tau[:, 0], res.tau[:, 2], res.reaction_force[:, 1],
                         res.U[:, 1], res.U[:, 3], res.w_B[:, 0], res.w_B[:, 2]):
        assert np.abs(out_of_plane).max() < 1e-12


@pytest.mark.parametrize("mode", ["pid", "ideal"])
def test_planar_equivalence_open_loop(planar_reference, mode):
    t, th, refs = planar_reference
    ref = refs[mode]
    res = ValidationSimulator(paper_robot(PARAMS, "free_flyer"), SimulationSettings(mode=mode)
                              ).run(t, th, desired=lambda ts: np.tile(DESIRED, (ts.size, 1)))
    assert res.t.shape == ref.t.shape
    _assert_planar_equal(res, ref)
    np.testing.assert_allclose(res.ee_error, ref.ee_error, rtol=0, atol=1e-9)
    m, mr = res.metrics(), ref.metrics()
    for key in ("max_base_dx_m", "max_base_dz_m", "max_base_phi_rad", "max_ee_error_m",
                "max_reaction_torque_Nm", "final_base_dx_m"):
        assert abs(m[key] - mr[key]) < 1e-9, key
    assert mr["max_base_dx_m"] > 1e-3  # the base really moved: not vacuous


def test_planar_equivalence_closed_loop():
    """Rate jumps every control step (the servo's internal impulse) match the planar base."""
    def rates(t):
        return 0.6 * np.sin(2 * np.pi * t) * np.array([1.0, -0.5, 0.8])

    ref, n_ref = ValidationSimulator(paper_robot(PARAMS, "planar")).run_closed_loop(
        lambda k, t, q, v, dq: rates(t), Q0, duration_s=0.4, control_dt_s=2e-3)
    res, n = ValidationSimulator(paper_robot(PARAMS, "free_flyer")).run_closed_loop(
        lambda k, t, q, v, dq: rates(t), Q0, duration_s=0.4, control_dt_s=2e-3)
    assert n == n_ref == 200
    _assert_planar_equal(res, ref)
    np.testing.assert_allclose(res.dtheta_replay, ref.dtheta_replay, rtol=0, atol=1e-12)


def test_planar_equivalence_with_payload():
    """Loaded model after the grasp and the support spring at the actual EE height."""
    t, th = paper_swing(1.0)
    pp = PayloadParams(mass_kg=0.2, spring_stiffness_N_per_m=200.0, grasp_time_s=0.3)
    z_grasp = -0.30
    ref = ValidationSimulator(paper_robot(PARAMS, "planar"), payload=pp).run(
        t, th, payload_z_grasp_m=z_grasp)
    res = ValidationSimulator(paper_robot(PARAMS, "free_flyer"), payload=pp).run(
        t, th, payload_z_grasp_m=z_grasp)
    _assert_planar_equal(res, ref)
    np.testing.assert_allclose(res.contact_force, ref.contact_force, rtol=0, atol=1e-9)
    assert res.contact_force.max() > 0.5 and np.all(res.contact_force[res.t < 0.3] == 0)


# -- 3-D physics ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["seven", "hextilt_flying_arm_5"])
def test_free_floating_conserves_momentum_3d(name):
    """g = 0, mode free: world linear and angular momentum constant, the CoG moves uniformly,
    while the arm (7-DOF mixed axes; the URDF hextilt's 5-DOF) turns the base about 3 axes."""
    robot = robot_named(name, gravity=0.0)
    t, th = swing(robot.n, 1.0, 1e-3, amp=1.2)
    res = ValidationSimulator(robot, SimulationSettings(mode="free")).run(t, th)
    h = world_momentum(robot, res)
    np.testing.assert_allclose(h[:, :6] - h[0, :6], 0.0, rtol=0, atol=1e-10)
    v_com = h[0, :3] / robot.total_mass_kg
    np.testing.assert_allclose(h[:, 6:] - h[0, 6:] - np.outer(res.t, v_com), 0.0, rtol=0,
                               atol=1e-10)
    m = res.metrics()
    assert m["max_base_phi_rad"] > 0.01 and m["max_base_tilt_rad"] > 0.005  # not vacuous
    assert min(m[f"max_reaction_torque_{a}_Nm"] for a in "xyz") > 1e-3


def test_closed_loop_rate_jumps_conserve_momentum_3d():
    """Each commanded rate jump is an internal impulse: world momentum unchanged by it."""
    robot = seven_dof(gravity=0.0)
    rng = np.random.default_rng(7)
    steps = rng.normal(size=(40, robot.n)) * 0.8

    def controller(k, t, q, v, dq_prev):
        assert q.shape == (robot.nq,) and v.shape == (robot.nv,)
        np.testing.assert_allclose(v[robot.nb:], dq_prev)
        return steps[k // 10]  # a new rate every 10 ms

    res, done = ValidationSimulator(robot, SimulationSettings(mode="free")
                                           ).run_closed_loop(controller, np.zeros(robot.n),
                                                             duration_s=0.3, control_dt_s=1e-3)
    assert done == 300
    h = world_momentum(robot, res)
    np.testing.assert_allclose(h[:, :6], 0.0, rtol=0, atol=1e-10)  # starts at rest
    assert np.abs(res.v_base).max() > 0.05


@pytest.mark.parametrize("base", ["planar", "free_flyer"])
def test_static_equilibrium_under_pid(base):
    """The paper robot hanging straight down (arm CoG on the vertical through B): under PID
    the base stays put, at any initial yaw and position."""
    robot = paper_robot(PARAMS, base)
    base0 = yawed_base(0.6) if base == "free_flyer" else np.array([0.4, 1.5, 0.0])
    t = np.linspace(0.0, 1.0, 101)
    res = ValidationSimulator(robot).run(t, np.zeros((t.size, 3)), base0=base0)
    m = res.metrics()
    assert {"max_ee_error_m", "max_base_dx_m", "max_base_dy_m", "max_base_dz_m",
            "max_base_tilt_rad", "max_base_yaw_rad", "max_base_phi_rad",
            "max_reaction_torque_Nm", "max_reaction_torque_x_Nm", "max_reaction_torque_y_Nm",
            "max_reaction_torque_z_Nm", "final_base_dx_m"} <= set(m)
    assert np.isnan(m["max_ee_error_m"]) and np.isnan(res.ee_des).all()  # no desired path
    for key in ("max_base_dx_m", "max_base_dy_m", "max_base_dz_m", "max_base_tilt_rad",
                "max_base_yaw_rad", "max_base_phi_rad", "max_reaction_torque_Nm"):
        assert m[key] < 1e-9, key
    np.testing.assert_allclose(res.U[:, 0], PARAMS.total_mass_kg * G, rtol=1e-12)
    np.testing.assert_allclose(res.reaction_force, np.tile([0, 0, -PARAMS.arm_mass_kg * G],
                                                           (t.size, 1)), rtol=0, atol=1e-9)


def test_ideal_mode_locks_attitude_and_height_3d():
    """ideal: rotation and z of B locked at a yawed start, B free in world x and y; nothing
    pushes it, so the world horizontal momentum stays constant (near zero: the spline's
    slope at t = 0 is not exactly zero)."""
    robot = seven_dof()
    t, th = swing(robot.n, 0.5, 1e-3)
    res = ValidationSimulator(robot, SimulationSettings(mode="ideal")).run(
        t, th, base0=yawed_base(0.8))
    m = res.metrics()
    assert m["max_base_phi_rad"] < 1e-12 and m["max_base_dz_m"] < 1e-12
    assert m["max_base_dx_m"] > 1e-3 and m["max_base_dy_m"] > 1e-3
    h = world_momentum(robot, res)
    assert np.abs(h[0, :2]).max() < 1e-6
    np.testing.assert_allclose(h[:, :2] - h[0, :2], 0.0, rtol=0, atol=1e-10)


def test_hover_controller_is_eq2_in_the_planar_case():
    """Along a free-flyer run of the planar robot, the recorded U1 and the phi-sense torque
    -U3 equal Eq. 2 (Table 2 gains, gravity feed-forward) written out on the recorded state,
    sample by sample."""
    t, th = paper_swing(1.0)
    robot = paper_robot(PARAMS, "free_flyer")
    res = ValidationSimulator(robot).run(t, th, base0=np.array([0.0, 0.0, 2.0]))
    phi, dphi, iphi = -res.rpy[:, 1], -res.w_B[:, 1], -res.pid_integral[:, 2]
    U1 = (robot.total_mass_kg * G - 37.0 * (res.r_B[:, 2] - 2.0) - 18.0 * res.v_B[:, 2]
          - 8.0 * res.pid_integral[:, 0])  # Eq. 2 + feed-forward
    U2 = -40.0 * phi - 3.0 * dphi - 35.0 * iphi  # Eq. 2
    np.testing.assert_allclose(res.U[:, 0], U1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(-res.U[:, 2], U2, rtol=0, atol=1e-12)
    assert np.abs(U2).max() > 0.1 and np.abs(res.U[:, [1, 3]]).max() == 0.0


def test_hover_torque_is_spatial_hover_with_axis_gains_and_trim(monkeypatch):
    """The simulator's body torque is SpatialHover.torque on the recorded state (per-axis
    gains, a trim); were SpatialHover's law to change, the plain-float copy steps aside."""
    import uamqp.simulation.validation as spatial

    robot = seven_dof()
    hp = HoverPidParams(roll=PidGains(30.0, 2.0, 10.0), pitch=PidGains(45.0, 4.0, 20.0),
                        yaw=PidGains(5.0, 1.0, 0.5), torque_trim_Nm=(0.05, -0.1, 0.02))
    t, th = swing(robot.n, 0.2, 1e-3)

    def check(hover_cls):
        sim = ValidationSimulator(robot, hover=hp)
        res = sim.run(t, th, base0=yawed_base(0.4))
        R = res.rotations()
        hover = hover_cls(hp, robot.total_mass_kg, G, res.r_B[0, 2], R[0])
        want = [hover.torque(pin.log3(R[0].T @ Rk), w, i)
                for Rk, w, i in zip(R, res.w_B, res.pid_integral[:, 1:])]
        np.testing.assert_allclose(res.U[:, 1:], want, rtol=0, atol=1e-10)
        assert np.abs(res.U[:, 1:] - res.U[0, 1:]).max() > 0.01  # the PID acted
        return sim

    sim = check(SpatialHover)
    assert sim._torque == sim._torque_fast

    class Shifted(SpatialHover):
        def torque(self, e_R, w_body, int_e_R):
            return super().torque(e_R, w_body, int_e_R) + 0.3

    monkeypatch.setattr(spatial, "SpatialHover", Shifted)
    sim = check(Shifted)
    assert sim._torque == sim._torque_reference


@pytest.mark.parametrize("name", ["seven", "hextilt_flying_arm_5"])
def test_reaction_torque_satisfies_uav_newton_euler(name):
    """The RNEA reaction wrench equals what the UAV body's own Newton-Euler equation needs,
    with its accelerations from central differences of the recorded motion:
    Y_B (A_B - g_B) + V_B x* Y_B V_B = thrust wrench + arm wrench (about B, body frame).
    A fixed mounting plate merged into the root body and a point B off the joint origin make
    the root body's CoG differ from B (as for a URDF whose B is the root link's own CoG)."""
    robot = robot_named(name)
    t, th = swing(robot.n, 0.3, 1e-3, amp=1.2)
    dt = 1e-4
    res = ValidationSimulator(robot, SimulationSettings(dt_s=dt)).run(
        t, th, base0=yawed_base(0.5), record_every=1)
    model = robot.model
    # The root body (Pinocchio merges fixed links into it), expressed in the frame at B.
    Y_B = model.frames[robot.uav_frame].placement.actInv(model.inertias[robot.uav_joint])
    R = res.rotations()
    V = np.column_stack((np.einsum("kji,kj->ki", R, res.v_B), res.w_B))  # body twist at B
    A = (V[2:] - V[:-2]) / (2 * dt)  # d/dt of body-frame coordinates: spatial acceleration
    hover = SpatialHover(HoverPidParams(), robot.total_mass_kg, G, res.r_B[0, 2], R[0])
    tau_pred, force_pred = [], []
    for k in range(1, res.t.size - 1):
        g_B = pin.Motion(R[k].T @ np.array([0.0, 0.0, -G]), np.zeros(3))
        v = pin.Motion(V[k])
        f = Y_B * (pin.Motion(A[k - 1]) - g_B) + v.cross(Y_B * v)
        tau_pred.append(f.angular - res.U[k, 1:])
        force_pred.append(R[k] @ (f.linear - np.array([0.0, 0.0, res.U[k, 0]])))
        e_R = pin.log3(R[0].T @ R[k])
        np.testing.assert_allclose(res.U[k, 1:], hover.torque(e_R, res.w_B[k],
                                                               res.pid_integral[k, 1:]),
                                   rtol=0, atol=1e-12)
    scale = np.abs(res.tau).max()
    assert np.abs(res.tau).max(axis=0).min() > 1e-3  # all three components act
    # Central differences at 1e-4 s: O(dt^2) error, 2e-6 of the scale on the hextilt (it
    # falls 25x at dt / 5); dropping the B x F transfer alone gives errors ~1e-2 N m.
    np.testing.assert_allclose(res.tau[1:-1], tau_pred, rtol=0, atol=1e-5 * scale)
    np.testing.assert_allclose(res.reaction_force[1:-1], force_pred, rtol=0,
                               atol=1e-5 * np.abs(res.reaction_force).max())


def test_payload_held_at_rest_in_3d():
    """Grasped at the spring's equilibrium (z_grasp = EE height), the load's weight is
    carried by the spring: the contact force is m_c g, the arm's wrench on the UAV its own
    weight only, and the yawed base stays put -- the loaded model is in use after the grasp
    (were it not, the spring would lift the UAM)."""
    robot = paper_robot(PARAMS, "free_flyer")
    pp = PayloadParams(mass_kg=0.3, spring_stiffness_N_per_m=500.0, grasp_time_s=0.2)
    base0 = yawed_base(-0.4)
    t = np.linspace(0.0, 0.6, 61)
    sim = ValidationSimulator(robot, payload=pp)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(np.zeros(3), base0))
    z_ee = float(data.oMf[robot.ee_frame].translation[2])
    res = sim.run(t, np.zeros((t.size, 3)), payload_z_grasp_m=z_ee, base0=base0)
    after = res.t >= 0.2
    np.testing.assert_allclose(res.contact_force[after], pp.mass_kg * G, rtol=1e-12)
    assert np.all(res.contact_force[~after] == 0.0)
    np.testing.assert_allclose(res.reaction_force[:, 2], -PARAMS.arm_mass_kg * G, rtol=1e-12)
    m = res.metrics()
    assert m["max_base_dz_m"] < 1e-12 and m["max_base_phi_rad"] < 1e-12
    assert m["max_reaction_torque_Nm"] < 1e-12


@pytest.mark.parametrize("mode", ["pid", "free"])
def test_base_accelerations_satisfy_the_base_rows(mode, rng):
    """Independent check of the base solve and of the f_ext frames: with the simulator's a_b
    and the imposed theta'', the base rows of RNEA equal Q_b = J_Bb^T W + J_Eb^T F_c e_z,
    W the world wrench at B (thrust U1 R_B e_z, torque R_B tau_body) from B's Jacobian,
    for a root body whose CoG is not B, before and after the grasp."""
    robot = off_centre(seven_dof())
    sim = ValidationSimulator(robot, SimulationSettings(mode=mode),
                                     payload=PayloadParams(grasp_time_s=0.1))
    sim._prepare(yawed_base(0.2), np.zeros(robot.n), payload_z_grasp_m=10.0)
    nb, lwa = robot.nb, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for ws in (sim._free, sim._loaded):
        model, data = ws.model, ws.model.createData()
        for _ in range(5):
            quat = rng.normal(size=4)
            qb = np.r_[rng.normal(size=3), quat / np.linalg.norm(quat)]
            y = np.r_[np.zeros(nb), rng.normal(size=nb), 0.1 * rng.normal(size=4)]
            qa, va, aa = (rng.normal(size=robot.n) for _ in range(3))
            a_b, U1, tau_body, fz = sim._deriv(ws, qb, y, qa, va, aa, np.zeros(2 * nb + 4))
            q, v, a = np.r_[qb, qa], np.r_[y[nb:2 * nb], va], np.r_[a_b, aa]
            tau = pin.rnea(model, data, q, v, a)
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            R = data.oMf[robot.uav_frame].rotation
            W = np.r_[U1 * R[:, 2], R @ np.asarray(tau_body)]
            Q = (pin.getFrameJacobian(model, data, robot.uav_frame, lwa).T @ W
                 + pin.getFrameJacobian(model, data, robot.ee_frame, lwa).T
                 @ np.r_[0.0, 0.0, fz, 0.0, 0.0, 0.0])
            np.testing.assert_allclose(tau[:nb], Q[:nb], rtol=0, atol=1e-9)
            if ws is sim._loaded:
                assert fz > 0.0  # the spring is compressed (z_S above every EE here)
            if mode == "pid":
                assert abs(U1) > 1.0


# -- integration scheme ---------------------------------------------------------------------
def test_dexpinv_sign_against_pinocchio_exp6(rng):
    """q = q_k exp(u): the body twist of d/dt exp(u(t)) is xi; dexpinv_se3 inverts that map
    to O(|u|^3), with Pinocchio's motion cross product as the bracket."""
    for _ in range(5):
        u = 0.05 * rng.normal(size=6)
        du = rng.normal(size=6)
        eps = 1e-6
        M0 = pin.exp6(u).inverse()
        xi = (pin.log6(M0 * pin.exp6(u + eps * du)).vector
              - pin.log6(M0 * pin.exp6(u - eps * du)).vector) / (2 * eps)
        np.testing.assert_allclose(dexpinv_se3(u, xi), du, rtol=0, atol=1e-6)
        assert np.abs(xi - du).max() > 1e-3  # the correction is doing the work


def test_rkmk4_is_fourth_order_on_a_tumbling_free_flyer():
    """Final pose error (log6 distance to a fine reference) falls 16x per halving of dt."""
    robot = seven_dof(gravity=0.0)
    t, th = swing(robot.n, 1.0, 8e-3, amp=1.5)  # knots on every step of every dt below
    finals = {}
    for dt in (8e-3, 4e-3, 2e-3, 5e-4):
        res = ValidationSimulator(robot, SimulationSettings(mode="free", dt_s=dt)).run(t, th)
        finals[dt] = pin.XYZQUATToSE3(res.q_base[-1])
        if dt == 5e-4:
            assert res.metrics()["max_base_phi_rad"] > 1.0  # really tumbling
    err = [np.linalg.norm(pin.log6(finals[5e-4].inverse() * finals[dt]).vector)
           for dt in (8e-3, 4e-3, 2e-3)]
    for coarse, fine in zip(err, err[1:]):
        assert 13.0 < coarse / fine < 20.0


# -- contracts ------------------------------------------------------------------------------
def test_bad_input_raises_named_errors():
    robot = paper_robot(PARAMS, "free_flyer")
    sim = ValidationSimulator(robot)
    t = np.linspace(0.0, 0.01, 11)
    th = np.zeros((11, 3))
    with pytest.raises(SimulationError, match=r"theta has shape \(11, 2\), expected \(11, 3\)"):
        sim.run(t, np.zeros((11, 2)))
    with pytest.raises(SimulationError, match="strictly increasing"):
        sim.run(np.r_[0.0, 0.0, t[2:]], th)
    with pytest.raises(SimulationError, match="theta contains NaN"):
        sim.run(t, np.where(np.arange(33).reshape(11, 3) == 5, np.nan, th))
    with pytest.raises(SimulationError, match="t contains NaN"):
        sim.run(np.r_[t[:-1], np.nan], th)
    with pytest.raises(SimulationError, match="1-D array"):
        sim.run(t[None], th)
    with pytest.raises(SimulationError, match="not a whole multiple"):
        sim.run(t + np.r_[np.zeros(10), 3e-5], th)
    with pytest.raises(ParameterError, match="control_dt_s"):
        sim.run_closed_loop(lambda *a: np.zeros(3), np.zeros(3), duration_s=0.01,
                            control_dt_s=1.5e-4)
    with pytest.raises(ParameterError, match="record_every"):
        sim.run(t, th, record_every=0)
    with pytest.raises(ParameterError, match="base_pose"):
        sim.run(t, th, base0=np.zeros(5))
    with pytest.raises(SimulationError, match=r"desired\(t\) returned shape"):
        sim.run(t, th, desired=lambda ts: np.zeros((ts.size, 4)))
    with pytest.raises(SimulationError, match="controller returned"):
        sim.run_closed_loop(lambda *a: np.zeros(2), np.zeros(3), duration_s=0.01,
                            control_dt_s=1e-3)
    with pytest.raises(ParameterError, match="payload_z_grasp_m"):
        ValidationSimulator(robot, payload=PayloadParams()).run(t, th)
    with pytest.raises(ParameterError, match="robot"):
        ValidationSimulator(PARAMS)
    wild = np.zeros((11, 3))
    wild[:, 0] = 1e3 * np.linspace(0.0, 1.0, 11) ** 3  # absurd rates on a coarse step
    with pytest.raises(SimulationError, match="diverged"):
        ValidationSimulator(robot, SimulationSettings(mode="free", dt_s=0.01)).run(
            np.linspace(0.0, 1.0, 11), wild)


def test_controller_can_stop_the_run():
    sim = ValidationSimulator(paper_robot(PARAMS, "free_flyer"))
    seen: list[float] = []
    res, done = sim.run_closed_loop(lambda k, *a: None if k == 5 else np.full(3, 0.1), Q0,
                                    duration_s=0.02, control_dt_s=1e-3, progress=seen.append)
    assert done == 5 and res.t.size == 5
    assert seen[-1] == 1.0 and all(0.0 <= f <= 1.0 for f in seen)
    np.testing.assert_allclose(res.theta[-1], Q0 + 4e-3 * 0.1)


def _two_link_robot(continuous: bool):
    """A UAV on a free flyer with a y-axis revolute joint then a z-axis joint, the second
    bounded (RZ, nq = 1) or continuous (RUBZ, nq = 2: cos, sin)."""
    from uamqp.robot.model import UAV_COG_FRAME, RobotModel, arm_joints_of

    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, 0.0, -G]), np.zeros(3))
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
    model.appendBodyToJoint(root, pin.Inertia(2.0, np.zeros(3), np.diag([0.03, 0.04, 0.05])),
                            pin.SE3.Identity())
    cog = model.addFrame(pin.Frame(UAV_COG_FRAME, root, pin.SE3.Identity(),
                                   pin.FrameType.OP_FRAME))
    j1 = model.addJoint(root, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.02, 0, -0.05])),
                        "j1")
    model.appendBodyToJoint(j1, pin.Inertia(0.5, np.array([0.0, 0.01, -0.06]),
                                            np.diag([1e-3, 1.2e-3, 8e-4])), pin.SE3.Identity())
    jm = pin.JointModelRUBZ() if continuous else pin.JointModelRZ()
    j2 = model.addJoint(j1, jm, pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.12])), "j2")
    model.appendBodyToJoint(j2, pin.Inertia(0.4, np.array([0.05, 0.0, -0.02]),
                                            np.diag([6e-4, 9e-4, 7e-4])), pin.SE3.Identity())
    ee = model.addFrame(pin.Frame("ee", j2, pin.SE3(np.eye(3), np.array([0.1, 0.0, -0.03])),
                                  pin.FrameType.OP_FRAME))
    return RobotModel(name="two_link", model=model, base="free_flyer", uav_joint=root,
                      arm=arm_joints_of(model, root + 1), ee_frame=ee, ee_frame_name="ee",
                      uav_frame=cog)


def test_continuous_joint_matches_its_bounded_twin():
    """nq != nv in the arm: a continuous joint (cos, sin in q) replays plain angles exactly as
    the same robot with a bounded revolute joint does."""
    cont, bounded = _two_link_robot(True), _two_link_robot(False)
    assert cont.arm[1].kind == "continuous" and cont.nq == bounded.nq + 1
    t, th = swing(2, 0.5, 1e-3, amp=2.0)
    th[:, 1] += 3.0  # through +-pi: the angle wraps in (cos, sin) but not in theta
    q = cont.configuration(th[123])
    np.testing.assert_allclose(arm_configuration(cont, th[123][None])[0], q[7:], atol=1e-15)
    res = [ValidationSimulator(r).run(t, th, base0=yawed_base(0.3)) for r in
           (cont, bounded)]
    for name in ("q_base", "r_B", "quat", "ee", "tau", "reaction_force", "U"):
        np.testing.assert_allclose(getattr(res[0], name), getattr(res[1], name), rtol=0,
                                   atol=1e-10, err_msg=name)
    assert res[0].metrics()["max_reaction_torque_z_Nm"] > 1e-3
