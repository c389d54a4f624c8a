"""The generic robot layer of the spatial core: any aerial manipulator as one Pinocchio model
(planar base or free flyer; parametric or from URDF) and its per-state kinematics and
momentum (:class:`RobotState`)."""

from uamqp.robot.library import example_robot, example_robots, robots_available
from uamqp.robot.model import ArmJoint, RobotModel
from uamqp.robot.parametric import LinkSpec3D, ParametricUam, build_parametric, paper_robot
from uamqp.robot.state import RobotState
from uamqp.robot.urdf import load_urdf, load_urdf_pair

__all__ = ["ArmJoint", "LinkSpec3D", "ParametricUam", "RobotModel", "RobotState",
           "build_parametric", "example_robot", "example_robots", "load_urdf",
           "load_urdf_pair", "paper_robot", "robots_available"]
