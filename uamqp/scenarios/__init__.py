"""Scenario files: a strict YAML schema for the paper's experiments and their variants."""

from uamqp.scenarios.loader import load_scenario
from uamqp.scenarios.schema import Scenario

__all__ = ["Scenario", "load_scenario"]
