"""uamqp: whole-body inverse-kinematic control of aerial manipulators (a multicopter UAV
carrying a serial arm), on Pinocchio.

One core serves every robot; the paper's planar robot is ``paper_robot(base="planar")``.
The whole API a script needs (README.md, examples/):

* scenarios: :func:`load_scenario` (a file, YAML text or a shipped name such as
  ``"paper/s6_egj_line"``) and :func:`run_scenario` (IK + validation, a :class:`RunResult`);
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

from importlib import metadata as _metadata

from uamqp.core.closed_loop import ClosedLoopController
from uamqp.core.planner import PlanOptions, plan_open_loop
from uamqp.core.result import StepResult, StepStatus
from uamqp.core.tasks import TaskSpec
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
from uamqp.hover_pid import HoverPidParams, PidGains
from uamqp.methods import available_methods, make_method
from uamqp.robot import (
    LinkSpec3D,
    ParametricUam,
    RobotModel,
    RobotState,
    build_parametric,
    example_robot,
    load_urdf,
    load_urdf_pair,
    paper_robot,
)
from uamqp.robot.initial import balance_joints, balanced_last_joint
from uamqp.runner import RunResult, run_scenario
from uamqp.scenarios import Scenario, load_scenario
from uamqp.simulation import SimulationSettings, ValidationSimulator
from uamqp.trajectories.spatial import circle_3d, line_3d, load_picking_3d

try:
    __version__ = _metadata.version("uamqp")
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
]
