name: qp_egj_limits_3dof
description: >-
  Workspace-aware QP on the Sec. 6.2 line task (3-DOF arm, Figs. 17-18) with a realistic
  wrist limit: joint 3 in +-2.0 rad (115 deg) instead of Table 1's +-2.9 rad. The exact
  extended generalized Jacobian (egj, Eqs. 29 and 34) drives joint 3 to 2.25 rad, past its
  limit. The QP (torque_mode hard) tracks the line with zero reaction torque while it can;
  once joint 3 nears its limit (minus a 0.05 rad margin) the torque row, an exact-penalty
  equality, gives continuously (status torque_relaxed; ddq_max 20 rad/s^2 with the viable
  braking bound) and every limit is kept, so the reaction torque is as small as the limits
  allow on each step, with no switching between fallback levels.
model:
  n_joints: 3
  links:
    - {}
    - {}
    - {q_min_rad: -2.0, q_max_rad: 2.0}
initial:
  q_rad: [0.6, -1.7333]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
  half_duration_s: 2.5
  accel_time_s: 0.4
method:
  name: qp-proxqp
  options:
    torque_mode: hard
    ddq_max_rad_s2: 20.0
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
