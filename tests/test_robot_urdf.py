"""URDF loaders and the example-robot-data robots: structure, B, limits, momentum identities,
Jacobians against finite differences, the UAV + arm pair against the same robot in one file,
and every named error."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from uamqp.errors import ModelError, ParameterError
from uamqp.robot import library
from uamqp.robot.library import INSTALL_HINT, example_robot, example_robots, robots_available
from uamqp.robot.model import UAV_COG_FRAME, RobotModel
from uamqp.robot.state import RobotState
from uamqp.robot.urdf import load_urdf, load_urdf_pair, prefixed

FIXTURE = Path(__file__).parent / "data" / "urdf" / "uam_fixture.urdf"
B_FIXTURE = np.array([0.01, -0.02, 0.03])  # uav_body's <inertial><origin xyz>


def urdf_masses(path: Path) -> float:
    return sum(float(m.get("value")) for m in ET.parse(path).getroot().iter("mass"))


def random_state(robot: RobotModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random (q, v): arm inside its limits (continuous in [-pi, pi]), random base
    position and attitude, random velocity."""
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    quat = rng.normal(size=4)
    pose = np.concatenate([rng.uniform(-1, 1, 3), quat / np.linalg.norm(quat)])
    q = robot.configuration(rng.uniform(lo, hi), pose)
    return q, rng.normal(size=robot.nv)


@pytest.fixture(scope="module")
def fixture_robot() -> RobotModel:
    return load_urdf(FIXTURE, "tool")


# -- the hand-written URDF ----------------------------------------------------------------------
def test_fixture_structure(fixture_robot):
    r = fixture_robot
    assert (r.base, r.nb, r.uav_joint) == ("free_flyer", 6, 1)
    # free flyer 7/6 + revolute 1/1 + continuous 2/1 + prismatic 1/1
    assert (r.nq, r.nv, r.n) == (11, 9, 3)
    assert r.arm_names == ("shoulder", "wrist_roll", "extension")
    assert [j.kind for j in r.arm] == ["revolute", "continuous", "prismatic"]
    np.testing.assert_array_equal(r.q_min, [-1.5, -np.inf, 0.0])
    np.testing.assert_array_equal(r.q_max, [1.2, np.inf, 0.2])
    np.testing.assert_array_equal(r.dq_max, [2.0, 3.0, 0.5])
    assert r.ee_frame_name == "tool" and r.model.frames[r.ee_frame].name == "tool"
    assert r.name == "uam_fixture" and r.source == str(FIXTURE)
    np.testing.assert_array_equal(r.model.gravity.linear, [0.0, 0.0, -9.81])
    assert r.meta["root_link"] == "uav_body" and r.meta["root_link_mass_kg"] == 1.5


def test_fixture_uav_cog_is_root_link_inertial_origin(fixture_robot):
    r = fixture_robot
    fr = r.model.frames[r.uav_frame]
    assert fr.name == UAV_COG_FRAME and fr.parentJoint == 1
    assert fr.type == pin.FrameType.OP_FRAME
    np.testing.assert_array_equal(fr.placement.translation, B_FIXTURE)
    np.testing.assert_array_equal(fr.placement.rotation, np.eye(3))
    # the battery is merged into the root body: its CoG moved, its mass grew, B did not
    body = r.model.inertias[1]
    assert body.mass == pytest.approx(1.8, abs=1e-12)
    expected_lever = (1.5 * B_FIXTURE + 0.3 * np.array([0.0, 0.0, 0.06])) / 1.8
    np.testing.assert_allclose(body.lever, expected_lever, atol=1e-12)
    assert np.linalg.norm(body.lever - B_FIXTURE) > 5e-3


def test_fixture_total_mass_is_sum_of_urdf_masses(fixture_robot):
    assert fixture_robot.total_mass_kg == pytest.approx(urdf_masses(FIXTURE), abs=1e-12)


def test_fixture_B_in_world_follows_the_root_frame(fixture_robot, rng):
    st = RobotState(fixture_robot)
    for _ in range(5):
        q, _ = random_state(fixture_robot, rng)
        st.update(q)
        oMb = st.data.oMi[1]
        np.testing.assert_allclose(st.r_B, oMb.act(B_FIXTURE), atol=1e-14)
        np.testing.assert_allclose(st.R_B, oMb.rotation, atol=1e-14)


def test_fixture_base_momentum_identity(fixture_robot, rng):
    """p_b = M[:nb] v = J_Bb^T A_B v (Eq. 23 in 3-D) on seeded random states."""
    st = RobotState(fixture_robot)
    for _ in range(10):
        q, v = random_state(fixture_robot, rng)
        st.update(q, v)
        np.testing.assert_allclose(st.M[:6] @ v, st.J_Bb.T @ (st.A_B @ v), atol=1e-12)


def _ee_pose(robot: RobotModel, data: pin.Data, q: np.ndarray) -> pin.SE3:
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.ee_frame].copy()


def _assert_jacobian_matches_fd(robot: RobotModel, rng: np.random.Generator, n: int) -> None:
    """J_e v against central differences of the EE pose along q (+) +-eps v (pin.integrate)."""
    st, data, eps = RobotState(robot), robot.model.createData(), 1e-6
    for _ in range(n):
        q, v = random_state(robot, rng)
        st.update(q, v)
        Mp = _ee_pose(robot, data, pin.integrate(robot.model, q, eps * v))
        Mm = _ee_pose(robot, data, pin.integrate(robot.model, q, -eps * v))
        lin = (Mp.translation - Mm.translation) / (2 * eps)
        ang = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * eps)
        np.testing.assert_allclose(st.J_e @ v, np.concatenate([lin, ang]), atol=1e-6)


def test_fixture_ee_jacobian_finite_differences(fixture_robot, rng):
    _assert_jacobian_matches_fd(fixture_robot, rng, 10)


def test_fixture_linear_momentum_is_mass_times_com_velocity(fixture_robot, rng):
    """L = A_B[:3] v = m_T dc/dt, dc/dt by central differences through pin.integrate."""
    r, eps = fixture_robot, 1e-6
    st, data = RobotState(r), r.model.createData()
    for _ in range(5):
        q, v = random_state(r, rng)
        st.update(q, v)
        cp = pin.centerOfMass(r.model, data, pin.integrate(r.model, q, eps * v))
        cm = pin.centerOfMass(r.model, data, pin.integrate(r.model, q, -eps * v))
        np.testing.assert_allclose(st.A_B[:3] @ v, r.total_mass_kg * (cp - cm) / (2 * eps),
                                   atol=1e-6)


def test_fixture_continuous_joint_round_trip(fixture_robot):
    theta = np.array([0.4, 2.9, 0.15])
    q = fixture_robot.configuration(theta)
    np.testing.assert_allclose(q[8:10], [np.cos(2.9), np.sin(2.9)])
    np.testing.assert_allclose(fixture_robot.arm_coordinates(q), theta, atol=1e-15)


# -- named errors -------------------------------------------------------------------------------
def _write(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = FIXTURE.read_text()
    assert old in text
    return _write(tmp_path, text.replace(old, new, 1))


def _raises(path: Path, field: str, *fragments: str, ee: str = "tool") -> ModelError:
    with pytest.raises(ModelError) as ei:
        load_urdf(path, ee)
    assert ei.value.field == field
    for frag in fragments:
        assert frag in str(ei.value), str(ei.value)
    return ei.value


def test_error_missing_file(tmp_path):
    p = tmp_path / "nowhere" / "uam.urdf"
    _raises(p, "model.urdf", "no such URDF file", str(p))


def test_error_malformed_xml_gives_line_and_column(tmp_path):
    p = _write(tmp_path, '<?xml version="1.0"?>\n<robot name="r">\n  <link name="a">\n'
                         '</robot>\n')
    err = _raises(p, "model.urdf", "malformed XML", "line 4, column")
    assert isinstance(err.__cause__, ET.ParseError)


def test_error_no_robot_root(tmp_path):
    _raises(_write(tmp_path, '<sdf><model name="m"/></sdf>'), "model.urdf", "<sdf>",
            "expected <robot>")


def test_error_no_links(tmp_path):
    _raises(_write(tmp_path, '<robot name="empty"/>'), "model.urdf", "has no <link>")


def test_error_unknown_ee_frame_lists_three_nearest(fixture_robot):
    with pytest.raises(ModelError) as ei:
        load_urdf(FIXTURE, "tol")
    assert ei.value.field == "model.ee_frame"
    msg = str(ei.value)
    assert "unknown frame 'tol'" in msg
    near = msg.split("nearest: ")[1].split(", ")
    assert len(near) == 3 and "tool" in near


def test_error_root_link_without_inertial(tmp_path):
    text = FIXTURE.read_text()
    start = text.index("<inertial>")
    stop = text.index("</inertial>") + len("</inertial>")
    p = _write(tmp_path, text[:start] + text[stop:])
    _raises(p, "model.urdf", "root link 'uav_body'", "no <inertial>")


def test_error_root_link_zero_mass(tmp_path):
    p = _edited(tmp_path, '<mass value="1.5"/>', '<mass value="0"/>')
    _raises(p, "model.urdf", "link 'uav_body' (line 8 of 'robot.urdf')",
            "<mass value='0'> must be > 0 kg")


@pytest.mark.parametrize("jtype", ["floating", "planar"])
def test_error_multi_dof_joint_in_arm(tmp_path, jtype):
    p = _edited(tmp_path, '<joint name="extension" type="prismatic">',
                f'<joint name="extension" type="{jtype}">')
    _raises(p, "model.urdf", "joint 'extension'", f"is {jtype}", "one DOF")


def test_error_no_arm_joint(tmp_path):
    text = FIXTURE.read_text()
    for jt in ('"revolute"', '"continuous"', '"prismatic"'):
        text = text.replace(f"type={jt}", 'type="fixed"')
    _raises(_write(tmp_path, text), "model.urdf", "no arm joint")


def test_error_unknown_joint_type(tmp_path):
    p = _edited(tmp_path, 'type="continuous"', 'type="ball"')
    _raises(p, "model.urdf", "joint 'wrist_roll'", "'ball'")


def test_error_revolute_without_limit(tmp_path):
    p = _edited(tmp_path, '<limit lower="-1.5" upper="1.2" effort="5" velocity="2.0"/>', "")
    _raises(p, "model.urdf", "revolute joint 'shoulder'", "no <limit")


def test_error_locked_position_limits(tmp_path):
    p = _edited(tmp_path, 'lower="-1.5" upper="1.2"', "")
    _raises(p, "model.urdf", "joint 'shoulder'", "lower < upper")


def test_error_joint_to_unknown_link(tmp_path):
    p = _edited(tmp_path, '<child link="link1"/>', '<child link="link_one"/>')
    _raises(p, "model.urdf", "joint 'shoulder'", "'link_one'")


def test_pinocchio_error_is_reraised_as_model_error(tmp_path):
    """A file our XML checks accept but urdfdom rejects (a second <robot>-level link with the
    same name): Pinocchio's ValueError must come out as a ModelError from it."""
    text = FIXTURE.read_text().replace("</robot>", '<link name="tool"/>\n</robot>')
    err = _raises(_write(tmp_path, text), "model.urdf", "Pinocchio cannot build")
    assert isinstance(err.__cause__, (ValueError, RuntimeError))


# -- UAV + arm from two files -------------------------------------------------------------------
UAV_URDF = """<robot name="quad">
  <link name="base_link">
    <inertial><origin xyz="0.004 -0.003 0.012"/><mass value="1.2"/>
      <inertia ixx="0.011" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.021"/></inertial>
    <visual><geometry><mesh filename="package://nowhere/quad.dae"/></geometry></visual>
  </link>
</robot>"""

ARM_LINKS = """
  <link name="{p}base_link">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.1"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <link name="{p}upper">
    <inertial><origin xyz="0.06 0 0.01"/><mass value="0.2"/>
      <inertia ixx="2e-4" ixy="1e-5" ixz="0" iyy="3e-4" iyz="0" izz="1.5e-4"/></inertial>
  </link>
  <link name="{p}fore">
    <inertial><origin xyz="0.05 0.01 0"/><mass value="0.12"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <link name="{p}tip"/>
  <joint name="{p}j1" type="revolute">
    <origin xyz="0 0 0.03" rpy="0 0 0.3"/><parent link="{p}base_link"/><child link="{p}upper"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="3" velocity="4"/>
  </joint>
  <joint name="{p}j2" type="continuous">
    <origin xyz="0.12 0 0" rpy="1.2 0 0"/><parent link="{p}upper"/><child link="{p}fore"/>
    <axis xyz="0 1 0"/><limit effort="3" velocity="5"/>
  </joint>
  <joint name="{p}tip_joint" type="fixed">
    <origin xyz="0.1 0 0"/><parent link="{p}fore"/><child link="{p}tip"/>
  </joint>"""

MOUNT_XYZ, MOUNT_RPY = (0.02, -0.01, -0.07), (np.pi, 0.1, -0.2)


@pytest.fixture
def pair_files(tmp_path) -> tuple[Path, Path, Path]:
    """(uav, arm, the same robot in one file with the mount as a fixed joint)."""
    uav = _write(tmp_path, UAV_URDF, "quad.urdf")
    arm = _write(tmp_path, f'<robot name="arm">{ARM_LINKS.format(p="")}\n</robot>', "arm.urdf")
    body = UAV_URDF.split("</robot>")[0]
    mount = (f'<joint name="mount" type="fixed"><origin xyz="{" ".join(map(str, MOUNT_XYZ))}" '
             f'rpy="{" ".join(map(repr, MOUNT_RPY))}"/><parent link="base_link"/>'
             '<child link="arm__base_link"/></joint>')
    one = _write(tmp_path, body + ARM_LINKS.format(p="arm__") + mount + "</robot>", "one.urdf")
    return uav, arm, one


def _pair(uav: Path, arm: Path, ee: str = "tip", **kw) -> RobotModel:
    return load_urdf_pair(uav, arm, mount_xyz_m=MOUNT_XYZ, mount_rpy_rad=MOUNT_RPY,
                          ee_frame=ee, **kw)


def test_pair_needs_the_prefix(pair_files):
    """Both files name a link base_link: the raw appendModel fails, the prefixed one works."""
    uav, arm, _ = pair_files
    uav_m = pin.buildModelFromUrdf(str(uav), pin.JointModelFreeFlyer())
    arm_m = pin.buildModelFromUrdf(str(arm))
    fid = uav_m.getFrameId("base_link")
    with pytest.raises(ValueError):
        pin.appendModel(uav_m, arm_m, fid, pin.SE3.Identity())
    pin.appendModel(uav_m, prefixed(arm_m, "arm__"), fid, pin.SE3.Identity())


def test_pair_structure_and_prefixed_names(pair_files):
    uav, arm, _ = pair_files
    r = _pair(uav, arm)
    assert (r.nq, r.nv, r.nb) == (7 + 1 + 2, 6 + 2, 6)
    assert r.arm_names == ("arm__j1", "arm__j2")
    assert [j.kind for j in r.arm] == ["revolute", "continuous"]
    np.testing.assert_array_equal(r.dq_max, [4.0, 5.0])
    assert r.ee_frame_name == "arm__tip"
    names = {f.name for f in r.model.frames}
    assert {"base_link", "arm__base_link", "arm__upper", "arm__tip_joint"} <= names
    assert r.total_mass_kg == pytest.approx(urdf_masses(uav) + urdf_masses(arm), abs=1e-12)
    np.testing.assert_array_equal(r.model.frames[r.uav_frame].placement.translation,
                                  [0.004, -0.003, 0.012])
    # the arm's root link sits at the mount pose in the UAV root frame
    oMa = r.model.frames[r.model.getFrameId("arm__base_link")].placement
    np.testing.assert_allclose(oMa.translation, MOUNT_XYZ, atol=1e-15)
    np.testing.assert_allclose(oMa.rotation, pin.rpy.rpyToMatrix(*MOUNT_RPY), atol=1e-15)


def test_pair_ee_frame_with_or_without_prefix(pair_files):
    uav, arm, _ = pair_files
    assert _pair(uav, arm, "tip").ee_frame == _pair(uav, arm, "arm__tip").ee_frame
    with pytest.raises(ModelError) as ei:
        _pair(uav, arm, "tipp")
    assert ei.value.field == "model.ee_frame" and "arm__tip" in str(ei.value)


def test_pair_equals_the_same_robot_in_one_file(pair_files, rng):
    """appendModel at the mount = one URDF with the mount as a fixed joint: same inertia,
    EE Jacobian, centroidal map about B, to 1e-12, on seeded random states."""
    uav, arm, one = pair_files
    pr, single = _pair(uav, arm), load_urdf(one, "arm__tip")
    assert pr.arm_names == single.arm_names and (pr.nq, pr.nv) == (single.nq, single.nv)
    sp, ss = RobotState(pr), RobotState(single)
    for _ in range(5):
        q, v = random_state(pr, rng)
        sp.update(q, v)
        ss.update(q, v)
        for a in ("M", "J_e", "A_B", "H_arm", "ee", "r_B", "com"):
            np.testing.assert_allclose(getattr(sp, a), getattr(ss, a), atol=1e-12, err_msg=a)


def test_pair_duplicate_frame_names_inside_the_arm(tmp_path, pair_files):
    """A joint named like a link (so100's 'gripper'): the link keeps the name."""
    uav, _, _ = pair_files
    text = f'<robot name="arm">{ARM_LINKS.format(p="")}\n</robot>'
    arm = _write(tmp_path, text.replace('name="j2"', 'name="fore"'), "dup.urdf")
    r = _pair(uav, arm, "fore")
    assert r.model.frames[r.ee_frame].type == pin.FrameType.BODY
    assert r.arm_names == ("arm__j1", "arm__fore")
    assert "arm__fore__joint" in {f.name for f in r.model.frames}


def test_pair_errors(tmp_path, pair_files):
    uav, arm, one = pair_files
    with pytest.raises(ModelError) as ei:
        _pair(tmp_path / "missing.urdf", arm)
    assert ei.value.field == "model.uav_urdf" and "missing.urdf" in str(ei.value)
    with pytest.raises(ModelError) as ei:
        _pair(uav, tmp_path / "missing_arm.urdf")
    assert ei.value.field == "model.arm_urdf"
    with pytest.raises(ModelError) as ei:
        _pair(one, arm)
    assert ei.value.field == "model.uav_urdf" and "one rigid body" in str(ei.value)
    with pytest.raises(ModelError) as ei:
        _pair(uav, uav)
    assert ei.value.field == "model.arm_urdf" and "no arm joint" in str(ei.value)
    no_inertia = _write(tmp_path, '<robot name="q"><link name="base_link"/></robot>', "q0.urdf")
    with pytest.raises(ModelError) as ei:
        _pair(no_inertia, arm)
    assert ei.value.field == "model.uav_urdf" and "no <inertial>" in str(ei.value)
    with pytest.raises(ParameterError) as pe:
        load_urdf_pair(uav, arm, mount_xyz_m=(0, 0), mount_rpy_rad=(0, 0, 0), ee_frame="tip")
    assert pe.value.field == "model.mount.xyz_m"
    with pytest.raises(ModelError) as ei:
        _pair(uav, arm, arm_prefix="")
    assert ei.value.field == "model.arm_urdf" and "Pinocchio cannot append" in str(ei.value)
    assert isinstance(ei.value.__cause__, ValueError)


# -- example-robot-data -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def wheel():
    if not robots_available():
        pytest.skip(f"example-robot-data not installed: {INSTALL_HINT}")


def test_example_robot_names():
    assert {"borinot_flying_arm_2", "hextilt_flying_arm_5", "hector_so101"} <= set(
        example_robots())


def test_example_robot_absent_wheel(monkeypatch, tmp_path):
    monkeypatch.setattr(library, "_search_paths", lambda: [tmp_path])
    assert not robots_available()
    with pytest.raises(ModelError) as ei:
        example_robot("borinot_flying_arm_2")
    assert ei.value.field == "model.example_robot"
    assert 'pip install "uamqp-ik[robots]"' in str(ei.value)


def test_example_robot_unknown_name():
    with pytest.raises(ModelError) as ei:
        example_robot("borinot_flying_arm")
    assert ei.value.field == "model.example_robot" and "borinot_flying_arm_2" in str(ei.value)


@pytest.mark.parametrize("name, nq, nv, mass, joints, ee, root", [
    ("borinot_flying_arm_2", 9, 8, 2.911,
     ("flying_arm_2__j_bl_link1", "flying_arm_2__j_link1_link2"), "flying_arm_2__ee",
     ("borinot__base_link", 2.647, (0.0, 0.00244, 0.0202))),
    ("hextilt_flying_arm_5", 12, 11, 1.686,
     tuple(f"flying_arm_5__j_{a}_{b}" for a, b in [
         ("base_link", "link_1"), ("link_1", "link_2"), ("link_2", "link_3"),
         ("link_3", "link_4"), ("link_4", "link_5")]),
     "flying_arm_5__gripper", ("hextilt__base_link", 1.0194, (-0.0054412, 0.003948, -0.0087555))),
])
def test_example_flying_arms(wheel, rng, name, nq, nv, mass, joints, ee, root):
    r = example_robot(name)
    assert (r.name, r.nq, r.nv, r.base) == (name, nq, nv, "free_flyer")
    assert r.total_mass_kg == pytest.approx(mass, abs=5e-4)
    assert r.total_mass_kg == pytest.approx(urdf_masses(Path(r.source)), abs=1e-12)
    assert r.arm_names == joints and r.ee_frame_name == ee
    assert all(j.kind == "revolute" for j in r.arm)
    # velocity limits are unset in these URDFs (10000): scenarios must override them
    np.testing.assert_array_equal(r.dq_max, 10000.0)
    link, link_mass, b = root
    assert r.meta["root_link"] == link and r.meta["root_link_mass_kg"] == link_mass
    np.testing.assert_allclose(r.model.frames[r.uav_frame].placement.translation, b,
                               atol=1e-15)
    st = RobotState(r)
    q, v = random_state(r, rng)
    st.update(q, v)
    np.testing.assert_allclose(st.M[:6] @ v, st.J_Bb.T @ (st.A_B @ v), atol=1e-12)
    _assert_jacobian_matches_fd(r, rng, 3)


def test_example_pair_hector_so101(wheel):
    r = example_robot("hector_so101")
    assert (r.nq, r.nv, r.n) == (13, 12, 6)
    assert r.arm_names[0] == "arm__shoulder_pan" and r.ee_frame_name == "arm__gripper_frame_link"
    assert r.total_mass_kg == pytest.approx(1.477 + 0.632, abs=1e-3)
    st = RobotState(r).update(r.configuration(np.zeros(r.n)))
    assert st.ee[2] < st.r_B[2] - 0.1  # the arm hangs below the UAV
    r.with_limits({"arm__shoulder_pan": {"dq_max": 2.0}})
