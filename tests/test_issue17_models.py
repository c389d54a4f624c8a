"""Issue 17, silently wrong results and misleading messages from robot models (W1-W4, U1-U6):
every URDF value and every parametric link checked before anything runs, the error naming
the file, the link or joint and the XML line (or the scenario key path)."""

from pathlib import Path

import pytest
import yaml

from uamqp.cli import main
from uamqp.errors import ModelError, ScenarioError
from uamqp.methods import known_method_names
from uamqp.robot.urdf import load_urdf
from uamqp.scenarios import load_scenario

FIXTURE = Path(__file__).parent / "data" / "urdf" / "uam_fixture.urdf"
LINK1_INERTIA = '<inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0001"/>'


def edited(tmp_path: Path, old: str, new: str) -> Path:
    text = FIXTURE.read_text()
    assert old in text
    p = tmp_path / "model.urdf"
    p.write_text(text.replace(old, new, 1))
    return p


def line_of(path: Path, fragment: str) -> int:
    return next(i for i, ln in enumerate(path.read_text().splitlines(), 1) if fragment in ln)


def model_error(path: Path) -> str:
    with pytest.raises(ModelError) as info:
        load_urdf(path, "tool")
    assert info.value.field == "model.urdf"
    return info.value.detail


def urdf_scenario(path: Path) -> str:
    return yaml.safe_dump({
        "name": "u", "model": {"urdf": str(path), "ee_frame": "tool"},
        "initial": {"q_rad": [0.3, 0.0, 0.02]},
        "trajectory": {"type": "line", "displacement_m": [0.01, 0.0, 0.01],
                       "half_duration_s": 0.3, "accel_time_s": 0.1},
        "method": {"name": "egj"}, "output": {"plots": False}})


# ------------------------------------------------------------------------- W1: NaN and inf


@pytest.mark.parametrize("old,new,needle", [
    (LINK1_INERTIA, LINK1_INERTIA.replace('ixx="0.0005"', 'ixx="nan"'), "ixx='nan'"),
    ('<origin xyz="0 0 -0.08"/>', '<origin xyz="0 0 inf"/>', "xyz='0 0 inf'"),
    ('<mass value="0.2"/>', '<mass value="nan"/>', "mass value='nan'"),
    ('<mass value="0.2"/>', '<mass value="heavy"/>', "mass value='heavy'"),
])
def test_W1_a_non_finite_arm_inertial_is_an_error_naming_link_and_line(tmp_path, old, new,
                                                                        needle):
    p = edited(tmp_path, old, new)
    msg = model_error(p)
    assert "link 'link1'" in msg and needle in msg
    assert "'model.urdf')" in msg and "line " in msg


def test_W1_the_line_is_the_inertial_element_s(tmp_path):
    p = edited(tmp_path, '<mass value="0.2"/>', '<mass value="nan"/>')
    want = line_of(p, '<mass value="nan"/>') - 2  # its <inertial> opens two lines above
    assert f"link 'link1' (line {want} of 'model.urdf')" in model_error(p)


def test_W1_in_a_scenario_the_run_never_starts(tmp_path, capsys):
    p = edited(tmp_path, LINK1_INERTIA, LINK1_INERTIA.replace('ixx="0.0005"', 'ixx="nan"'))
    sc = tmp_path / "sc.yaml"
    sc.write_text(urdf_scenario(p))
    assert main(["run", str(sc), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "model.urdf: link 'link1'" in err and "ixx='nan'" in err
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- W2: non-physical inertia


@pytest.mark.parametrize("new,needle", [
    ('ixx="-4e-4"', "not positive semi-definite"),
    ('izz="0.0011"', "triangle inequality"),
])
def test_W2_a_non_physical_inertia_is_an_error(tmp_path, new, needle):
    key = new.split("=")[0]
    old_attr = {"ixx": 'ixx="0.0005"', "izz": 'izz="0.0001"'}[key]
    p = edited(tmp_path, LINK1_INERTIA, LINK1_INERTIA.replace(old_attr, new))
    msg = model_error(p)
    assert "link 'link1'" in msg and needle in msg


# ------------------------------------------------------------------------------ W3: mimic


def test_W3_a_mimic_joint_is_rejected(tmp_path):
    p = edited(tmp_path, '<limit lower="0" upper="0.2" effort="10" velocity="0.5"/>',
               '<limit lower="0" upper="0.2" effort="10" velocity="0.5"/>'
               '<mimic joint="shoulder" multiplier="0.1"/>')
    msg = model_error(p)
    assert "joint 'extension'" in msg and "<mimic joint='shoulder'>" in msg
    line = line_of(p, '<joint name="extension"')
    assert f"joint 'extension' (line {line} of 'model.urdf')" in msg


# ------------------------------------------------------- U1: mass, zero axis, root inertia


@pytest.mark.parametrize("old,new,needle", [
    ('<mass value="0.2"/>', '<mass value="-0.2"/>', "link 'link1'"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', "joint 'shoulder'"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 nan 0"/>', "joint 'shoulder'"),
    ('ixx="0.02"', 'ixx="nan"', "link 'uav_body'"),
    ('<origin xyz="0.05 0 -0.04" rpy="0 0 0"/>', '<origin xyz="0.05 0 -0.04" rpy="0 inf 0"/>',
     "joint 'shoulder'"),
])
def test_U1_bad_values_are_a_model_error_before_anything_runs(tmp_path, old, new, needle):
    assert needle in model_error(edited(tmp_path, old, new))


# -------------------------------------------------------------------- U2: velocity limit 0


def test_U2_a_zero_velocity_limit_names_the_urdf_joint(tmp_path):
    p = edited(tmp_path, 'effort="2" velocity="3.0"', 'effort="2" velocity="0"')
    msg = model_error(p)
    assert "joint 'wrist_roll'" in msg and "<limit velocity='0'>" in msg
    assert "joint_limits" not in msg


# --------------------------------------------------------------------- U3: the joint limit


def test_U3_too_many_joints_states_the_limit_and_the_count_in_one_short_line(tmp_path):
    links = ['<link name="base"><inertial><mass value="1"/>'
             '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>']
    for i in range(2000):
        links.append(f'<link name="l{i}"/><joint name="j{i}" type="continuous">'
                     f'<parent link="{"base" if i == 0 else f"l{i - 1}"}"/>'
                     f'<child link="l{i}"/></joint>')
    p = tmp_path / "long.urdf"
    p.write_text("<robot name='long'>" + "".join(links) + "</robot>")
    with pytest.raises(ModelError) as info:
        load_urdf(p, "l1999")
    msg = str(info.value)
    assert "2000 movable joints" in msg and "at most 10" in msg and len(msg) < 300


# ------------------------------------------------------------ W4, U4: the parametric arm

ARM = {"base": "free_flyer", "uav_mass_kg": 4.5, "uav_inertia_matrix_kgm2": [0.09, 0.09, 0.16],
       "arm": [{"axis": [0, 1, 0], "mass_kg": 0.3, "inertia_kgm2": [4e-4, 4e-4, 1e-4]},
               {"axis": [0, 1, 0], "offset_xyz_m": [0, 0, -0.1], "mass_kg": 0.2,
                "inertia_kgm2": [2e-4, 2e-4, 1e-4]}],
       "ee_xyz_m": [0, 0, -0.1]}


def arm_scenario(arm: list[dict], **initial) -> str:
    return yaml.safe_dump({
        "name": "a", "model": {**ARM, "arm": arm},
        "initial": {"q_rad": [0.3, 0.02], **initial},
        "trajectory": {"type": "line", "displacement_m": [0.01, 0.0, 0.01],
                       "half_duration_s": 0.3, "accel_time_s": 0.1},
        "method": {"name": "egj"}})


def problems(text: str) -> dict[str, str]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(text, methods=known_method_names())
    return dict(info.value.problems)


def test_W4_a_prismatic_link_needs_explicit_limits():
    arm = [ARM["arm"][0], {**ARM["arm"][1], "joint_type": "prismatic", "q_max": 0.1}]
    p = problems(arm_scenario(arm))
    assert "q_min, dq_max" in p["model.arm.1"] and "prismatic" in p["model.arm.1"]


def test_W4_with_its_limits_a_prismatic_link_loads():
    arm = [ARM["arm"][0], {**ARM["arm"][1], "joint_type": "prismatic", "q_min": -0.05,
                           "q_max": 0.1, "dq_max": 0.3}]
    sc = load_scenario(arm_scenario(arm), methods=known_method_names())
    assert sc.model.arm[1].q_max == 0.1


def test_U4_parametric_arm_errors_name_model_arm():
    arm = [ARM["arm"][0], {**ARM["arm"][1], "inertia_kgm2": [1e-4, 1e-4, 5e-4]}]
    p = problems(arm_scenario(arm))
    assert "model.arm.1.inertia_kgm2" in p and not any("model.links" in k for k in p)


# ------------------------------------------------------------------- U5, U6: start and path


def test_U5_balance_joints_that_repeat_a_joint_say_so():
    p = problems(arm_scenario(ARM["arm"], balance_joints=[2, 2]))
    assert "repeats a joint" in p["initial.balance_joints"]


def test_U6_a_circle_direction_parallel_to_its_normal_says_so():
    doc = yaml.safe_load(arm_scenario(ARM["arm"]))
    doc["trajectory"] = {"type": "circle", "diameter_m": 0.02, "normal": [0, 0, 1],
                         "direction": [0, 0, 2], "duration_s": 1.0, "accel_time_s": 0.1}
    p = problems(yaml.safe_dump(doc))
    assert "not parallel to trajectory.normal" in p["trajectory.direction"]
