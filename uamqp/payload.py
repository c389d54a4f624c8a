"""Payload of the load-picking task (Sec. 7.1): weight, inertia and elastic support contact.

With z up, the force the load applies ON the end effector once grasped is (Eq. 35, 36)

    F = (0, -m_c g) - m_c a_c + (0, max(0, k_S (z_S - z_c))),

where a_c and z_c are the load's acceleration and height (those of the EE, which holds it).
The paper prints +m_c g in Eq. 35; with z up the weight points down, so that is a sign
misprint. The unloaded spring height z_S = z_grasp + m_c g / k_S puts the resting load in
equilibrium at the grasp, so F is continuous (zero) at the grasp when the EE is at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Real
from typing import Any

import numpy as np

from uamqp.errors import ParameterError
from uamqp.robot.table1 import GRAVITY_MPS2


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite real number")
    return float(value)


def _positive(name: str, value: Any) -> float:
    ok = isinstance(value, Real) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value > 0.0):
        raise ParameterError(name, value, "a finite number > 0")
    return float(value)


@dataclass(frozen=True)
class PayloadParams:
    """Load of Sec. 7.2 (paper values as defaults).

    Attributes:
        mass_kg: m_c, kg (> 0).
        spring_stiffness_N_per_m: k_S of the support contact (Eq. 36), N/m (> 0).
        grasp_time_s: instant the EE grasps the load, s (> 0).
    """

    mass_kg: float = 0.2
    spring_stiffness_N_per_m: float = 200.0
    grasp_time_s: float = 1.6

    def __post_init__(self) -> None:
        for name in ("mass_kg", "spring_stiffness_N_per_m", "grasp_time_s"):
            object.__setattr__(self, name, _positive(f"payload.{name}", getattr(self, name)))

    def spring_deflection_m(self, g: float = GRAVITY_MPS2) -> float:
        """Static deflection m_c g / k_S of the support under the load, m (Eq. 36)."""
        return self.mass_kg * g / self.spring_stiffness_N_per_m


@dataclass(frozen=True)
class Payload:
    """A load resting on an elastic support, grasped by the EE at ``params.grasp_time_s``.

    Attributes:
        params: mass, stiffness and grasp time.
        g: gravity, m/s^2 (>= 0, along -z).
        z_grasp_m: EE (and load) height at the grasp, m.
        z_spring_m: unloaded support height z_S = z_grasp + m_c g / k_S, m (Eq. 36).
    """

    params: PayloadParams
    g: float
    z_grasp_m: float
    z_spring_m: float = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.params, PayloadParams):
            raise ParameterError("payload", self.params, "a PayloadParams")
        g = _real("payload.g", self.g)
        if g < 0.0:
            raise ParameterError("payload.g", g, ">= 0 m/s^2 (gravity acts along -z)")
        z = _real("payload.z_grasp_m", self.z_grasp_m)
        object.__setattr__(self, "g", g)
        object.__setattr__(self, "z_grasp_m", z)
        p = self.params
        # equilibrium at the grasp: k_S (z_S - z_grasp) = m_c g (Eq. 36)
        object.__setattr__(self, "z_spring_m", z + p.mass_kg * self.g / p.spring_stiffness_N_per_m)

    def attached(self, t: float) -> bool:
        """True from the grasp instant on (t >= grasp_time_s, s)."""
        return t >= self.params.grasp_time_s

    def contact_force_z(self, z_c: float) -> float:
        """Support force on the load at height z_c (m): max(0, k_S (z_S - z_c)), N (Eq. 36)."""
        return max(0.0, self.params.spring_stiffness_N_per_m * (self.z_spring_m - z_c))  # Eq. 36

    def ee_force(self, t: float, a_c: np.ndarray, z_c: float) -> np.ndarray:
        """Force (2,) of the load ON the end effector, N (Eq. 35 with z up; zero before the grasp).

        Args:
            t: time, s.
            a_c: (2,) load (= EE) acceleration, m/s^2.
            z_c: load (= EE) height, m.
        """
        if t < self.params.grasp_time_s:
            return np.zeros(2)
        m = self.params.mass_kg
        fz = -m * self.g - m * float(a_c[1]) + self.contact_force_z(z_c)  # Eq. 35, 36
        return np.array((-m * float(a_c[0]), fz))

    def ee_force_3d(self, t: float, a_c: np.ndarray, z_c: float) -> np.ndarray:
        """Force (3,) of the load ON the end effector in 3-D, N (Eq. 35 with z up, world frame;
        zero before the grasp): -m_c a_c - m_c g e_z + F_spring e_z.

        Args:
            t: time, s; a_c: (3,) load (= EE) acceleration, m/s^2; z_c: its height, m.
        """
        if t < self.params.grasp_time_s:
            return np.zeros(3)
        m = self.params.mass_kg
        a = np.asarray(a_c, dtype=float)
        return np.array((-m * a[0], -m * a[1],
                         -m * self.g - m * a[2] + self.contact_force_z(z_c)))  # Eqs. 35-36
