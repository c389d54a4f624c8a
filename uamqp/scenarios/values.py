"""Value types shared by the scenario schema: finite numbers that are never booleans,
vectors, inertias, and the validation error that carries (key path, message) pairs."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AllowInfNan, BaseModel, BeforeValidator, ConfigDict, Field
from pydantic_core import PydanticCustomError


def _not_bool(value: Any) -> Any:
    """YAML ``true`` must not silently become 1.0 or 1."""
    if isinstance(value, bool):
        raise PydanticCustomError("bool_not_number", "Input should be a number, not a boolean")
    return value


Finite = Annotated[float, BeforeValidator(_not_bool), AllowInfNan(False)]
Positive = Annotated[Finite, Field(gt=0.0)]
NonNegative = Annotated[Finite, Field(ge=0.0)]
Int = Annotated[int, BeforeValidator(_not_bool)]
Vec2 = tuple[Finite, Finite]


def problems_error(problems: list[tuple[str, str]]) -> PydanticCustomError:
    """A validation error carrying ``(relative key path, message)`` pairs.

    Raised from validators; the loader prefixes each key path with the validator's location.
    An empty relative key path means the location itself.
    """
    summary = "; ".join(f"{k}: {m}" if k else m for k, m in problems)
    return PydanticCustomError(
        "scenario_problems", "{summary}", {"summary": summary, "problems": problems}
    )


Vec3 = tuple[Finite, Finite, Finite]
Mat3 = tuple[Vec3, Vec3, Vec3]
Inertia3 = Annotated[Vec3 | Mat3, Field(union_mode="left_to_right")]


class Spec(BaseModel):
    """Base of every scenario section: unknown keys rejected, frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)
