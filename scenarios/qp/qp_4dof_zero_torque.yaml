name: qp_4dof_zero_torque
description: >-
  Redundancy keeps zero torque inside the limits. A 4-DOF arm (Table 1 links; joint 3 limited
  to q <= 1.8 rad, joint 4 to [0.0, 2.0] rad) on the Sec. 6.2 line task. The exact extended
  generalized Jacobian (egj, min-norm for n = 4) drives joint 4 to -1.51 rad, 1.5 rad past
  its limit. The QP (torque_mode hard, preferred posture dq_0 = -2 (q - q_0) towards the
  initial posture, Eq. 7) uses the one redundant direction to stay inside every limit
  and keeps zero reaction torque on every step (status optimal on all 5001 steps; the
  validated figures are in docs/qp_results/qp_4dof_zero_torque). Compare
  qp_3dof_same_task.yaml: the same task and joint 3 limit on the 3-DOF arm, where the limit
  can only be kept by paying torque. No acceleration limit here: with ddq_max 20 rad/s^2 the
  zero-torque motion asks joint 2 to accelerate faster and some steps relax the torque row.
model:
  n_joints: 4
  links:
    - {}
    - {}
    - {q_min_rad: -2.9, q_max_rad: 1.8}
    - {q_min_rad: 0.0, q_max_rad: 2.0}
initial:
  q_rad: [0.4, -1.4, 1.2]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
  half_duration_s: 2.5
  accel_time_s: 0.4
method:
  name: qp-daqp
  options:
    torque_mode: hard
    posture_gain_per_s: 2.0
    rest_q_rad: [0.4, -1.4, 1.2, 0.88739371]
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
