"""The generic robot layer of the spatial core: any aerial manipulator as one Pinocchio model
(planar base or free flyer; parametric or from URDF) and its per-state kinematics and
momentum (:class:`RobotState`).

The names load on first use (PEP 562), so that the plain parameter records
(:mod:`uamqp.robot.table1`) that the scenario schema reads do not import Pinocchio."""

from importlib import import_module as _import_module
from typing import TYPE_CHECKING

_LAZY = {
    "example_robot": "library", "example_robots": "library", "robots_available": "library",
    "ArmJoint": "model", "RobotModel": "model",
    "LinkSpec3D": "parametric", "ParametricUam": "parametric",
    "build_parametric": "parametric", "paper_robot": "parametric",
    "RobotState": "state", "load_urdf": "urdf", "load_urdf_pair": "urdf",
}

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    from uamqp.robot.library import example_robot, example_robots, robots_available
    from uamqp.robot.model import ArmJoint, RobotModel
    from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
    from uamqp.robot.state import RobotState
    from uamqp.robot.urdf import load_urdf, load_urdf_pair


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'uamqp.robot' has no attribute {name!r}")
    value = getattr(_import_module(f"uamqp.robot.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["ArmJoint", "LinkSpec3D", "ParametricUam", "RobotModel", "RobotState",
           "build_parametric", "example_robot", "example_robots", "load_urdf",
           "load_urdf_pair", "paper_robot", "robots_available"]
