"""One exception hierarchy for every error uamqp raises on purpose.

Every class carries the offending values as attributes so that callers can react
programmatically, and its message names the field, the value and what is allowed.
"""

from __future__ import annotations

from typing import Any


class UamqpError(Exception):
    """Base class of all uamqp errors."""


class ParameterError(UamqpError, ValueError):
    """A physical or numerical parameter is out of its allowed range.

    Attributes:
        field: dotted path of the offending field, e.g. ``"links[1].mass_kg"``.
        value: the value that was given.
        allowed: human-readable description of what is allowed.
    """

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is invalid: expected {allowed}")


class ScenarioError(UamqpError, ValueError):
    """A scenario file is malformed: unknown key, wrong type, wrong shape, bad range.

    Attributes:
        path: the file (or ``"<string>"``) that was being read.
        problems: list of ``(key_path, message)`` pairs.
    """

    def __init__(self, path: str, problems: list[tuple[str, str]]) -> None:
        self.path = path
        self.problems = problems
        lines = "\n".join(f"  - {key}: {msg}" for key, msg in problems)
        super().__init__(f"invalid scenario {path}:\n{lines}")


class ModelError(UamqpError):
    """A robot model cannot be built: missing or malformed URDF, unknown frame or joint,
    a root link without inertia, a missing optional robot package.

    Attributes:
        field: the scenario field or argument concerned (e.g. ``model.ee_frame``).
        detail: what is wrong and what is allowed.
    """

    def __init__(self, field: str, detail: str) -> None:
        self.field = field
        self.detail = detail
        super().__init__(f"{field}: {detail}")


class ConfigurationError(UamqpError):
    """A configuration has no solution (e.g. no balancing angle exists)."""


class SolverNotFoundError(UamqpError, KeyError):
    """A method or QP backend name is unknown or its package is not installed."""

    def __init__(self, name: str, available: list[str], hint: str = "") -> None:
        self.name = name
        self.available = available
        self.hint = hint
        msg = f"unknown or unavailable method {name!r}; available: {', '.join(available)}"
        if hint:
            msg += f". {hint}"
        super().__init__(msg)

    def __str__(self) -> str:  # KeyError would quote the message otherwise
        return self.args[0]


class SimulationError(UamqpError):
    """The validation simulator was given an inconsistent joint trajectory or diverged."""


class DivergenceError(SimulationError):
    """The simulated base state stopped being finite (the commanded motion is not physical,
    e.g. rates of thousands of rad/s near a singularity).

    Attributes:
        time_s: a time by which the state had diverged, s (the record before it is sound).
    """

    def __init__(self, time_s: float) -> None:
        self.time_s = float(time_s)
        super().__init__(f"the base state diverged by t = {self.time_s:.4f} s")


class OutputError(UamqpError):
    """An output path cannot be written (an existing file, a path under a file, no write
    permission, a folder that is not a uamqp results folder).

    Attributes:
        path: the offending path; reason: why it cannot be used.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"cannot write {path!r}: {reason}")
