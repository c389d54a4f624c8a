"""Physical parameters of a planar aerial manipulator (UAV + serial arm).

Defaults are the paper's Table 1 (Pasetto, Vyas, Cocuzza 2022). Every field is validated on
construction; a bad value raises :class:`uamqp.errors.ParameterError` naming the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uamqp.errors import ParameterError

GRAVITY_MPS2 = 9.81


def _positive(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0.0:
        raise ParameterError(name, value, "a finite number > 0")


def _finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite number")


@dataclass(frozen=True)
class LinkParams:
    """One rigid link of the arm, hinged at its proximal joint (Table 1 defaults).

    Attributes:
        mass_kg: link mass m_i.
        inertia_kgm2: moment of inertia about the link CoG, axis normal to the plane (I_g,i).
        length_m: joint-to-next-joint (or tip) distance l_i.
        com_m: distance a_i from the proximal joint to the link CoG, along the link.
        q_min_rad, q_max_rad: joint position limits (relative angle q_i).
        dq_max_rad_s: joint speed limit, symmetric.
    """

    mass_kg: float = 1.0
    inertia_kgm2: float = 6e-4
    length_m: float = 0.13
    com_m: float = 0.065
    q_min_rad: float = -2.9
    q_max_rad: float = 2.9
    dq_max_rad_s: float = 4.0

    def validate(self, prefix: str) -> None:
        _positive(f"{prefix}.mass_kg", self.mass_kg)
        _positive(f"{prefix}.inertia_kgm2", self.inertia_kgm2)
        _positive(f"{prefix}.length_m", self.length_m)
        _finite(f"{prefix}.com_m", self.com_m)
        _finite(f"{prefix}.q_min_rad", self.q_min_rad)
        _finite(f"{prefix}.q_max_rad", self.q_max_rad)
        if self.q_min_rad >= self.q_max_rad:
            raise ParameterError(
                f"{prefix}.q_min_rad", self.q_min_rad, f"< q_max_rad = {self.q_max_rad}"
            )
        _positive(f"{prefix}.dq_max_rad_s", self.dq_max_rad_s)

    def __post_init__(self) -> None:
        self.validate("link")


@dataclass(frozen=True)
class UamParams:
    """A planar UAM: a rigid UAV (x, z, phi) carrying an n-link planar arm.

    Attributes:
        uav_mass_kg: m_UAV (Table 1: 4.2 kg).
        uav_inertia_kgm2: I_UAV about the UAV CoG, normal to the plane (0.4097 kg m^2).
        mount_x_m, mount_z_m: joint-1 position in the UAV body frame, from the UAV CoG
            ((x0, z0) = (0, -0.06) m).
        links: one :class:`LinkParams` per joint, from the UAV outwards (n >= 1).
        gravity_mps2: g, acting along -z.
    """

    uav_mass_kg: float = 4.2
    uav_inertia_kgm2: float = 0.4097
    mount_x_m: float = 0.0
    mount_z_m: float = -0.06
    links: tuple[LinkParams, ...] = field(default_factory=lambda: (LinkParams(),) * 3)
    gravity_mps2: float = GRAVITY_MPS2

    def __post_init__(self) -> None:
        _positive("uav_mass_kg", self.uav_mass_kg)
        _positive("uav_inertia_kgm2", self.uav_inertia_kgm2)
        _finite("mount_x_m", self.mount_x_m)
        _finite("mount_z_m", self.mount_z_m)
        _finite("gravity_mps2", self.gravity_mps2)
        if self.gravity_mps2 < 0:
            raise ParameterError("gravity_mps2", self.gravity_mps2, ">= 0 (it acts along -z)")
        if not isinstance(self.links, tuple):
            object.__setattr__(self, "links", tuple(self.links))
        if len(self.links) < 1:
            raise ParameterError("links", len(self.links), "at least one link (n >= 1)")
        for i, link in enumerate(self.links):
            if not isinstance(link, LinkParams):
                raise ParameterError(f"links[{i}]", link, "a LinkParams")
            link.validate(f"links[{i}]")

    @classmethod
    def table1(cls, n_links: int = 3, **overrides: float) -> UamParams:
        """The paper's Table 1 UAM with ``n_links`` identical links."""
        if not isinstance(n_links, int) or n_links < 1:
            raise ParameterError("n_links", n_links, "an integer >= 1")
        return cls(links=(LinkParams(),) * n_links, **overrides)

    @property
    def n_joints(self) -> int:
        return len(self.links)

    @property
    def arm_mass_kg(self) -> float:
        return sum(link.mass_kg for link in self.links)

    @property
    def total_mass_kg(self) -> float:
        """m_T: UAV plus arm, without any payload (Eq. 27)."""
        return self.uav_mass_kg + self.arm_mass_kg
