"""Real aerial manipulators shipped by the optional ``example-robot-data`` wheel
(``pip install "uamqp-ik[robots]"``, ~130 MB), loaded from the files inside the wheel by path:
no network, no import of ``example_robot_data`` (its loader package is not a dependency and
pins older data).

The wheel installs its URDFs under ``<site-packages>/cmeel.prefix/share/example-robot-data/
robots/``; :func:`robots_dir` finds that folder on ``sys.path`` and the site directories.

Velocity limits: the Borinot and Hextilt URDFs leave them unset (``velocity="10000"``), so
their arm joints read dq_max = 10000 rad/s. Scenarios must override them with realistic
values (:meth:`~uamqp.robot.model.RobotModel.with_limits`).
"""

from __future__ import annotations

import difflib
import site
import sys
from dataclasses import dataclass
from pathlib import Path

from uamqp.errors import ModelError
from uamqp.robot.model import RobotModel
from uamqp.robot.urdf import load_urdf, load_urdf_pair

INSTALL_HINT = 'pip install "uamqp-ik[robots]"'
_SUBDIR = Path("cmeel.prefix", "share", "example-robot-data", "robots")


@dataclass(frozen=True)
class ExampleRobot:
    """One robot of the wheel.

    Attributes:
        name: uamqp's name for it. description: one line for listings.
        urdf: the whole robot's URDF (or the UAV's, for a pair), relative to the robots folder.
        ee_frame: the end-effector frame.
        arm_urdf: for a pair, the arm's URDF (relative); None for a one-file robot.
        mount_xyz_m (3,) m, mount_rpy_rad (3,) rad: the arm's root link in the UAV root frame.
    """

    name: str
    description: str
    urdf: str
    ee_frame: str
    arm_urdf: str | None = None
    mount_xyz_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)


EXAMPLE_ROBOTS: dict[str, ExampleRobot] = {r.name: r for r in (
    ExampleRobot("borinot_flying_arm_2",
                 "Borinot quadrotor with a 2-DOF arm (2.911 kg, nq 9, nv 8)",
                 "borinot_description/urdf/borinot_flying_arm_2.urdf", "flying_arm_2__ee"),
    ExampleRobot("hextilt_flying_arm_5",
                 "Hextilt hexarotor with a 5-DOF arm (1.686 kg, nq 12, nv 11)",
                 "hextilt_description/urdf/hextilt_flying_arm_5.urdf",
                 "flying_arm_5__gripper"),
    # The SO-101 (0.632 kg, 5 DOF + gripper) hangs upside down 6 cm below the hector
    # quadrotor's CoG (1.477 kg): rolled by pi about the UAV x axis.
    ExampleRobot("hector_so101",
                 "hector quadrotor + SO-101 arm hanging below it (2.109 kg, nq 13, nv 12)",
                 "hector_description/robots/quadrotor_base.urdf", "gripper_frame_link",
                 arm_urdf="so_arm_description/urdf/so101.urdf",
                 mount_xyz_m=(0.0, 0.0, -0.06), mount_rpy_rad=(3.141592653589793, 0.0, 0.0)),
)}


def _search_paths() -> list[Path]:
    paths = [*sys.path, *site.getsitepackages(), site.getusersitepackages()]
    return [Path(p) for p in dict.fromkeys(paths) if p]


def find_robots_dir() -> Path | None:
    """The wheel's ``robots`` folder, or None when ``example-robot-data`` is not installed."""
    for p in _search_paths():
        cand = p / _SUBDIR
        if cand.is_dir():
            return cand
    return None


def robots_available() -> bool:
    """True when the ``example-robot-data`` wheel is installed."""
    return find_robots_dir() is not None


def robots_dir() -> Path:
    """The wheel's ``robots`` folder.

    Raises:
        ModelError(model.example_robot): the wheel is absent (the message gives the install
            command).
    """
    d = find_robots_dir()
    if d is None:
        raise ModelError("model.example_robot",
                         "the example-robot-data package is not installed (no "
                         f"{_SUBDIR.as_posix()} on sys.path): {INSTALL_HINT}")
    return d


def example_robots() -> list[str]:
    """Names accepted by :func:`example_robot` (whether or not the wheel is installed)."""
    return sorted(EXAMPLE_ROBOTS)


def example_robot(name: str) -> RobotModel:
    """The robot ``name`` of :data:`EXAMPLE_ROBOTS`, free-flying, with the URDF's limits
    (velocity limits of Borinot and Hextilt read 10000: override them, module docstring).

    Raises:
        ModelError(model.example_robot): unknown name (with the known and nearest ones) or
            the wheel is absent (with ``pip install "uamqp-ik[robots]"``); any error of the
            URDF loaders.
    """
    spec = EXAMPLE_ROBOTS.get(name)
    if spec is None:
        near = difflib.get_close_matches(str(name), EXAMPLE_ROBOTS, n=3, cutoff=0.3)
        raise ModelError("model.example_robot",
                         f"unknown example robot {name!r}; expected one of "
                         f"{', '.join(example_robots())}"
                         + (f" (nearest: {', '.join(near)})" if near else ""))
    root = robots_dir()
    if spec.arm_urdf is None:
        return load_urdf(root / spec.urdf, spec.ee_frame, name=spec.name)
    return load_urdf_pair(root / spec.urdf, root / spec.arm_urdf,
                          mount_xyz_m=spec.mount_xyz_m, mount_rpy_rad=spec.mount_rpy_rad,
                          ee_frame=spec.ee_frame, name=spec.name)
