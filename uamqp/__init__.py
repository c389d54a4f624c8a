"""uamqp: whole-body inverse-kinematic control of planar aerial manipulators.

Main entry points (see README.md):

* :mod:`uamqp.model`: parameters, the Pinocchio model, per-state kinematics and momentum;
* :func:`uamqp.methods.make_method`: every way of solving a step, by name
  (``trolley``, ``gj``, ``egj``, ``qp-<backend>``);
* :class:`uamqp.ik.closed_loop.ClosedLoopController`: measured state in, joint rates out;
* :class:`uamqp.simulation.ValidationSimulator`: the independent dynamic validation;
* :func:`uamqp.scenarios.load_scenario` and :func:`uamqp.runner.run_scenario`: YAML runs.
"""

from importlib import metadata as _metadata

from uamqp.errors import (
    ConfigurationError,
    ModelError,
    ParameterError,
    ScenarioError,
    SimulationError,
    SolverNotFoundError,
    UamqpError,
)

try:
    __version__ = _metadata.version("uamqp")
except _metadata.PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = [
    "ConfigurationError",
    "ModelError",
    "ParameterError",
    "ScenarioError",
    "SimulationError",
    "SolverNotFoundError",
    "UamqpError",
    "__version__",
]
