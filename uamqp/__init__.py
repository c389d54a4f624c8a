"""uamqp: whole-body inverse-kinematic control of aerial manipulators (a multicopter UAV
carrying a serial arm), on Pinocchio.

One core serves every robot; the paper's planar robot is ``paper_robot(base="planar")``.
The whole API a script needs (README.md, examples/):

* scenarios: :func:`load_scenario` (a file, YAML text or a shipped name such as
  ``"paper/s6_egj_line"``) and :func:`run_scenario` (IK + validation, a :class:`RunResult`);
  :func:`run_sweep` (a scenario over a grid or Monte Carlo samples of its fields);
* robots: :class:`RobotModel` from :func:`load_urdf`, :func:`paper_robot`,
  :func:`build_parametric` or :func:`example_robot`; :class:`RobotState` per configuration;
  balanced starts (:func:`balanced_last_joint`, :func:`balance_joints`);
* paths: :func:`line_3d`, :func:`circle_3d`, :func:`load_picking_3d` (the paper's Eq. 13
  profiles in any plane);
* the step: :class:`TaskSpec` (which rows), :func:`make_method` (``trolley``, ``gj``,
  ``egj``, ``qp-<backend>``, ``fixed-base``, ``pink``), :class:`StepResult` /
  :class:`StepStatus`;
* loops: :class:`ClosedLoopController` (your state estimate in, joint rates out) and
  :func:`plan_open_loop` (the paper's open loop); :class:`ValidationSimulator`, the
  independent dynamic check;
* errors: :class:`UamqpError` and its subclasses.
"""

import logging as _logging
from importlib import import_module as _import_module
from importlib import metadata as _metadata
from typing import TYPE_CHECKING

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

# Library messages go through `logging` (one logger per module, under "uamqp"); the application
# configures it (the `uamqp` command does: -v / -q). Nothing is printed by the library itself.
_logging.getLogger(__name__).addHandler(_logging.NullHandler())

# The public names load on first use (PEP 562), so that `import uamqp` (and the CLI's
# `--help` and its bad-input errors) do not pay for Pinocchio, the QP backends and matplotlib.
_LAZY = {
    "ClosedLoopController": "uamqp.core.closed_loop",
    "PlanOptions": "uamqp.core.planner", "plan_open_loop": "uamqp.core.planner",
    "StepResult": "uamqp.core.result", "StepStatus": "uamqp.core.result",
    "TaskSpec": "uamqp.core.tasks",
    "HoverPidParams": "uamqp.hover_pid", "PidGains": "uamqp.hover_pid",
    "available_methods": "uamqp.methods", "make_method": "uamqp.methods",
    "LinkSpec3D": "uamqp.robot.parametric", "ParametricUam": "uamqp.robot.parametric",
    "build_parametric": "uamqp.robot.parametric", "paper_robot": "uamqp.robot.parametric",
    "RobotModel": "uamqp.robot.model", "RobotState": "uamqp.robot.state",
    "example_robot": "uamqp.robot.library",
    "load_urdf": "uamqp.robot.urdf", "load_urdf_pair": "uamqp.robot.urdf",
    "balance_joints": "uamqp.robot.initial", "balanced_last_joint": "uamqp.robot.initial",
    "RunResult": "uamqp.runner", "run_scenario": "uamqp.runner", "run_sweep": "uamqp.sweeps",
    "Scenario": "uamqp.scenarios.schema", "load_scenario": "uamqp.scenarios.loader",
    "SimulationSettings": "uamqp.simulation.validation",
    "ValidationSimulator": "uamqp.simulation.validation",
    "circle_3d": "uamqp.trajectories.spatial", "line_3d": "uamqp.trajectories.spatial",
    "load_picking_3d": "uamqp.trajectories.spatial",
}

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    from uamqp.core.closed_loop import ClosedLoopController
    from uamqp.core.planner import PlanOptions, plan_open_loop
    from uamqp.core.result import StepResult, StepStatus
    from uamqp.core.tasks import TaskSpec
    from uamqp.hover_pid import HoverPidParams, PidGains
    from uamqp.methods import available_methods, make_method
    from uamqp.robot.initial import balance_joints, balanced_last_joint
    from uamqp.robot.library import example_robot
    from uamqp.robot.model import RobotModel
    from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
    from uamqp.robot.state import RobotState
    from uamqp.robot.urdf import load_urdf, load_urdf_pair
    from uamqp.runner import RunResult, run_scenario
    from uamqp.scenarios.loader import load_scenario
    from uamqp.scenarios.schema import Scenario
    from uamqp.simulation.validation import SimulationSettings, ValidationSimulator
    from uamqp.sweeps import run_sweep
    from uamqp.trajectories.spatial import circle_3d, line_3d, load_picking_3d


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'uamqp' has no attribute {name!r}")
    value = getattr(_import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


try:
    __version__ = _metadata.version("uamqp-ik")
except _metadata.PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = [
    "ClosedLoopController",
    "ConfigurationError",
    "DivergenceError",
    "HoverPidParams",
    "LinkSpec3D",
    "ModelError",
    "ParameterError",
    "ParametricUam",
    "PidGains",
    "PlanOptions",
    "RobotModel",
    "RobotState",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "SimulationSettings",
    "SolverNotFoundError",
    "StepResult",
    "StepStatus",
    "TaskSpec",
    "UamqpError",
    "ValidationSimulator",
    "__version__",
    "available_methods",
    "balance_joints",
    "balanced_last_joint",
    "build_parametric",
    "circle_3d",
    "example_robot",
    "load_scenario",
    "load_urdf",
    "line_3d",
    "load_picking_3d",
    "load_urdf_pair",
    "make_method",
    "paper_robot",
    "plan_open_loop",
    "run_scenario",
    "run_sweep",
]
