name: s5_gj3_circle
description: >-
  Sec. 5.2, Figs. 14-15: 3-DOF (redundant) arm, circle task, generalized Jacobian with external
  forces (Eq. 26), validated with the hover PID.
model:
  n_joints: 3
initial:
  q_rad: [-0.6, 2.6]             # q3 solved for balance: -1.9045 rad
  solve_last_for_balance: true
trajectory:
  type: circle
  diameter_m: 0.10
  duration_s: 5.0
  accel_time_s: 0.4
method:
  name: gj
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
paper:
  section: "5.2"
  figures: "Figs. 14-15"
  max_ee_error_m: 12.0e-5
  max_base_dx_m: 0.09
  max_base_dz_m: 0.01
  computation_time_s: 3.89
  notes: >-
    At the start the UAV translates horizontally following the EE, up to about 9 cm from its
    initial position, and tends to return to it in the last part of the task. Visible vertical
    translation bigger than 1 cm (max_base_dz_m is a lower bound here). EE position error
    always smaller than 12e-5 m. IK computation time 3.89 s for the 5 s task.
