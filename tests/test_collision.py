"""Collision geometry (uamqp.robot.collision) and velocity-damper rows (uamqp.qp.collision).

The 7-DOF arm of scenarios/spatial/arm7_egj_line.yaml (parametric, capsules) under a
hexarotor body with six rotor disks (built in code); the Hextilt and Borinot meshes when
example-robot-data is installed.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from uamqp.core.rows import RowBuilder, full_velocity
from uamqp.core.tasks import TaskSpec
from uamqp.errors import ParameterError
from uamqp.methods import known_method_names
from uamqp.qp.collision import CollisionLimit
from uamqp.robot.collision import (
    EXAMPLE_ROTORS,
    GJK_TOLERANCE_M,
    CollisionModel,
    fitted_capsule,
)
from uamqp.robot.library import example_robot, robots_available
from uamqp.robot.state import RobotState
from uamqp.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]
ARM7 = ROOT / "scenarios" / "spatial" / "arm7_egj_line.yaml"
HUB_R_M, ROTOR_Z_M, PROP_M = 0.30, 0.03, 0.12
UAV = {"body": {"type": "cylinder", "radius_m": 0.12, "length_m": 0.08},
       "rotors": [{"xyz_m": [HUB_R_M * math.cos(a), HUB_R_M * math.sin(a), ROTOR_Z_M],
                   "radius_m": PROP_M} for a in np.arange(6) * math.pi / 3]}


@cache
def arm7():
    sc = load_scenario(ARM7, methods=known_method_names())
    robot = sc.build_robot()
    return robot, robot.configuration(sc.initial_theta(robot))


@cache
def arm7_collision(ground: bool = True) -> CollisionModel:
    robot, q0 = arm7()
    return CollisionModel.from_robot(robot, q0=q0, uav=UAV, link_radius_m=0.025,
                                     ground_z_m=-0.9 if ground else None)


def random_q(robot, q0, rng, scale=0.8):
    th = robot.arm_coordinates(q0) + rng.uniform(-scale, scale, robot.n)
    base = np.concatenate((rng.normal(size=3) * 0.1, pin.Quaternion(pin.exp3(
        rng.normal(size=3) * 0.3)).coeffs()))
    return robot.configuration(th, base)


def coal_reference(cm: CollisionModel, q):
    """Pinocchio's GeometryModel of the same shapes and pairs, through pin.computeDistances."""
    robot = cm.robot
    gm = pin.GeometryModel()
    for s in cm.shapes:
        gm.addGeometryObject(pin.GeometryObject(s.name, s.joint, s.placement, s.geometry))
    for p in cm.pairs:
        gm.addCollisionPair(pin.CollisionPair(p.a, p.b))
    gd = gm.createData()
    for req in gd.distanceRequests:
        req.gjk_tolerance = GJK_TOLERANCE_M
    data = robot.model.createData()
    pin.computeDistances(robot.model, data, gm, gd, q)
    return gd.distanceResults, data


# -- geometry ----------------------------------------------------------------------------------
def test_distances_and_witness_points_equal_coal_computeDistances():
    cm = arm7_collision()
    robot, q0 = arm7()
    rng = np.random.default_rng(3)
    penetrating = 0
    for i in range(20):
        q = random_q(robot, q0, rng, scale=0.8 if i % 2 else 2.5)
        ref, data = coal_reference(cm, q)
        ours = {pd.pair: pd for pd in cm.distances(data)}
        assert sorted(ours) == list(range(len(cm.pairs)))  # influence inf: every pair
        for k, r in enumerate(ref):
            pd = ours[k]
            assert pd.distance_m == pytest.approx(r.min_distance, abs=1e-9)
            if r.min_distance > 1e-6:
                np.testing.assert_allclose(pd.p_a, r.getNearestPoint1(), atol=1e-7)
                np.testing.assert_allclose(pd.p_b, r.getNearestPoint2(), atol=1e-7)
                np.testing.assert_allclose(np.linalg.norm(pd.p_b - pd.p_a), pd.distance_m,
                                           atol=1e-8)
            else:
                penetrating += 1
            np.testing.assert_allclose(pd.normal, r.normal, atol=1e-6)  # from a to b
    assert penetrating > 0  # the random states include penetrating pairs


def test_shapes_pairs_and_excluded_pairs_are_reported():
    cm = arm7_collision()
    kinds = [s.kind for s in cm.shapes]
    assert kinds.count("arm") == 7 and kinds.count("rotor") == 6 and "ground" in kinds
    excluded = dict(cm.excluded)
    assert excluded["link_1 / uav_body"] == "adjacent"
    for i in range(1, 7):
        assert excluded[f"link_{i} / link_{i + 1}"] == "adjacent"
    names = {p.name for p in cm.pairs}
    assert "link_4 / rotor_2" in names and "link_7 / ground" in names and "link_2 / link_5" in names
    assert not names & set(excluded)
    # a rotor placed through link 3 at the start: every pair it collides with is excluded
    robot, q0 = arm7()
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q0)
    j3 = robot.arm[2].joint_id
    hub = data.oMi[robot.uav_joint].actInv(data.oMi[j3].act(np.array([0, 0, -0.03])))
    spec = {"rotors": [{"xyz_m": hub.tolist(), "radius_m": 0.05}]}
    cm2 = CollisionModel.from_robot(robot, q0=q0, uav=spec, link_radius_m=0.025)
    reasons = dict(cm2.excluded)
    assert reasons["link_3 / rotor_1"].startswith("colliding at the start (d = -")
    assert "link_3 / rotor_1" not in {p.name for p in cm2.pairs}


def test_shapes_have_their_full_lengths():
    """coal.Capsule(radius, lz) and coal.Cylinder(radius, lz) take the FULL length lz
    (halfLength = lz / 2): each parametric link capsule's segment ends,
    placement.act(+-halfLength e_z) in the world, are its joint's origin and its child joint's
    (the EE frame for the last link); a uav.body cylinder of length_m L has halfLength L / 2,
    a rotor disk of thickness_m t has t / 2 (the fix of e164641: they were half size)."""
    robot, q0 = arm7()
    uav = {"body": {"type": "cylinder", "radius_m": 0.12, "length_m": 0.08},
           "rotors": [{"xyz_m": [0.3, 0.0, 0.03], "radius_m": 0.12, "thickness_m": 0.02}]}
    cm = CollisionModel.from_robot(robot, q0=q0, uav=uav, link_radius_m=0.025)
    shape = {s.name: s for s in cm.shapes}
    assert shape["uav_body"].geometry.halfLength == pytest.approx(0.04, abs=1e-15)
    assert shape["rotor_1"].geometry.halfLength == pytest.approx(0.01, abs=1e-15)
    data = robot.model.createData()
    rng = np.random.default_rng(11)
    for q in (q0, random_q(robot, q0, rng)):
        pin.framesForwardKinematics(robot.model, data, q)
        ends = [data.oMi[j.joint_id].translation for j in robot.arm]
        ends.append(data.oMf[robot.ee_frame].translation)
        for i, j in enumerate(robot.arm):
            s = shape[f"link_{i + 1}"]
            assert isinstance(s.geometry, coal.Capsule) and s.joint == j.joint_id
            W, L = data.oMi[s.joint] * s.placement, float(s.geometry.halfLength)
            got = [W.act(np.array([0.0, 0.0, z])) for z in (-L, L)]
            want = [ends[i], ends[i + 1]]
            if np.linalg.norm(got[0] - want[0]) > np.linalg.norm(got[0] - want[1]):
                got.reverse()
            assert np.allclose(got, want, atol=1e-12), s.name


def test_distances_of_a_hanging_arm_by_hand():
    """The 7-DOF arm straight down (theta = 0, UAV at the origin): joint 1 at z = -0.08 (the
    mount), the links 0.06, 0.12, 0.10, 0.12, 0.08, 0.06 and 0.06 m (to the EE at z = -0.68),
    capsule radius r = 0.025. A ground at z_g = -0.75: link_7 / ground = -0.68 - r - z_g; the
    body cylinder (length 0.08 about z = 0) over link 2 (from z = -0.14): -0.04 + 0.14 - r; a
    rotor disk of thickness 0.02 centred at z = 0.03 on the axis over link 1 (from z = -0.08):
    0.03 - 0.01 + 0.08 - r; link_5 (ends at joint 6) / link_7 (starts at joint 7): link 6's
    0.06 - 2 r. Half-size shapes miss each of these by 5 mm or more."""
    robot, _ = arm7()
    q = robot.configuration(np.zeros(robot.n))
    r, z_g = 0.025, -0.75
    uav = {"body": {"type": "cylinder", "radius_m": 0.12, "length_m": 0.08},
           "rotors": [{"xyz_m": [0.0, 0.0, 0.03], "radius_m": 0.12, "thickness_m": 0.02}]}
    cm = CollisionModel.from_robot(robot, q0=q, uav=uav, link_radius_m=r, ground_z_m=z_g)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    assert data.oMf[robot.ee_frame].translation == pytest.approx([0.0, 0.0, -0.68], abs=1e-12)
    d = {cm.pairs[pd.pair].name: pd.distance_m for pd in cm.distances(data)}
    want = {"link_7 / ground": -0.68 - r - z_g, "link_2 / uav_body": -0.04 + 0.14 - r,
            "link_1 / rotor_1": 0.03 - 0.01 + 0.08 - r, "link_5 / link_7": 0.06 - 2 * r}
    for name, value in want.items():
        assert d[name] == pytest.approx(value, abs=1e-6), name


def test_broad_phase_keeps_every_pair_within_the_influence_distance():
    cm = arm7_collision()
    robot, q0 = arm7()
    rng = np.random.default_rng(5)
    kept_some = dropped_some = False
    for _ in range(40):
        q = random_q(robot, q0, rng, scale=1.5)
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, q)
        exact = {pd.pair: pd.distance_m for pd in cm.distances(data)}
        for d_i in (0.02, 0.05, 0.15):
            kept = set(cm.broad_phase(data, d_i).tolist())
            within = {k for k, d in exact.items() if d < d_i}
            assert within <= kept
            kept_some |= bool(within)
            dropped_some |= len(kept) < len(exact)
    assert kept_some and dropped_some  # the test exercised both sides


@pytest.mark.parametrize("spec, field", [
    ({"rotors": [{"xyz_m": [0, 0], "radius_m": 0.1}]}, "uav.rotors.0.xyz_m"),
    ({"rotors": [{"xyz_m": [0, 0, 0], "radius_m": -0.1}]}, "uav.rotors.0.radius_m"),
    ({"rotors": [{"xyz_m": [0, 0, 0]}]}, "uav.rotors.0.radius_m"),
    ({"rotors": [{"xyz_m": [0, 0, 0], "radius_m": 0.1, "axis": [0, 0, 0]}]},
     "uav.rotors.0.axis"),
    ({"rotors": [{"xyz_m": [0, 0, 0], "radius_m": 0.1, "spin": 1}]}, "uav.rotors.0.spin"),
    ({"body": {"type": "cone", "radius_m": 0.1}}, "uav.body.type"),
    ({"body": {"type": "box", "size_m": [0.1, 0.1]}}, "uav.body.size_m"),
    ({"body": {"type": "sphere", "radius_m": 0.1, "size_m": [1, 1, 1]}}, "uav.body.size_m"),
    ({"wings": []}, "uav.wings"),
    ({"rotors": "four"}, "uav.rotors"),
])
def test_bad_uav_spec_is_a_named_error(spec, field):
    robot, q0 = arm7()
    with pytest.raises(ParameterError) as e:
        CollisionModel.from_robot(robot, q0=q0, uav=spec)
    assert e.value.field == field


def test_bad_radius_ground_and_limit_parameters_are_named_errors():
    robot, q0 = arm7()
    with pytest.raises(ParameterError, match="link_radius_m"):
        CollisionModel.from_robot(robot, link_radius_m=[0.02] * 3)
    with pytest.raises(ParameterError, match="link_radius_m"):
        CollisionModel.from_robot(robot, link_radius_m=0.0)
    with pytest.raises(ParameterError, match="ground_z_m"):
        CollisionModel.from_robot(robot, ground_z_m=math.nan)
    with pytest.raises(ParameterError, match="ground_z_m"):
        CollisionModel.from_robot(robot, ground_z_m="low")
    with pytest.raises(ParameterError, match="q0"):
        CollisionModel.from_robot(robot, q0=q0[:-1])
    cm = arm7_collision()
    with pytest.raises(ParameterError, match="collision.safety_m"):
        CollisionLimit(cm, influence_m=0.02, safety_m=0.03)
    with pytest.raises(ParameterError, match="collision.approach_speed_m_s"):
        CollisionLimit(cm, approach_speed_m_s=0.0)


# -- Jacobian ------------------------------------------------------------------------------------
def _distance_of(cm, state, k):
    return next(pd for pd in cm.distances(state.data) if pd.pair == k).distance_m


def test_distance_jacobian_against_finite_differences():
    """g v = d/dt d(q (+) v t) for every pair at random states (central differences). GJK's
    witness points on a cylinder are accurate to ~1e-5 m at a 1e-9 m distance tolerance, so
    the rate is checked to 5e-5 m/s per unit |v| (the capsule pairs, closed form, to 1e-8)."""
    cm = arm7_collision()
    robot, q0 = arm7()
    rng = np.random.default_rng(11)
    st, st2 = RobotState(robot), RobotState(robot)
    eps, checked = 1e-5, 0
    for _ in range(8):
        q = random_q(robot, q0, rng)
        v = rng.normal(size=robot.nv)
        st.update(q)
        for pd in cm.distances(st.data):
            if pd.distance_m < 1e-3:
                continue
            g = cm.distance_jacobian(st.data, pd)
            dp = _distance_of(cm, st2.update(robot.integrate(q, v, eps)), pd.pair)
            dm = _distance_of(cm, st2.update(robot.integrate(q, v, -eps)), pd.pair)
            exact = all(isinstance(cm.shapes[i].geometry, (coal.Capsule, coal.Halfspace))
                        for i in (cm.pairs[pd.pair].a, cm.pairs[pd.pair].b))
            tol = 1e-8 if exact else 5e-5
            assert g @ v == pytest.approx((dp - dm) / (2 * eps), abs=tol * (1 + abs(g @ v)))
            checked += 1
    assert checked > 300


def test_damper_rows_are_the_distance_rate_of_the_momentum_model():
    """J_d dq + d_0 = d' along v = (base_rate(dq), dq) of the rows (Eqs. 23-24)."""
    cm = arm7_collision()
    robot, q0 = arm7()
    rng = np.random.default_rng(2)
    st = RobotState(robot)
    builder = None
    limit = CollisionLimit(cm, influence_m=10.0, safety_m=0.0, approach_speed_m_s=1.0)
    for _ in range(5):
        q = random_q(robot, q0, rng)
        st.update(q)
        builder = builder or RowBuilder(st, TaskSpec(zero_torque_axes=()))
        rows = builder.build(st, rng.normal(size=6) * 0.1)
        out = limit.compute_qp_inequalities(st, rows, 1e-3)
        dq = rng.normal(size=robot.n)
        v = full_velocity(st, rows.base_rate(dq), dq)
        d_0 = out.h - limit.gain(1e-3) * (out.distances_m - limit.d_s)
        rate = -out.G @ dq + d_0
        by_name = {p.name: k for k, p in enumerate(cm.pairs)}
        for name, r in zip(out.pairs, rate):
            pd = next(p for p in cm.distances(st.data) if p.pair == by_name[name])
            assert r == pytest.approx(cm.distance_jacobian(st.data, pd) @ v, abs=1e-10)


def test_no_rows_when_every_pair_is_outside_the_influence_distance():
    cm = arm7_collision(ground=False)
    robot, q0 = arm7()
    st = RobotState(robot).update(q0)
    rows = RowBuilder(st, TaskSpec(zero_torque_axes=())).build(st, np.zeros(6))
    d_min, _ = cm.min_distance(st.data)
    assert CollisionLimit(cm, influence_m=0.9 * d_min, safety_m=0.0).compute_qp_inequalities(
        st, rows, 1e-3) is None
    assert CollisionLimit(cm, influence_m=1.1 * d_min, safety_m=0.0).compute_qp_inequalities(
        st, rows, 1e-3) is not None


# -- the harness: a QP step with the rows, run through a rotor ----------------------------------
def solve_step(J, r, lower, upper, G=None, h=None, w_track=1e4):
    """min 1/2 |dq|^2 + w/2 |J dq - r|^2 s.t. lower <= dq <= upper, G dq <= h (quadprog)."""
    quadprog = pytest.importorskip("quadprog")
    n = J.shape[1]
    P = np.eye(n) + w_track * J.T @ J
    a = w_track * J.T @ r
    C = [np.eye(n), -np.eye(n)]
    b = [lower, -upper]
    if G is not None:
        C.append(-G)
        b.append(-h)
    return quadprog.solve_qp(P, a, np.vstack(C).T, np.concatenate(b), 0)[0]


def run_to_rotor(collision: bool, steps: int = 2500, dt: float = 1e-3, d_s: float = 0.01):
    """The EE driven at <= 0.4 m/s towards the hub of rotor 1 (through its disk), the base
    moving by the momentum model (h = 0, no gravity). Returns per step the smallest distance
    after the step over every pair (within 0.05 m, the broad phase being exact there; 0.05
    when none) with its pair's name, and the step's relaxed pairs; a run without the rows
    stops at the first strike (d < 0)."""
    cm = arm7_collision()
    robot, q = arm7()
    limit = CollisionLimit(cm, influence_m=0.05, safety_m=d_s, approach_speed_m_s=0.5)
    st = RobotState(robot).update(q)
    builder = RowBuilder(st, TaskSpec(position_axes="xyz", zero_torque_axes=()))
    check = robot.model.createData()
    d_min, hit, relaxed = [], [], []
    for _ in range(steps):
        rows = builder.build(st, np.zeros(6))
        target = st.data.oMi[robot.uav_joint].act(np.array([HUB_R_M, 0.0, ROTOR_Z_M]))
        err = target - st.ee
        v_task = 2.0 * err * min(1.0, 0.4 / max(2.0 * np.linalg.norm(err), 1e-12))
        r = v_task - rows.drift
        out = limit.compute_qp_inequalities(st, rows, dt) if collision else None
        dq = solve_step(rows.J, r, -robot.dq_max, robot.dq_max,
                        *((out.G, out.h) if out is not None else ()))
        if out is not None and np.linalg.norm(rows.J @ dq - r) > 1e-3:
            active = out.active(dq)
            if active:  # tracking_relaxed: collision <pair>
                relaxed.append(active)
        q = robot.integrate(q, full_velocity(st, rows.base_rate(dq), dq), dt)
        st.update(q)
        pin.forwardKinematics(robot.model, check, q)
        near = min(cm.distances(check, 0.05), key=lambda pd: pd.distance_m, default=None)
        d_min.append(0.05 if near is None else min(near.distance_m, 0.05))
        hit.append("" if near is None else cm.pairs[near.pair].name)
        if not collision and d_min[-1] < 0:
            break
    return np.array(d_min), hit, relaxed


def test_without_rows_the_arm_strikes_the_rotor():
    d_min, hit, _ = run_to_rotor(collision=False)
    assert d_min.min() < 0 and "rotor_1" in hit[-1]


def test_damper_rows_keep_the_safety_distance_after_every_step():
    d_s = 0.01
    d_min, _, relaxed = run_to_rotor(collision=True, d_s=d_s)
    assert d_min.min() >= d_s - 1e-6
    assert d_min.min() < d_s + 2e-3  # it did press against the margin
    assert len(relaxed) > 100 and all("link_7 / rotor_1" in p for p in relaxed[-100:])


# -- robots of example-robot-data ----------------------------------------------------------------
needs_robots = pytest.mark.skipif(not robots_available(),
                                  reason='example-robot-data: pip install "uamqp-ik[robots]"')


@needs_robots
@pytest.mark.parametrize("name, n_rotors", [("hextilt_flying_arm_5", 6),
                                            ("borinot_flying_arm_2", 4)])
def test_example_robots_get_hull_shapes_and_rotor_disks(name, n_rotors):
    robot = example_robot(name)
    q0 = robot.configuration(np.zeros(robot.n))
    cm = CollisionModel.from_robot(robot, q0=q0)
    assert not cm.skipped
    meshes = [s for s in cm.shapes if s.kind in ("arm", "uav_body")]
    assert meshes and all(isinstance(s.geometry, coal.ConvexBase) for s in meshes)
    assert sum(s.kind == "rotor" for s in cm.shapes) == n_rotors
    assert any(reason == "adjacent" for _, reason in cm.excluded)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q0)
    d, pair = cm.min_distance(data)
    assert d > 0 and pair


@needs_robots
def test_hextilt_rotor_hubs_match_its_mesh():
    """EXAMPLE_ROTORS' Hextilt hubs are the centroids of the mesh's six outer vertex clusters
    (the derivation in uamqp/robot/collision.py)."""
    robot = example_robot("hextilt_flying_arm_5")
    gm = pin.buildGeomFromUrdf(robot.model, robot.source, pin.GeometryType.COLLISION,
                               package_dirs=[str(p) for p in Path(robot.source).parents[:6]])
    body = gm.geometryObjects[0].geometry
    V = np.asarray(body.vertices())
    rad = np.hypot(V[:, 0], V[:, 1])
    far = V[rad > 0.6 * rad.max()]
    for rotor in EXAMPLE_ROTORS["hextilt_flying_arm_5"].rotors:
        hub = np.array(rotor.xyz_m[:2])
        near = far[np.linalg.norm(far[:, :2] - hub, axis=1) < 0.12]
        assert np.linalg.norm(near[:, :2].mean(0) - hub) < 0.01
        assert rotor.xyz_m[2] == pytest.approx(near[:, 2].max() + 0.005, abs=1e-3)


@needs_robots
def test_a_uav_and_arm_urdf_pair_places_the_arm_geometry_at_the_mount():
    """hector + SO-101: every arm shape's world pose equals its pose on the arm-only model
    carried by the UAV root frame and the mount (the truth, independent of appendModel)."""
    robot = example_robot("hector_so101")
    rng = np.random.default_rng(6)
    q = random_q(robot, robot.configuration(np.zeros(robot.n)), rng, scale=0.5)
    cm = CollisionModel.from_robot(robot, q0=q, uav={"rotors": [
        {"xyz_m": [0.2 * math.cos(a), 0.2 * math.sin(a), 0.05], "radius_m": 0.1}
        for a in np.arange(4) * math.pi / 2 + math.pi / 4]})
    assert not cm.skipped and cm.pairs
    pa = Path(robot.source.split(" + ")[1])
    arm = pin.buildModelFromUrdf(str(pa))
    ga = pin.buildGeomFromUrdf(arm, str(pa), pin.GeometryType.COLLISION,
                               package_dirs=[str(p) for p in pa.parents[:6]])
    qa = robot.arm_coordinates(q)
    da = arm.createData()
    pin.forwardKinematics(arm, da, qa)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    mount = pin.SE3(pin.rpy.rpyToMatrix(np.array(robot.meta["mount_rpy_rad"])),
                    np.array(robot.meta["mount_xyz_m"]))
    root = data.oMi[robot.uav_joint] * mount
    by_name = {s.name: s for s in cm.shapes}
    for o in ga.geometryObjects:
        s = by_name[o.name]
        ours = data.oMi[s.joint] * s.placement
        truth = root * da.oMi[o.parentJoint] * o.placement
        np.testing.assert_allclose(ours.homogeneous, truth.homogeneous, atol=1e-12)


URDF = """<robot name="uam">
  <link name="body"><inertial><mass value="1.5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.04"/></inertial>
    <collision><geometry><box size="0.3 0.3 0.08"/></geometry></collision>
    <collision><geometry><mesh filename="package://nowhere/meshes/body.stl"/></geometry></collision>
  </link>
  <link name="l1"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.02" length="0.2"/></geometry>
    </collision></link>
  <link name="l2"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <link name="l3"><inertial><origin xyz="0 0 -0.1"/><mass value="0.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0 0 -0.1"/><geometry><box size="0.03 0.03 0.2"/></geometry>
    </collision></link>
  <joint name="j1" type="revolute"><parent link="body"/><child link="l1"/>
    <origin xyz="0 0 -0.06"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="3" effort="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 -0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="3" effort="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 -0.2"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" velocity="3" effort="1"/></joint>
</robot>
"""


def test_urdf_primitives_load_and_a_missing_mesh_is_skipped_and_reported(tmp_path):
    from uamqp.robot.urdf import load_urdf

    path = tmp_path / "uam.urdf"
    path.write_text(URDF)
    robot = load_urdf(path, "l3")
    cm = CollisionModel.from_robot(robot, uav={"rotors": [
        {"xyz_m": [0.25, 0.0, 0.05], "radius_m": 0.1}]}, ground_z_m=-1.0)
    assert len(cm.skipped) == 1 and "body.stl" in cm.skipped[0]
    kinds = sorted(s.kind for s in cm.shapes)
    assert kinds == ["arm", "arm", "arm", "ground", "rotor", "uav_body"]
    names = {p.name for p in cm.pairs}
    assert {"l1_0 / rotor_1", "l2_0 / body_0", "l1_0 / l3_0", "l3_0 / ground"} <= names
    assert ("l1_0 / body_0", "adjacent") in cm.excluded
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = robot.configuration(rng.uniform(-1.5, 1.5, 3))
        ref, data = coal_reference(cm, q)
        for pd in cm.distances(data):
            assert pd.distance_m == pytest.approx(ref[pd.pair].min_distance, abs=1e-9)


def test_internal_pairs_do_not_move_with_the_base_and_the_ground_does():
    """A base velocity moves the UAV and the arm rigidly: the base columns of g vanish for
    every arm / UAV and arm / arm pair (so dq = 0 always keeps their damper rows), not for
    the ground."""
    cm = arm7_collision()
    robot, q0 = arm7()
    st = RobotState(robot)
    rng = np.random.default_rng(8)
    for _ in range(5):
        st.update(random_q(robot, q0, rng))
        for pd in cm.distances(st.data):
            g_b = cm.distance_jacobian(st.data, pd)[: robot.nb]
            if cm.shapes[cm.pairs[pd.pair].b].kind == "ground":
                assert np.linalg.norm(g_b) > 0.5  # at least the vertical rate: |n_z| = 1
            else:
                np.testing.assert_allclose(g_b, 0.0, atol=1e-12)


def test_collision_section_parses_strictly_and_builds_the_limit():
    from pydantic import ValidationError

    from uamqp.scenarios.sections import CollisionSection

    robot, q0 = arm7()
    sec = CollisionSection.model_validate({"uav": UAV, "link_radius_m": 0.025,
                                           "ground_z_m": -0.9, "influence_m": 0.05})
    limit = sec.build(robot, q0)
    assert limit.d_i == 0.05 and len(limit.model.pairs) == len(arm7_collision().pairs)
    bad = [({"uav": {"rotors": [{"xyz_m": [0, 0, 0]}]}}, "radius_m"),
           ({"uav": {"body": {"type": "box", "radius_m": 0.1}}}, "size_m"),
           ({"uav": {"body": {"type": "sphere", "radius_m": 0.1, "length_m": 1}}}, "length_m"),
           ({"uav": {"wings": 2}}, "body, rotors"),
           ({"safety_m": 0.06}, "safety_m"), ({"gain": 1}, "gain")]
    for data, key in bad:
        with pytest.raises(ValidationError, match=key):
            CollisionSection.model_validate(data)


def test_sphere_cover_holds_every_capsule_point():
    """Points sampled in each arm capsule lie in a sphere of its cover (the broad phase's
    lower bound rests on it)."""
    from uamqp.robot.collision import sphere_cover

    rng = np.random.default_rng(4)
    for s in arm7_collision().shapes:
        if not isinstance(s.geometry, coal.Capsule):
            continue
        L, r = s.geometry.halfLength, s.geometry.radius
        # the capsule = segment (+) ball: a segment point plus a point of the ball (on its
        # surface for half of them), the segment's ends included
        b = rng.normal(size=(4000, 3))
        b *= r / np.linalg.norm(b, axis=1)[:, None]
        b[::2] *= rng.uniform(0, 1, (2000, 1))
        z = np.concatenate((rng.uniform(-L, L, 3000), np.full(500, -L), np.full(500, L)))
        pts = np.array([s.placement.act(p + np.array([0, 0, zi])) for p, zi in zip(b, z)])
        cover = sphere_cover(s)
        inside = np.zeros(len(pts), bool)
        for c, rho in cover:
            inside |= np.linalg.norm(pts - c, axis=1) <= rho + 1e-12
        assert inside.all(), (s.name, len(cover))


# -- the screen (temporal broad phase) ---------------------------------------------------------
def screen_models():
    """The 7-DOF arm with the hexarotor and ground, and the Hextilt's hulls when installed."""
    out = [arm7_collision()]
    if robots_available():
        robot = example_robot("hextilt_flying_arm_5")
        out.append(CollisionModel.from_robot(robot, q0=robot.configuration(
            np.array([0.2, -0.8, 0.6, 0.3, 0.0])), ground_z_m=-0.6))
    return out


def test_motion_bound_holds_between_any_two_configurations():
    """|d(q') - d(q)| <= W |pin.difference(q, q')| for every pair (base moves included: the
    ground pairs see them), over seeded random pairs of configurations near and far."""
    rng = np.random.default_rng(11)
    for cm in screen_models():
        robot = cm.robot
        q0 = robot.configuration(robot.arm_coordinates(pin.neutral(robot.model)))
        W = cm.motion_bound_weights()
        assert W.shape == (len(cm.pairs), robot.nv) and np.all(W >= 0)
        ground = [k for k, p in enumerate(cm.pairs) if cm.shapes[p.b].kind == "ground"]
        inner = [k for k in range(len(cm.pairs)) if k not in ground]
        assert not W[inner][:, :robot.nb].any()  # a base motion moves arm and UAV rigidly
        assert not ground or W[ground][:, :robot.nb].all()
        data = robot.model.createData()
        tight = 0.0
        for i in range(30):
            q = random_q(robot, q0, rng, scale=1.2)
            q2 = pin.integrate(robot.model, q, rng.normal(size=robot.nv) * (
                0.02 if i % 2 else 0.5))
            d = []
            for x in (q, q2):
                pin.forwardKinematics(robot.model, data, x)
                d.append(np.array([pd.distance_m for pd in cm.distances(data)]))
            bound = W @ np.abs(pin.difference(robot.model, q, q2))
            assert np.all(np.abs(d[1] - d[0]) <= bound + 1e-9)
            tight = max(tight, float(np.max(np.abs(d[1] - d[0]) / np.maximum(bound, 1e-12))))
        assert tight > 0.2  # the bound is not vacuous


def test_screened_distances_find_every_pair_within_the_influence_distance():
    """Along a seeded random walk (steps of 1 mrad to 0.3 rad, and a jump), the screen's
    pairs within d_i are exactly those :meth:`distances` finds, with equal distances, while
    it runs GJK on fewer pairs; after reset it checks every pair again. (Two GJK runs on a
    hull at one state agree to GJK's accuracy, ~1e-9 m, not to the last bit: its support
    search starts from the vertex it ended at.)"""
    tol = 10 * GJK_TOLERANCE_M
    rng = np.random.default_rng(12)
    d_i = 0.05
    for cm in screen_models():
        robot = cm.robot
        q = robot.configuration(robot.arm_coordinates(pin.neutral(robot.model)))
        screen, data = cm.screen(), robot.model.createData()
        checked = 0
        for i in range(300):
            scale = 0.3 if i % 50 == 0 else 1e-3 if i % 3 else 0.03
            q = pin.integrate(robot.model, q, rng.normal(size=robot.nv) * scale)
            pin.forwardKinematics(robot.model, data, q)
            checked += int(np.sum(screen.lower_m < d_i))
            ours = {pd.pair: pd.distance_m for pd in cm.screened_distances(screen, data, q, d_i)}
            exact = {pd.pair: pd.distance_m for pd in cm.distances(data) if pd.distance_m < d_i}
            assert ours.keys() == exact.keys()
            for k, d in exact.items():
                assert ours[k] == pytest.approx(d, abs=tol)
            assert np.all(screen.lower_m <= np.array(
                [pd.distance_m for pd in cm.distances(data)]) + tol)
        assert checked < 0.5 * 300 * len(cm.pairs)  # most pairs skipped most of the time
        screen.reset()
        assert np.all(screen.lower_m == -math.inf) and screen.q is None


def test_damper_rows_with_the_screen_equal_rows_from_a_fresh_limit():
    """Along a seeded walk of states (1 mrad to 0.1 rad steps), the limit's rows, computed
    with the bounds it carries from state to state, equal those of a limit built afresh at
    each state (every pair checked): same pairs, G and h to GJK's accuracy; after reset the
    limit checks every pair again."""
    cm = arm7_collision()
    robot, q0 = arm7()
    rng = np.random.default_rng(13)
    st = RobotState(robot)
    limit = CollisionLimit(cm, influence_m=0.08, safety_m=0.01)
    builder, q, rows_seen = None, q0.copy(), 0
    for i in range(120):
        q = pin.integrate(robot.model, q, rng.normal(size=robot.nv) * (0.1 if i % 20 == 0
                                                                      else 1e-3))
        st.update(q)
        builder = builder or RowBuilder(st, TaskSpec(zero_torque_axes=()))
        rows = builder.build(st, np.zeros(6))
        got = limit.compute_qp_inequalities(st, rows, 1e-3)
        ref = CollisionLimit(cm, influence_m=0.08, safety_m=0.01).compute_qp_inequalities(
            st, rows, 1e-3)
        assert (got is None) == (ref is None)
        if got is not None:
            rows_seen += len(got.h)
            assert got.pairs == ref.pairs
            np.testing.assert_allclose(got.G, ref.G, atol=1e-7)
            np.testing.assert_allclose(got.h, ref.h, atol=1e-7)
    assert rows_seen > 0
    limit.reset()
    assert np.all(limit.screen.lower_m == -math.inf)


# -- capsules fitted to a URDF arm's mesh hulls (collision.arm_shapes: capsule) ------------------
def segment_distances(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point of P (k, 3) to the segment a-b."""
    ab = b - a
    t = np.clip((P - a) @ ab / (ab @ ab), 0.0, 1.0) if ab @ ab > 0 else np.zeros(len(P))
    return np.linalg.norm(P - a - np.outer(t, ab), axis=1)


def capsule_surface(r: float, half: float) -> np.ndarray:
    """Points on the surface of the capsule of radius r along z from -half to half: 12
    azimuths of the cylinder at 11 heights and of each hemisphere at 6 polar angles, and the
    two poles (symmetric: their principal axis is z)."""
    az = np.arange(12) * math.pi / 6
    ring = np.column_stack([np.cos(az), np.sin(az), np.zeros(12)])
    side = [r * ring + [0.0, 0.0, z] for z in np.linspace(-half, half, 11)]
    caps = [r * math.sin(p) * ring + [0.0, 0.0, sz * (half + r * math.cos(p))]
            for p in np.linspace(0.25, math.pi / 2, 6) for sz in (-1.0, 1.0)]
    return np.vstack(side + caps + [[[0.0, 0.0, half + r], [0.0, 0.0, -half - r]]])


def test_fitted_capsule_holds_every_point_and_its_radius_is_the_one_needed():
    """On seeded clouds (boxes, a rod, a single point) every point is within r + 1e-12 of
    the fitted segment and one lies on the surface (max distance = r to 1e-12: the segment
    holds no slack); on points of a known capsule's surface the fit returns that capsule
    (radius and end points to 1e-9 m: no larger than needed)."""
    rng = np.random.default_rng(18)
    clouds = [rng.uniform(-1, 1, (200, 3)) * s for s in ([0.1, 0.03, 0.02], [0.02, 0.02, 0.02],
                                                         [0.005, 0.3, 0.01])]
    clouds.append(np.array([[0.1, -0.2, 0.3]]))
    for P in clouds:
        a, b, r = fitted_capsule(P)
        d = segment_distances(P, a, b)
        assert np.all(d <= r + 1e-12) and d.max() >= r - 1e-12
    r0, half = 0.03, 0.1
    a, b, r = fitted_capsule(capsule_surface(r0, half))
    assert abs(r - r0) < 1e-9
    ends = sorted([a, b], key=lambda p: p[2])
    np.testing.assert_allclose(ends, [[0, 0, -half], [0, 0, half]], atol=1e-9)


def hextilt_models():
    robot = example_robot("hextilt_flying_arm_5")
    q0 = robot.configuration(np.array([-0.273, 1.0, 0.8, -0.094, 0.206]))
    return robot, {a: CollisionModel.from_robot(robot, q0=q0, arm_shapes=a)
                   for a in ("hull", "capsule")}


@needs_robots
def test_hextilt_arm_capsules_contain_every_vertex_of_their_hulls():
    """arm_shapes capsule: each Hextilt arm link is a capsule on the hull's joint whose
    segment is within r + 1e-12 of every hull vertex (joint frame) and touches one (max
    distance >= r - 1e-12); the UAV body stays its hull, the rotors their disks."""
    _, cms = hextilt_models()
    hulls = {s.name: s for s in cms["hull"].shapes}
    arm = [s for s in cms["capsule"].shapes if s.kind == "arm"]
    assert len(arm) == 5
    for s in arm:
        h = hulls[s.name]
        assert isinstance(s.geometry, coal.Capsule) and s.joint == h.joint
        V = np.array([h.placement.act(h.geometry.point(i))
                      for i in range(h.geometry.num_points)])
        L = float(s.geometry.halfLength)
        a, b = (s.placement.act(np.array([0.0, 0.0, z])) for z in (-L, L))
        d = segment_distances(V, a, b)
        r = float(s.geometry.radius)
        assert np.all(d <= r + 1e-12) and d.max() >= r - 1e-12
    others = [s for s in cms["capsule"].shapes if s.kind != "arm"]
    assert [type(s.geometry) for s in others] == [type(hulls[s.name].geometry) for s in others]


@needs_robots
def test_capsule_damper_rows_do_not_jump_where_the_hull_rows_do():
    """link_5 under the Hextilt's body hull (a configuration of the shipped
    hextilt_rotor_strike plan, joint 2 near its limit), joint 5 turned through 1.2 rad in
    1 mrad steps: the hull row g (d' = g v) of link_5 / body jumps (its closest vertex
    switches: a step change > 100 x the median step change, 0.05 against |g| 0.19 per
    unit v); the capsule's row changes by no more than 1e-5 per step (smooth, ~1e-6
    each) and its largest change is < 1e-3 of the hull's."""
    robot, cms = hextilt_models()
    m = robot.model
    data = m.createData()
    theta = np.array([-0.3231, 1.6208, 0.8472, -0.0913, -0.4695])
    jumps = {}
    for kind, cm in cms.items():
        k = [p.name for p in cm.pairs].index("flying_arm_5__link_5_0 / hextilt__base_link_0")
        rows, ds = [], []
        for t5 in theta[4] + np.linspace(-0.6, 0.6, 1201):
            q = robot.configuration(np.append(theta[:4], t5))
            pin.forwardKinematics(m, data, q)
            pin.computeJointJacobians(m, data, q)
            cm.place(data)
            pd = cm.distances(data)[k]
            ds.append(pd.distance_m)
            rows.append(cm.distance_jacobian(data, pd))
        assert min(ds) > 0
        jumps[kind] = np.linalg.norm(np.diff(rows, axis=0), axis=1)
    assert jumps["hull"].max() > 100 * np.median(jumps["hull"])
    assert jumps["capsule"].max() < 1e-5
    assert jumps["capsule"].max() < 1e-3 * jumps["hull"].max()


def test_arm_shapes_is_checked_where_it_is_given():
    """arm_shapes: 'hull' or 'capsule' on a URDF arm, only 'capsule' on a parametric one
    (ParameterError naming it); the scenario section rejects any other value by name and
    leaves an unset arm_shapes out of the resolved scenario."""
    from pydantic import ValidationError

    from uamqp.scenarios.sections import CollisionSection

    robot, q0 = arm7()
    with pytest.raises(ParameterError) as e:
        CollisionModel.from_robot(robot, q0=q0, uav=UAV, arm_shapes="hull")
    assert e.value.field == "arm_shapes" and "capsule" in e.value.allowed
    cm = CollisionModel.from_robot(robot, q0=q0, uav=UAV, arm_shapes="capsule")
    assert len(cm.pairs) == len(CollisionModel.from_robot(robot, q0=q0, uav=UAV).pairs)
    with pytest.raises(ValidationError, match="arm_shapes"):
        CollisionSection.model_validate({"arm_shapes": "sphere"})
    assert "arm_shapes" not in CollisionSection.model_validate({}).model_dump(mode="json")
    sec = CollisionSection.model_validate({"arm_shapes": "capsule"})
    assert sec.model_dump(mode="json")["arm_shapes"] == "capsule"
    if robots_available():
        hextilt = example_robot("hextilt_flying_arm_5")
        with pytest.raises(ParameterError) as e:
            CollisionModel.from_robot(hextilt, arm_shapes="cone")
        assert e.value.field == "arm_shapes" and "'hull' or 'capsule'" in e.value.allowed
