"""Scenario files: a strict YAML schema for the paper's experiments and their variants.

The names load on first use (PEP 562): :mod:`uamqp.scenarios.shipped` (the shipped files by
name) imports nothing heavy, so a mistyped scenario name is answered at once."""

from importlib import import_module as _import_module
from typing import TYPE_CHECKING

_LAZY = {"load_scenario": "uamqp.scenarios.loader", "Scenario": "uamqp.scenarios.schema"}

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    from uamqp.scenarios.loader import load_scenario
    from uamqp.scenarios.schema import Scenario


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'uamqp.scenarios' has no attribute {name!r}")
    value = getattr(_import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["Scenario", "load_scenario"]
