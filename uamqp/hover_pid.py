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
    roll: PidGains | None = None
    pitch: PidGains | None = None
    yaw: PidGains | None = None
    torque_trim_Nm: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        self.z.validate("hover_pid.z")
        self.phi.validate("hover_pid.phi")
        for axis in ("roll", "pitch", "yaw"):
            g = getattr(self, axis)
            if g is not None:
                g.validate(f"hover_pid.{axis}")
        trim = self.torque_trim_Nm
        if len(trim) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x)
                                     for x in trim):
            raise ParameterError("hover_pid.torque_trim_Nm", trim, "three finite numbers, N m")

    def attitude_gains(self) -> tuple[PidGains, PidGains, PidGains]:
        """(roll, pitch, yaw) gains of the 3-D controller; each defaults to ``phi``."""
        return (self.roll or self.phi, self.pitch or self.phi, self.yaw or self.phi)

    @classmethod
    def off(cls) -> HoverPidParams:
        """No controller: U1 = U2 = 0 (a free-floating UAV)."""
        zero = PidGains(kp=0.0, kd=0.0, ki=0.0)
        return cls(z=zero, phi=zero, gravity_feedforward=False)


class SpatialHover:
    """The hover controller in 3-D (docs/spatial.md); with a planar base it is Eq. 2 exactly.

        U1    = m_T g - kPz (z - z_0) - kDz z' - kIz int (z - z_0) dt      (no tilt compensation)
        tau_B = tau_trim - K_P e_R - K_D w_B - K_I int e_R dt,  e_R = log3(R_0^T R)  (body)

    z, z' are the UAV CoG's height and vertical speed; w_B the body-frame angular velocity;
    gains per body axis (roll, pitch, yaw). In the planar case R = R_y(-phi), so
    e_R = (0, -phi, 0) and the phi-sense torque -tau_y equals Eq. 2's U2. The integrator
    states (int (z - z_0), int e_R) are owned by the caller: d/dt = (z - z_0, e_R).
    ``tau_trim`` (``params.torque_trim_Nm``, body frame, default 0) is a constant feed-forward
    that can cancel the start's static gravity moment, the torque counterpart of m_T g.
    """

    def __init__(self, params: HoverPidParams, total_mass_kg: float, gravity_mps2: float,
                 z_ref_m: float = 0.0, R_ref=None) -> None:
        import numpy as np

        self.params = params
        self.z_ref_m = float(z_ref_m)
        self.R_ref = np.eye(3) if R_ref is None else np.array(R_ref, dtype=float)
        self.feedforward_N = total_mass_kg * gravity_mps2 if params.gravity_feedforward else 0.0
        self._kz = (params.z.kp, params.z.kd, params.z.ki)
        att = params.attitude_gains()
        self.kp = np.array([g.kp for g in att], dtype=float)
        self.kd = np.array([g.kd for g in att], dtype=float)
        self.ki = np.array([g.ki for g in att], dtype=float)
        self.trim = np.array(params.torque_trim_Nm, dtype=float)

    def thrust(self, z: float, dz: float, int_z: float) -> float:
        """U1 in N, along the body z axis."""
        kp, kd, ki = self._kz
        return self.feedforward_N - kp * (z - self.z_ref_m) - kd * dz - ki * int_z

    def attitude_error(self, R):
        """e_R = log3(R_0^T R), rad, body frame."""
        import pinocchio as pin

        return pin.log3(self.R_ref.T @ R)

    def torque(self, e_R, w_body, int_e_R):
        """(U2, U3, U4) body torque about the body x, y, z axes, N m."""
        return self.trim - self.kp * e_R - self.kd * w_body - self.ki * int_e_R
