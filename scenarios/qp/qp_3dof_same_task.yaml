name: qp_3dof_same_task
description: >-
  Companion of qp_4dof_zero_torque.yaml: the same Sec. 6.2 line task and the same joint 3
  limit (q <= 1.8 rad) on the 3-DOF arm (Table 1 links, joints 1-2 start as there, joint 3
  solved for balance). The exact egj drives joint 3 to 1.98 rad, 0.18 rad past its limit.
  With no redundancy left, the QP (torque_mode hard as an exact-penalty row, ddq_max
  20 rad/s^2 with the viable braking bound) keeps every limit only by relaxing the torque
  row on most steps (torque_relaxed; peak torque and UAV drift in
  docs/qp_results/qp_3dof_same_task), where the 4-DOF arm keeps zero torque.
model:
  n_joints: 3
  links:
    - {}
    - {}
    - {q_min_rad: -2.9, q_max_rad: 1.8}
initial:
  q_rad: [0.4, -1.4]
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
  dt_s: 1.0e-3
