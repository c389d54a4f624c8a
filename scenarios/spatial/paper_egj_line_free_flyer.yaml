name: paper_egj_line_free_flyer
description: >-
  The paper's 3-DOF robot (Table 1) on a free-flying base (6 base DOF, quaternion attitude)
  running the Sec. 6.2 EGJ line (Figs. 17-18): EE position rows x and z, zero reaction torque
  about the body pitch axis (2 + 1 rows, 3 DOF). The spatial core must reproduce the planar
  run of scenarios/paper/s6_egj_line.yaml: same joint angles and base motion, with y, roll and
  yaw staying 0 (tests/test_spatial_scenarios.py).
model:
  base: free_flyer
  n_joints: 3
initial:
  q_rad: [0.6, -1.7333]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
  half_duration_s: 2.5
  accel_time_s: 0.4
task:
  position_axes: xz
  zero_torque_axes: [pitch]
method:
  name: egj
validation:
  mode: pid
  dt_s: 1.0e-3
