"""Shared test inputs: the paper's paths (Sec. 3 line and circle, Sec. 7.2 load picking) as
keyword arguments of the path classes, read from the one place that holds their defaults
(the scenario specs), and ``SHORT``, a 0.6 s version of the paper's EGJ line as YAML text."""

from uamqp.payload import PayloadParams
from uamqp.scenarios.trajectory import CircleSpec, LineSpec, LoadPickingSpec
from uamqp.values import GRAVITY_MPS2


def _defaults(spec, drop=()) -> dict:
    return {k: f.default for k, f in spec.model_fields.items() if k not in ("type", *drop)}


_PAYLOAD = PayloadParams()
LINE = _defaults(LineSpec)
CIRCLE = _defaults(CircleSpec, drop=("normal", "direction"))
LOAD = {**_defaults(LoadPickingSpec), "grasp_time_s": _PAYLOAD.grasp_time_s,
        "lift_m": _PAYLOAD.spring_deflection_m(GRAVITY_MPS2)}
LINE_TIMING = {k: v for k, v in LINE.items() if k != "displacement_m"}
LOAD_TIMING = {k: v for k, v in LOAD.items() if k != "displacement_m"}

SHORT = """\
name: short_egj_line
model: {n_joints: 3}
initial: {q_rad: [0.6, -1.7333]}
trajectory: {type: line, displacement_m: [0.02, 0.01], half_duration_s: 0.3,
             accel_time_s: 0.1}
method: {name: egj}
output: {plots: false}
"""
