"""Checks of plain Python arguments: a number that must be finite (and > 0), else one
:class:`~uamqp.errors.ParameterError` naming the argument.

These check values handed to functions and dataclasses (trajectories, payload). Scenario
files are checked by the pydantic types of :mod:`uamqp.scenarios.values` instead.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

from uamqp.errors import ParameterError

__all__ = ["GRAVITY_MPS2", "MAX_JOINTS", "positive", "real"]

GRAVITY_MPS2 = 9.81
"""Standard gravity |g|, m/s^2 (Table 1), the default of every model."""

MAX_JOINTS = 10
"""Most arm joints (the model, the IK and the simulator grow with n; the paper uses 2-3)."""


def real(field: str, value: Any) -> float:
    """``value`` as a finite float.

    Args:
        field: name of the argument, for the error message.
        value: the number to check (a boolean is not a number).

    Returns:
        ``float(value)``.

    Raises:
        ParameterError: ``value`` is not a finite real number.
    """
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ParameterError(field, value, "a finite real number")
    return float(value)


def positive(field: str, value: Any) -> float:
    """``value`` as a finite float > 0.

    Args:
        field: name of the argument, for the error message.
        value: the number to check (a boolean is not a number).

    Returns:
        ``float(value)``.

    Raises:
        ParameterError: ``value`` is not a finite real number > 0.
    """
    if (isinstance(value, bool) or not isinstance(value, Real)
            or not (math.isfinite(value) and value > 0.0)):
        raise ParameterError(field, value, "a finite number > 0")
    return float(value)
