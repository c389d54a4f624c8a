"""Value types shared by the scenario schema: finite numbers that are never booleans,
vectors, inertias, and the validation error that carries (key path, message) pairs."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import AllowInfNan, BaseModel, BeforeValidator, ConfigDict, Field
from pydantic_core import PydanticCustomError

from uamqp.values import MAX_JOINTS  # noqa: F401 (re-exported: the arm bound)


def _not_bool(value: Any) -> Any:
    """YAML ``true`` must not silently become 1.0 or 1."""
    if isinstance(value, bool):
        raise PydanticCustomError("bool_not_number", "Input should be a number, not a boolean")
    return value


Finite = Annotated[float, BeforeValidator(_not_bool), AllowInfNan(False)]
Positive = Annotated[Finite, Field(gt=0.0)]
NonNegative = Annotated[Finite, Field(ge=0.0)]
Int = Annotated[int, BeforeValidator(_not_bool)]

# Allowed ranges of the physical quantities (docs/conventions.md, "Allowed ranges"): wide
# enough for any aerial manipulator, narrow enough that a typo such as 1e308 is reported
# at its own key and not as a failure somewhere downstream.
MAX_DURATION_S = 600.0
"""Longest task time, s."""
MAX_IK_STEPS = 500_000
"""Most control steps of a run: task duration / ik.dt_s."""
MAX_SIM_STEPS = 500_000
"""Most validation-simulator steps of a run: task duration / validation.dt_s."""
MAX_ANGLE_RAD = 2.0 * math.pi
"""Largest |angle| of a joint limit or initial joint angle, rad."""

Mass = Annotated[Finite, Field(gt=0.0, le=1000.0)]  # kg
Inertia = Annotated[Finite, Field(gt=0.0, le=1000.0)]  # kg m^2
Length = Annotated[Finite, Field(gt=0.0, le=10.0)]  # m
Offset = Annotated[Finite, Field(ge=-10.0, le=10.0)]  # m
Angle = Annotated[Finite, Field(ge=-MAX_ANGLE_RAD, le=MAX_ANGLE_RAD)]  # rad
Rate = Annotated[Finite, Field(gt=0.0, le=100.0)]  # rad/s
Gravity = Annotated[Finite, Field(ge=0.0, le=100.0)]  # m/s^2
Duration = Annotated[Finite, Field(gt=0.0, le=MAX_DURATION_S)]  # s
Gain = Annotated[Finite, Field(ge=0.0, le=1e6)]  # PID gain, SI units of its axis
Stiffness = Annotated[Finite, Field(gt=0.0, le=1e7)]  # N/m
InertiaEntry = Annotated[Finite, Field(ge=-1000.0, le=1000.0)]  # kg m^2
Vec2 = tuple[Offset, Offset]  # m


def _two_or_three(value: Any) -> Any:
    if isinstance(value, (list, tuple)) and len(value) not in (2, 3):
        raise PydanticCustomError("vector_size", "expected (dx, dz) in the x-z plane or "
                                  "(dx, dy, dz): 2 or 3 numbers, got {n}", {"n": len(value)})
    return value


Displacement = Annotated[tuple[Offset, ...], BeforeValidator(_two_or_three)]
"""(dx, dz) in the x-z plane or (dx, dy, dz), m."""


def problems_error(problems: list[tuple[str, str]]) -> PydanticCustomError:
    """A validation error carrying ``(relative key path, message)`` pairs.

    Raised from validators; the loader prefixes each key path with the validator's location.
    An empty relative key path means the location itself.
    """
    summary = "; ".join(f"{k}: {m}" if k else m for k, m in problems)
    return PydanticCustomError(
        "scenario_problems", "{summary}", {"summary": summary, "problems": problems}
    )


Vec3 = tuple[Offset, Offset, Offset]  # m, rad or a direction
Row3 = tuple[InertiaEntry, InertiaEntry, InertiaEntry]
Mat3 = tuple[Row3, Row3, Row3]


def _diagonal_to_matrix(value: Any) -> Any:
    """An inertia given as its diagonal (3 numbers) becomes the 3x3 matrix."""
    if isinstance(value, (list, tuple)) and len(value) == 3 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
        a, b, c = value
        return ((a, 0.0, 0.0), (0.0, b, 0.0), (0.0, 0.0, c))
    return value


Inertia3 = Annotated[Mat3, BeforeValidator(_diagonal_to_matrix)]


def diagonal(a: float, b: float, c: float) -> tuple:
    """The 3x3 inertia diag(a, b, c) as an :data:`Inertia3` value (for defaults)."""
    return _diagonal_to_matrix((a, b, c))
"""A 3x3 inertia about the CoM, kg m^2, given in full or as its diagonal (3 numbers)."""


class Spec(BaseModel):
    """Base of every scenario section: unknown keys rejected, frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)
