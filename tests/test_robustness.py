"""Issue 10, "Nothing lost, nothing hidden": one test per defect, numbered as in the issue."""

import json
from pathlib import Path

import pytest

from uamqp.cli import main
from uamqp.errors import ScenarioError
from uamqp.ik.registry import known_method_names
from uamqp.scenarios import load_scenario
from uamqp.scenarios.loader import MAX_YAML_NODES

SHORT = """\
name: short_egj_line
model: {n_joints: 3}
initial: {q_rad: [0.6, -1.7333]}
trajectory: {type: line, displacement_m: [0.02, 0.01], half_duration_s: 0.3,
             accel_time_s: 0.1}
method: {name: egj}
output: {plots: false}
"""


def problems(text: str) -> dict[str, str]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(text, methods=known_method_names())
    return dict(info.value.problems)


def write(tmp_path: Path, text: str, name: str = "sc.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def alias_bomb(levels: int) -> str:
    """``levels`` nested anchors of nine aliases each: 9**levels values once expanded."""
    lines = ['a0: &a0 ["x","x","x","x","x","x","x","x","x"]']
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- defect 1


def test_1_alias_bomb_is_rejected_before_it_is_expanded():
    p = problems(alias_bomb(9) + SHORT)
    assert list(p) == ["<yaml>"]
    assert f"more than {MAX_YAML_NODES} values" in p["<yaml>"] and "alias" in p["<yaml>"]


def test_1_unknown_key_message_never_renders_a_large_value():
    p = problems(alias_bomb(5) + SHORT)  # 59 049 values: allowed, but unknown keys
    assert set(p) == {f"a{i}" for i in range(5)}
    assert all(len(msg) < 400 for msg in p.values())
    assert "..." in p["a4"]


def test_1_recursive_alias_is_an_error():
    p = problems("loop: &l [*l]\n" + SHORT)
    assert "refers to itself" in p["<yaml>"]


# ------------------------------------------------------------------------------- defect 2


def test_2_n_joints_is_bounded_at_load_time():
    q = ", ".join(["0.1"] * 9999)
    text = SHORT.replace("model: {n_joints: 3}", "model: {n_joints: 10000}").replace(
        "q_rad: [0.6, -1.7333]", f"q_rad: [{q}]")
    p = problems(text)
    assert "less than or equal to 10" in p["model.n_joints"]


def test_2_run_size_is_bounded():
    text = SHORT.replace("method: {name: egj}", "method: {name: egj}\n"
                         "validation: {dt_s: 1.0e-9}\nik: {dt_s: 1.0e-9}")
    p = problems(text)
    assert "at most 500000" in p["validation.dt_s"] and "at most 500000" in p["ik.dt_s"]


# ------------------------------------------------------------------------------ defect 12


@pytest.mark.parametrize("old,new,key", [
    ("model: {n_joints: 3}", "model: {n_joints: 3, uav_mass_kg: 1.0e308}", "model.uav_mass_kg"),
    ("model: {n_joints: 3}", "model: {n_joints: 3, links: [{}, {length_m: 1.0e308}, {}]}",
     "model.links.1.length_m"),
    ("model: {n_joints: 3}", "model: {n_joints: 3, gravity_mps2: 1.0e308}",
     "model.gravity_mps2"),
    ("half_duration_s: 0.3", "half_duration_s: 1.0e308", "trajectory.half_duration_s"),
    ("displacement_m: [0.02, 0.01]", "displacement_m: [1.0e308, 0.01]",
     "trajectory.displacement_m.0"),
])
def test_12_huge_values_name_their_own_field(old, new, key):
    p = problems(SHORT.replace(old, new))
    assert list(p) == [key]
    assert "less than or equal to" in p[key]


def test_12_exponent_without_a_dot_is_a_number_everywhere():
    sc = load_scenario(SHORT.replace("method: {name: egj}",
                                     "method: {name: qp-proxqp, options: {tau_max_Nm: 1e-3}}\n"
                                     "ik: {dt_s: 1e-3}\nvalidation: {dt_s: 5e-4}"),
                       methods=known_method_names())
    assert sc.ik.dt_s == 1e-3 and sc.validation.dt_s == 5e-4
    assert sc.method.options == {"tau_max_Nm": 1e-3}
