name: qp_4dof_zero_torque
description: >-
  A 4-DOF arm (Table 1 links; joint 2 limited to [-2.0, 0.5] rad, joint 4 to +-2.0 rad) on
  the Sec. 6.2 line task. The exact extended generalized Jacobian (egj, min-norm for n = 4)
  drives joint 2 to 0.81 rad, past its limit. The QP (torque_mode hard,
  ddq_max 20 rad/s^2) keeps every limit and holds zero torque (status optimal) on about 90 %
  of the steps; it relaxes the torque row only while joint 2 brakes at its limit (measured
  on the IK model: 4478 optimal, 523 torque_relaxed steps, peak torque-row 0.24 N m).
model:
  n_joints: 4
  links:
    - {}
    - {q_min_rad: -2.0, q_max_rad: 0.5}
    - {}
    - {q_min_rad: -2.0, q_max_rad: 2.0}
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
    ddq_max_rad_s2: 20.0
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-4
