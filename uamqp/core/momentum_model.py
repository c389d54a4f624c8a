"""The IK's internal momentum model in 3-D (Eqs. 27-28, 31, 33 generalised; world, z up).

    dL/dt     = U1 R_B e_z - m_T g e_z + F_load                                        (Eq. 27)
    dK_B/dt   = R_B tau_B + (r_G - r_B) x (-m_T g e_z) + (r_E - r_B) x F_load - v_B x L (Eq. 28)
    dK_arm/dt = tau_arm,B - v_B x L_arm,
                tau_arm,B = (r_Garm - r_B) x (-m_arm g e_z) + (r_E - r_B) x F_load       (Eq. 31)
    d/dt (int (z - z_0), int e_R) = (z_B - z_0, e_R)

U1 and the body torque tau_B come from :class:`~uamqp.hover_pid.SpatialHover` on the
model's own B height and vertical speed, attitude error e_R = log3(R_0^T R_B) and body
angular velocity. Gravity is -m_T g e_z (the paper prints +, docs/methods.md); the pole B
moves, hence -v_B x L (Eq. 28 as corrected). m_T is the model's mass without payload; after
the grasp the load is the external force F_load (Eqs. 35-36) at the desired EE acceleration.
On the planar base this is the planar planner's model exactly (K_phi = -K_y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uamqp import kernel
from uamqp.hover_pid import HoverPidParams, SpatialHover
from uamqp.payload import Payload
from uamqp.robot.model import RobotModel
from uamqp.robot.state import RobotState

# layout of the rate buffer of MomentumModel.rates_into: X' of the planner's model state
# X = (h, integ, K_target) is [dh, dinteg, k_arm_rate]; K_target+ = k_arm + k_arm_rate dt.
DH, DINTEG, K_RATE, K_ARM, TAU, F_LOAD, THRUST = (slice(0, 6), slice(6, 10), slice(10, 13),
                                             slice(13, 16), slice(16, 19), slice(19, 22), 22)
RATE_SIZE = 23


@dataclass
class ModelRates:
    """Rates of the IK's internal state at one (q, v, h, t).

    Attributes:
        dh (6,): [dL/dt (N); dK_B/dt (N m)], world.
        dinteg (4,): rates of (int (z - z_0) (m s), int e_R (rad s)).
        k_arm (3,): the arm's angular momentum about B now, kg m^2/s, world (Eq. 32).
        k_arm_rate (3,): its rate under zero reaction torque, N m (Eq. 31).
        U1, tau_body, F_load: the thrust, N; the torque (3,), N m, body frame; the load
            force (3,), N, world.
    """

    dh: np.ndarray
    dinteg: np.ndarray
    k_arm: np.ndarray
    k_arm_rate: np.ndarray
    U1: float
    tau_body: np.ndarray
    F_load: np.ndarray

    @classmethod
    def of(cls, buf: np.ndarray) -> ModelRates:
        """Views of a :meth:`MomentumModel.rates_into` buffer (RATE_SIZE,)."""
        return cls(dh=buf[DH], dinteg=buf[DINTEG], k_arm=buf[K_ARM], k_arm_rate=buf[K_RATE],
                   U1=float(buf[THRUST]), tau_body=buf[TAU], F_load=buf[F_LOAD])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (np.cross costs ~12 us per call at this size, this ~1.5 us)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


class MomentumModel:
    """External forces and momentum rates of the IK's own model (module docstring).

    Args:
        robot: the model without payload (m_T its mass).
        hover: hover-controller gains; z_ref_m: z_0, m; R_ref: R_0 (3, 3) of the UAV.
        payload: the load to pick (its force acts from the grasp on), or None.
    """

    def __init__(self, robot: RobotModel, hover: HoverPidParams, payload: Payload | None,
                 z_ref_m: float, R_ref: np.ndarray) -> None:
        self.robot = robot
        self.m_T = robot.total_mass_kg
        self.g = robot.gravity_mps2
        self.hover = SpatialHover(hover, self.m_T, self.g, z_ref_m=z_ref_m, R_ref=R_ref)
        self.payload = payload
        self._compiled, self._compiled_for = None, None  # the kernel of one state's rates

    def compiled_rates(self, state: RobotState):
        """The compiled rates of ``state`` (``kernel.COMPILED.Rates``) without a payload, or
        None (numpy reference, or a load whose force the kernel's whole step does not take):
        for the planner's compiled whole step."""
        if state.kernel_state is None or self.payload is not None:
            return None
        return self._kernel_for(state)

    def _kernel_for(self, state: RobotState):
        """The compiled rates of ``state`` (:mod:`uamqp.kernel`), built once per state."""
        if self._compiled_for is not state.kernel_state:
            hv, z = self.hover, self.hover.params.z
            self._compiled = kernel.COMPILED.Rates(
                state.kernel_state, self.m_T, self.g, hv.z_ref_m, hv.R_ref, hv.feedforward_N,
                z.kp, z.kd, z.ki, hv.kp, hv.kd, hv.ki, hv.trim)
            self._compiled_for = state.kernel_state
        return self._compiled

    def load_force(self, state: RobotState, t: float, a_des: np.ndarray) -> np.ndarray:
        """F_load (3,) on the EE, N, world: Eqs. 35-36 at the desired EE acceleration."""
        if self.payload is None or not self.payload.attached(t):
            return np.zeros(3)
        return self.payload.ee_force_3d(t, a_des, float(state.ee[2]))  # Eqs. 35-36

    def rates(self, state: RobotState, v: np.ndarray, h: np.ndarray, integ: np.ndarray,
              t: float, a_des: np.ndarray) -> ModelRates:
        """Rates at the state's q with velocity ``v`` (nv,), momentum ``h`` (6,), hover
        integrators ``integ`` (4,), time ``t`` (s) and desired EE acceleration (3,) m/s^2."""
        buf = np.empty(RATE_SIZE)
        self.rates_into(state, v, h, integ, t, a_des, buf)
        return ModelRates.of(buf)

    def rates_into(self, state: RobotState, v: np.ndarray, h: np.ndarray, integ: np.ndarray,
                   t: float, a_des: np.ndarray, out: np.ndarray) -> None:
        """:meth:`rates` written into ``out`` (RATE_SIZE,), laid out as DH, DINTEG, K_RATE,
        K_ARM, TAU, F_LOAD, THRUST (the first 13 entries are the rate of the planner's model
        state; no allocation but the hover PID's 3-vectors). 3-vector products are written
        on Python floats (numpy's per-call overhead dominates at this size). With the
        compiled kernel (``state.kernel_state``) the same equations run compiled."""
        if state.kernel_state is not None:
            F = None if self.payload is None else self.load_force(state, t, a_des)
            self._kernel_for(state).rates(v, h, integ, F, state.R_B, state.r_B, state.ee, out)
            return
        self.rates_reference(state, v, h, integ, t, a_des, out)

    def rates_reference(self, state: RobotState, v: np.ndarray, h: np.ndarray,
                        integ: np.ndarray, t: float, a_des: np.ndarray, out: np.ndarray
                        ) -> None:
        """:meth:`rates_into` by the numpy reference."""
        R_B = state.R_B
        vx, vy, vz, wx, wy, wz = np.dot(state.J_B, v).tolist()  # (v_B, omega) at B, world
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_B.tolist()
        hv = self.hover
        z_B = float(state.r_B[2])
        U1 = hv.thrust(z_B, vz, float(integ[0]))
        e_R = hv.attitude_error(R_B)
        w_body = np.array((r00 * wx + r10 * wy + r20 * wz, r01 * wx + r11 * wy + r21 * wz,
                           r02 * wx + r12 * wy + r22 * wz))  # R_B^T omega
        tau = hv.torque(e_R, w_body, integ[1:4])
        out[TAU] = tau
        f0 = f1 = f2 = m0 = m1 = m2 = 0.0
        if self.payload is not None:
            f0, f1, f2 = self.load_force(state, t, a_des).tolist()
        out[F_LOAD] = f0, f1, f2
        if f0 or f1 or f2:  # (r_E - r_B) x F_load
            r0, r1, r2 = (state.ee - state.r_B).tolist()
            m0, m1, m2 = r1 * f2 - r2 * f1, r2 * f0 - r0 * f2, r0 * f1 - r1 * f0
        l0, l1, l2 = h[0], h[1], h[2]
        s0, s1, s2 = tau.tolist()
        t0, t1, t2 = (r00 * s0 + r01 * s1 + r02 * s2, r10 * s0 + r11 * s1 + r12 * s2,
                      r20 * s0 + r21 * s1 + r22 * s2)  # R_B tau
        g0, g1, g2 = state.com_gravity_moment.tolist()
        out[DH] = (U1 * r02 + f0, U1 * r12 + f1, U1 * r22 - self.m_T * self.g + f2,  # Eq. 27
                   t0 + g0 + m0 - (vy * l2 - vz * l1), t1 + g1 + m1 - (vz * l0 - vx * l2),
                   t2 + g2 + m2 - (vx * l1 - vy * l0))  # Eq. 28 (moving pole B)
        out[6] = z_B - hv.z_ref_m
        out[7:10] = e_R
        arm = np.dot(state.H_arm, v)
        out[K_ARM] = arm[3:]
        a0, a1, a2 = arm[:3].tolist()
        g0, g1, g2 = state.arm_gravity_moment.tolist()
        out[K_RATE] = (g0 + m0 - (vy * a2 - vz * a1), g1 + m1 - (vz * a0 - vx * a2),
                       g2 + m2 - (vx * a1 - vy * a0))  # Eq. 31
        out[THRUST] = U1


def arm_momentum_rate(state: RobotState, v: np.ndarray, f_ee: np.ndarray | None = None
                      ) -> np.ndarray:
    """dK_arm/dt (3,) under zero reaction torque, N m, world (Eq. 31): the arm's weight
    moment about B plus the moment of an external EE force ``f_ee`` (3,) N, minus v_B x L_arm.
    """
    v_B = state.J_B[:3] @ v
    rate = state.arm_gravity_moment - cross(v_B, state.H_arm[:3] @ v)  # Eq. 31
    if f_ee is not None:
        rate = rate + cross(state.ee - state.r_B, f_ee)
    return rate
