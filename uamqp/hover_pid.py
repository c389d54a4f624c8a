"""The UAV's hover controller (paper Eq. 2, Table 2 gains), with gravity feed-forward.

    U1 = m_T g - kPz (z - z_ref) - kDz z' - kIz int(z - z_ref) dt      # Eq. 2 + feed-forward
    U2 = -kPphi phi - kDphi phi' - kIphi int(phi) dt                    # Eq. 2

The paper prints Eq. 2 without the feed-forward m_T g; without it the start is not an
equilibrium (the integrator would have to wind up first). m_T is the UAM mass without the
payload, so after a grasp the integral term picks the payload up (docs/conventions.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uamqp.errors import ParameterError


@dataclass(frozen=True)
class PidGains:
    """Proportional, derivative and integral gains of one axis (SI units of that axis)."""

    kp: float
    kd: float
    ki: float

    def validate(self, prefix: str) -> None:
        for name in ("kp", "kd", "ki"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ParameterError(f"{prefix}.{name}", value, "a finite number >= 0")


@dataclass(frozen=True)
class HoverPidParams:
    """Hover-PID gains (Table 2): z 37/18/8 (N/m, N s/m, N/(m s)), phi 40/3/35 (N m/rad ...)."""

    z: PidGains = field(default_factory=lambda: PidGains(kp=37.0, kd=18.0, ki=8.0))
    phi: PidGains = field(default_factory=lambda: PidGains(kp=40.0, kd=3.0, ki=35.0))
    gravity_feedforward: bool = True

    def __post_init__(self) -> None:
        self.z.validate("hover_pid.z")
        self.phi.validate("hover_pid.phi")

    @classmethod
    def off(cls) -> HoverPidParams:
        """No controller: U1 = U2 = 0 (a free-floating UAV)."""
        zero = PidGains(kp=0.0, kd=0.0, ki=0.0)
        return cls(z=zero, phi=zero, gravity_feedforward=False)


class HoverPid:
    """Evaluates Eq. 2 for one UAM. Integrator states are owned by the caller (they are part
    of the integrated state of the simulator or of an IK's internal model):

        d/dt int_z = z - z_ref,      d/dt int_phi = phi.
    """

    def __init__(self, params: HoverPidParams, total_mass_kg: float, gravity_mps2: float,
                 z_ref_m: float = 0.0) -> None:
        self.params = params
        self.z_ref_m = float(z_ref_m)
        self.feedforward_N = total_mass_kg * gravity_mps2 if params.gravity_feedforward else 0.0
        self._kz = (params.z.kp, params.z.kd, params.z.ki)
        self._kphi = (params.phi.kp, params.phi.kd, params.phi.ki)

    def thrust(self, z: float, dz: float, int_z: float) -> float:
        """U1 in N (Eq. 2 with feed-forward), along the body axis (-sin phi, cos phi)."""
        kp, kd, ki = self._kz
        return self.feedforward_N - kp * (z - self.z_ref_m) - kd * dz - ki * int_z

    def torque(self, phi: float, dphi: float, int_phi: float) -> float:
        """U2 in N m (Eq. 2), phi sense."""
        kp, kd, ki = self._kphi
        return -kp * phi - kd * dphi - ki * int_phi

    def integrator_rates(self, z: float, phi: float) -> tuple[float, float]:
        """(d/dt int_z, d/dt int_phi)."""
        return z - self.z_ref_m, phi
