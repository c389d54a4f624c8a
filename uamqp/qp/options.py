"""Options of the QP step (``method.options`` of a scenario), validated strictly.

Every key, its default and its unit (docs/qp.md):

=========================  =========  ==========================================================
key                        default    meaning
=========================  =========  ==========================================================
torque_mode                ``hard``   zero-reaction-torque rows (Eq. 34): ``hard`` (exact
                                      penalty, = equality where feasible), ``soft`` (quadratic
                                      penalty), ``bounded`` (|tau| <= tau_max), ``off``; one mode
                                      or a mapping per axis {roll, pitch, yaw}
torque_weight              1e4        soft mode weight w_soft, (kg m^2/s)^-2 (objective units);
                                      a number or a mapping per axis
tau_max_Nm                 0.01       bounded mode bound on the reaction torque, N m; a number
                                      or a mapping per axis; ``auto``: the rotors' torque margin
                                      at hover (uamqp.qp.actuators.resolve_tau_max)
weights                    1.0        W = diag(weights) of Eq. 5 (scalar or one per joint), > 0
posture_gain_per_s         0          k of dq_0 = -k (q - q_rest) (Eq. 7), 1/s
rest_q_rad                 null       q_rest (n angles, rad); null = the first state after reset
position_margin_rad        0.05       joints stay ``margin`` inside [q_min, q_max], rad
position_gain              0.5        fraction of the remaining range braking may use, (0, 1]
use_velocity_limits        true       |dq| <= dq_max (per joint, rad/s)
ddq_max_rad_s2             null       |dq - dq_prev| <= ddq_max dt; null = off, rad/s^2
tracking_penalty           1e6        exact-penalty (L1) weight w_track of the tracking rows
torque_penalty             1e4        exact-penalty (L1) weight w_tau of hard/bounded torque
                                      rows (w_track >> w_tau: tracking has priority)
slack_regularization       1e-4       eps: slack terms w (|s| + eps s^2 / 2) (strict convexity),
                                      per row unit
max_iter                   null       iteration cap of an iterative backend per level of its
                                      hierarchy (uamqp.qp.hierarchy); null = the backend's own
                                      (ProxQP 30, OSQP 400: QpBackend.default_max_iter). It
                                      bounds a step's time: an iterate stopped there is still
                                      polished and certified, else the fallback answers
kkt_shortcut               true       KKT shortcut: take the equality-constrained solution when
                                      it is in the box with multipliers below the penalties
                                      (then it is the QP's optimum, no backend call), then the
                                      warm set (the last step's active set, solved and
                                      certified the same way); false: the backend solves
                                      every step
joint_effort_limits        false      |tau_j| <= effort_j per arm joint (the URDF's ``effort``
                                      or ``model.joint_limits.NAME.effort_Nm``) and the
                                      static-torque rows (JointTorqueLimit, StaticTorqueLimit),
                                      soft: exact penalty above tracking (docs/actuators.md)
tau_rate_max_Nm_s          null       |tau_R(k) - tau_R(k-1)| <= rate dt on the reaction-torque
                                      rows, N m/s, soft as above (TorqueRateLimit); null = off
=========================  =========  ==========================================================

Upper bounds (so that a typo such as 1e308 is named here, not by a solver): every weight
<= 1e12, posture_gain_per_s <= 1e3 1/s, position_margin_rad <= pi, tau_max_Nm <= 1e3 N m,
ddq_max_rad_s2 <= 1e6 rad/s^2, max_iter <= 100000, |rest_q_rad| <= 2 pi rad.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from uamqp.errors import ParameterError

TORQUE_MODES = ("hard", "soft", "bounded", "off")
AXES = ("roll", "pitch", "yaw")
PerAxis = Any  # a value, or a mapping {axis: value} over AXES


@dataclass(frozen=True)
class QpOptions:
    """Validated QP options (module docstring); build with :meth:`from_mapping`."""

    torque_mode: PerAxis = "hard"
    torque_weight: PerAxis = 1e4
    tau_max_Nm: PerAxis = 0.01
    weights: tuple[float, ...] | float = 1.0
    posture_gain_per_s: float = 0.0
    rest_q_rad: tuple[float, ...] | None = None
    position_margin_rad: float = 0.05
    position_gain: float = 0.5
    use_velocity_limits: bool = True
    ddq_max_rad_s2: float | None = None
    tracking_penalty: float = 1e6
    torque_penalty: float = 1e4
    slack_regularization: float = 1e-4
    max_iter: int | None = None
    kkt_shortcut: bool = True
    joint_effort_limits: bool = False
    tau_rate_max_Nm_s: float | None = None

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any] | None, n_joints: int) -> QpOptions:
        """Check ``options`` (a scenario's ``method.options``) for an ``n_joints`` arm.

        Raises:
            ParameterError: unknown key, wrong type, negative / NaN / out-of-range value;
                ``field`` is ``method.options.<key>``.
        """
        options = dict(options or {})
        known = {f.name for f in fields(cls)}
        for key in options:
            if key not in known:
                raise ParameterError(f"method.options.{key}", options[key],
                                     f"a known QP option: {', '.join(sorted(known))}")
        kw: dict[str, Any] = {}
        for key, value in options.items():
            kw[key] = _check(key, value, n_joints)
        return cls(**kw)

    def axis(self, key: str, axis: str, resolve: bool = True) -> Any:
        """The value of a per-axis option (``torque_mode``, ``torque_weight``, ``tau_max_Nm``)
        for one axis (roll, pitch or yaw).

        Raises:
            ParameterError: ``tau_max_Nm`` is ``auto`` there and not resolved from the rotors
                (``uamqp.qp.actuators.resolve_tau_max``); ``resolve=False`` returns it.
        """
        v = getattr(self, key)
        if isinstance(v, Mapping):
            v = v.get(axis, getattr(QpOptions, key))
        if resolve and isinstance(v, str) and v == "auto":
            raise ParameterError(_field(f"{key}.{axis}"), v, "resolved from the rotors before "
                                 "the QP is built (uamqp.qp.actuators.resolve_tau_max; the "
                                 "scenario needs validation.actuators.rotors)")
        return v

    @staticmethod
    def frozen_axes(values: Mapping[str, Any]) -> Mapping[str, Any]:
        """A read-only per-axis mapping (for :func:`dataclasses.replace`)."""
        return _FrozenMap(values)

    def weight_vector(self, n: int) -> np.ndarray:
        """diag(W) as an (n,) array."""
        if isinstance(self.weights, tuple):
            return np.array(self.weights, dtype=float)
        return np.full(n, float(self.weights))


def _field(key: str) -> str:
    return f"method.options.{key}"


def _number(key: str, value: Any, *, lo: float = 0.0, lo_open: bool = False,
            hi: float = math.inf, allowed: str = "") -> float:
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
          and math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi)
    if not ok:
        raise ParameterError(_field(key), value, allowed or "a finite number >= 0")
    return float(value)


MAX_WEIGHT = 1e12
_SCALARS: dict[str, dict[str, Any]] = {  # key: bounds of _number
    "torque_weight": {"hi": MAX_WEIGHT, "allowed": "a number in [0, 1e12]"},
    "posture_gain_per_s": {"hi": 1e3, "allowed": "a number in [0, 1000] 1/s"},
    "position_margin_rad": {"hi": math.pi, "allowed": "a number in [0, pi] rad"},
    "tau_max_Nm": {"lo_open": True, "hi": 1e3,
                   "allowed": "a number in (0, 1000] N m, or auto (the rotors' margin)"},
    "tracking_penalty": {"lo_open": True, "hi": MAX_WEIGHT, "allowed": "a number in (0, 1e12]"},
    "torque_penalty": {"lo_open": True, "hi": MAX_WEIGHT, "allowed": "a number in (0, 1e12]"},
    "slack_regularization": {"lo_open": True, "hi": 1e6, "allowed": "a number in (0, 1e6]"},
    "position_gain": {"lo_open": True, "hi": 1.0, "allowed": "a number in (0, 1]"},
}


def _per_axis(key: str, value: Any, n: int) -> Any:
    """A per-axis option: one value, or a mapping {roll, pitch, yaw: value} (frozen)."""
    if not isinstance(value, Mapping):
        return _check_one(key, value, n)
    out = {}
    for axis, v in value.items():
        if axis not in AXES:
            raise ParameterError(_field(f"{key}.{axis}"), v, "an axis among roll, pitch, yaw")
        out[axis] = _check_one(key, v, n, f"{key}.{axis}")
    return _FrozenMap(out)


class _FrozenMap(dict):
    """A read-only, hashable per-axis mapping (QpOptions is frozen)."""

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(tuple(sorted(self.items())))

    def __setitem__(self, key, value):
        raise TypeError("per-axis options are read-only")


def _check(key: str, value: Any, n: int) -> Any:
    if key in ("torque_mode", "torque_weight", "tau_max_Nm"):
        return _per_axis(key, value, n)
    return _check_one(key, value, n)


def _check_one(key: str, value: Any, n: int, name: str | None = None) -> Any:
    name = name or key
    if key == "torque_mode":
        if not isinstance(value, str) or value not in TORQUE_MODES:
            raise ParameterError(_field(name), value, "one of " + ", ".join(TORQUE_MODES)
                                 + " (or a mapping per axis roll, pitch, yaw)")
        return value
    if key == "tau_max_Nm" and isinstance(value, str) and value == "auto":
        return value  # the rotors' torque margin, resolved at load (qp.actuators)
    if key in _SCALARS:
        return _number(name, value, **_SCALARS[key])
    if key == "ddq_max_rad_s2":
        if value is None:
            return None
        return _number(key, value, lo_open=True, hi=1e6,
                       allowed="null (off) or a number in (0, 1e6] rad/s^2")
    if key == "tau_rate_max_Nm_s":
        if value is None:
            return None
        return _number(key, value, lo_open=True, hi=1e6,
                       allowed="null (off) or a number in (0, 1e6] N m/s")
    if key in ("use_velocity_limits", "kkt_shortcut", "joint_effort_limits"):
        if not isinstance(value, bool):
            raise ParameterError(_field(key), value, "true or false")
        return value
    if key == "max_iter":
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or not 1 <= value <= 100_000):
            raise ParameterError(_field(key), value,
                                 "null (the backend's own cap) or an integer in [1, 100000]")
        return value
    if key == "weights":
        one = "a number in (0, 1e12]"
        if isinstance(value, (list, tuple)):
            if len(value) != n:
                raise ParameterError(_field(key), value,
                                     f"{one} or a list of {n} of them (one per joint)")
            return tuple(_number(f"{key}[{i}]", v, lo_open=True, hi=MAX_WEIGHT, allowed=one)
                         for i, v in enumerate(value))
        return _number(key, value, lo_open=True, hi=MAX_WEIGHT, allowed=f"{one} or a list of {n}")
    if key == "rest_q_rad":
        if value is None:
            return None
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise ParameterError(_field(key), value, f"null or a list of {n} angles (rad)")
        return tuple(_number(f"{key}[{i}]", v, lo=-2 * math.pi, hi=2 * math.pi,
                             allowed="an angle in [-2 pi, 2 pi] rad")
                     for i, v in enumerate(value))
    raise ParameterError(_field(key), value, "a known QP option")  # unreachable
