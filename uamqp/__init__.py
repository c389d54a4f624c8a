"""uamqp: whole-body inverse-kinematic control of aerial manipulators (planar and 3-D).

Main entry points (see README.md):

* :mod:`uamqp.robot`: any UAM as one Pinocchio model (``load_urdf``, ``load_urdf_pair``,
  ``example_robot``, ``build_parametric``, ``paper_robot``) and its per-state momentum
  (``RobotState``); :mod:`uamqp.model`: the paper's planar model (its fast path);
* :func:`uamqp.methods.make_core_method` (any robot: ``gj``, ``egj``, ``qp-<backend>``,
  ``fixed-base``, ``pink``) and :func:`uamqp.methods.make_method` (the planar path);
* :class:`uamqp.core.closed_loop.CoreClosedLoopController` and
  :class:`uamqp.ik.closed_loop.ClosedLoopController`: measured state in, joint rates out;
* :class:`uamqp.simulation.SpatialValidationSimulator` and
  :class:`uamqp.simulation.ValidationSimulator`: the independent dynamic validation;
* :func:`uamqp.scenarios.load_scenario` and :func:`uamqp.runner.run_scenario`: YAML runs.
"""

from importlib import metadata as _metadata

from uamqp.errors import (
    ConfigurationError,
    DivergenceError,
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
    "DivergenceError",
    "ModelError",
    "ParameterError",
    "ScenarioError",
    "SimulationError",
    "SolverNotFoundError",
    "UamqpError",
    "__version__",
]
