"""Options of the QP step (``method.options`` of a scenario), validated strictly.

Every key, its default and its unit (docs/qp.md):

=========================  =========  ==========================================================
key                        default    meaning
=========================  =========  ==========================================================
torque_mode                ``hard``   zero-reaction-torque row (Eq. 34): ``hard`` equality,
                                      ``soft`` penalty, ``bounded`` |tau| <= tau_max, ``off``
torque_weight              1e4        soft mode weight w_tau, (kg m^2/s)^-2 (objective units)
tau_max_Nm                 0.01       bounded mode bound on the reaction torque, N m
weights                    1.0        W = diag(weights) of Eq. 5 (scalar or one per joint), > 0
posture_gain_per_s         0          k of dq_0 = -k (q - q_rest) (Eq. 7), 1/s
rest_q_rad                 null       q_rest (n angles, rad); null = the first state after reset
position_margin_rad        0.05       joints stay ``margin`` inside [q_min, q_max], rad
position_gain              0.5        fraction of the remaining range a step may use, (0, 1]
use_velocity_limits        true       |dq| <= dq_max (per link, rad/s)
ddq_max_rad_s2             null       |dq - dq_prev| <= ddq_max dt; null = off, rad/s^2
fallback_torque_weight     1e6        torque weight of the ``torque_relaxed`` level
tracking_slack_weight      1e8        weight of the tracking slack (``tracking_relaxed`` level)
max_iter                   200        iteration cap of the iterative backends
square_fast_path           true       hard mode, n = 3: accept level 0's only feasible point
                                      (A^-1 b, inside the box) without calling the solver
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


@dataclass(frozen=True)
class QpOptions:
    """Validated QP options (module docstring); build with :meth:`from_mapping`."""

    torque_mode: str = "hard"
    torque_weight: float = 1e4
    tau_max_Nm: float = 0.01
    weights: tuple[float, ...] | float = 1.0
    posture_gain_per_s: float = 0.0
    rest_q_rad: tuple[float, ...] | None = None
    position_margin_rad: float = 0.05
    position_gain: float = 0.5
    use_velocity_limits: bool = True
    ddq_max_rad_s2: float | None = None
    fallback_torque_weight: float = 1e6
    tracking_slack_weight: float = 1e8
    max_iter: int = 200
    square_fast_path: bool = True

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
    "tau_max_Nm": {"lo_open": True, "hi": 1e3, "allowed": "a number in (0, 1000] N m"},
    "fallback_torque_weight": {"lo_open": True, "hi": MAX_WEIGHT,
                               "allowed": "a number in (0, 1e12]"},
    "tracking_slack_weight": {"lo_open": True, "hi": MAX_WEIGHT,
                              "allowed": "a number in (0, 1e12]"},
    "position_gain": {"lo_open": True, "hi": 1.0, "allowed": "a number in (0, 1]"},
}


def _check(key: str, value: Any, n: int) -> Any:
    if key == "torque_mode":
        if value not in TORQUE_MODES:
            raise ParameterError(_field(key), value, "one of " + ", ".join(TORQUE_MODES))
        return value
    if key in _SCALARS:
        return _number(key, value, **_SCALARS[key])
    if key == "ddq_max_rad_s2":
        if value is None:
            return None
        return _number(key, value, lo_open=True, hi=1e6,
                       allowed="null (off) or a number in (0, 1e6] rad/s^2")
    if key in ("use_velocity_limits", "square_fast_path"):
        if not isinstance(value, bool):
            raise ParameterError(_field(key), value, "true or false")
        return value
    if key == "max_iter":
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 100_000:
            raise ParameterError(_field(key), value, "an integer in [1, 100000]")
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
