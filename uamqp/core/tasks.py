"""What one IK step tracks: the EE task rows and the zero-reaction-torque rows (issue 8).

EE rows are a selection of the 6 world-aligned EE twist rows (vx, vy, vz, wx, wy, wz);
zero-torque rows a selection of the UAV body axes (roll = x, pitch = y, yaw = z) about which
the arm's wrench on the UAV must have zero moment (about the UAV CoG B).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uamqp.errors import ParameterError

POSITION_AXES = "xyz"
TORQUE_AXES = ("roll", "pitch", "yaw")
EE_ROW_NAMES = ("x", "y", "z", "wx", "wy", "wz")


def _position_axes(value: object) -> str:
    allowed = "a non-repeating subset of 'xyz' (world axes), e.g. 'xyz' or 'xz'"
    if isinstance(value, str):
        chars = list(value)
    elif isinstance(value, Sequence) and all(isinstance(c, str) for c in value):
        chars = list(value)
    else:
        raise ParameterError("task.position_axes", value, allowed)
    if len(set(chars)) != len(chars) or not set(chars) <= set(POSITION_AXES):
        raise ParameterError("task.position_axes", value, allowed)
    return "".join(a for a in POSITION_AXES if a in chars)  # canonical order x, y, z


def _torque_axes(value: object) -> tuple[str, ...]:
    allowed = "a non-repeating subset of ('roll', 'pitch', 'yaw') (UAV body axes)"
    names = (value,) if isinstance(value, str) else value
    if not (isinstance(names, Sequence) and all(isinstance(a, str) for a in names)):
        raise ParameterError("task.zero_torque_axes", value, allowed)
    if len(set(names)) != len(names) or not set(names) <= set(TORQUE_AXES):
        raise ParameterError("task.zero_torque_axes", value, allowed)
    return tuple(a for a in TORQUE_AXES if a in names)  # canonical order


@dataclass(frozen=True)
class TaskSpec:
    """The rows of one IK step.

    Attributes:
        position_axes: world axes of the EE position task, a subset of "xyz" (stored in the
            order x, y, z).
        orientation: add the 3 world-aligned EE angular-velocity rows (the desired
            orientation is the initial one, held).
        zero_torque_axes: UAV body axes of the zero-reaction-torque rows (Eq. 34 per axis),
            stored in the order roll, pitch, yaw; may be empty (``gj`` ignores them).

    Raises:
        ParameterError: naming ``task.position_axes``, ``task.orientation`` or
            ``task.zero_torque_axes``.
    """

    position_axes: str = "xyz"
    orientation: bool = False
    zero_torque_axes: tuple[str, ...] = TORQUE_AXES

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_axes", _position_axes(self.position_axes))
        if not isinstance(self.orientation, bool):
            raise ParameterError("task.orientation", self.orientation, "true or false")
        object.__setattr__(self, "zero_torque_axes", _torque_axes(self.zero_torque_axes))
        if not self.position_axes and not self.orientation:
            raise ParameterError("task.position_axes", self.position_axes,
                                 "at least one EE row: a non-empty subset of 'xyz' or "
                                 "task.orientation = true")

    # -- row selections ---------------------------------------------------------------------
    @property
    def ee_rows(self) -> np.ndarray:
        """Indices into the 6 EE twist rows (vx, vy, vz, wx, wy, wz) of the task rows."""
        rows = [POSITION_AXES.index(a) for a in self.position_axes]
        if self.orientation:
            rows += [3, 4, 5]
        return np.array(rows, dtype=int)

    @property
    def position_rows(self) -> np.ndarray:
        """Indices into (x, y, z) of the position task rows."""
        return np.array([POSITION_AXES.index(a) for a in self.position_axes], dtype=int)

    @property
    def torque_rows(self) -> np.ndarray:
        """Indices into the UAV body axes (x, y, z) of the zero-torque rows."""
        return np.array([TORQUE_AXES.index(a) for a in self.zero_torque_axes], dtype=int)

    @property
    def n_ee(self) -> int:
        """Number of EE task rows."""
        return len(self.position_axes) + (3 if self.orientation else 0)

    @property
    def n_torque(self) -> int:
        """Number of zero-torque rows."""
        return len(self.zero_torque_axes)

    @property
    def ee_row_names(self) -> tuple[str, ...]:
        return tuple(EE_ROW_NAMES[i] for i in self.ee_rows)

    def selection(self) -> np.ndarray:
        """(n_ee, 6) S with S @ (EE twist) = the task rows."""
        return np.eye(6)[self.ee_rows]

    def torque_selection(self) -> np.ndarray:
        """(n_torque, 3) S_tau with S_tau @ (body-frame moment) = the zero-torque rows."""
        return np.eye(3)[self.torque_rows]

    @staticmethod
    def default_for(base: str) -> TaskSpec:
        """Every row the base can act on: on a ``planar`` base the paper's (EE x and z,
        zero torque about pitch), else every position axis and every torque axis."""
        return PLANAR_TASK if base == "planar" else TaskSpec()

    def check_for(self, base: str) -> None:
        """Reject rows a base cannot act on: on a ``planar`` base only x, z and pitch exist
        (the y, roll and yaw rows of the Jacobians are identically zero).

        Raises:
            ParameterError: naming the task field.
        """
        if base != "planar":
            return
        if "y" in self.position_axes:
            raise ParameterError("task.position_axes", self.position_axes,
                                 "a subset of 'xz' on a planar base (y cannot move)")
        if self.orientation:
            raise ParameterError("task.orientation", True,
                                 "false on a planar base (only the pitch angle can move)")
        if set(self.zero_torque_axes) - {"pitch"}:
            raise ParameterError("task.zero_torque_axes", list(self.zero_torque_axes),
                                 "('pitch',) or () on a planar base")


PLANAR_TASK = TaskSpec(position_axes="xz", zero_torque_axes=("pitch",))
"""The paper's rows on the x-z plane: EE x and z, zero torque about the pitch axis."""
