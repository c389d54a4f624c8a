name: s6_egj_line
description: >-
  Sec. 6.2, Figs. 17-18: 3-DOF arm, line task, extended generalized Jacobian (Eqs. 29 and 34:
  EE tracking plus zero reaction torque on the UAV), validated with the hover PID.
model:
  n_joints: 3
initial:
  q_rad: [0.6, -1.7333]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
  half_duration_s: 2.5
  accel_time_s: 0.4
method:
  name: egj
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
paper:
  section: "6.2"
  figures: "Figs. 17-18"
  max_ee_error_m: 8.0e-5
  max_base_phi_rad: 5.0e-6
  computation_time_s: 3.89
  notes: >-
    EE position error below 8e-5 m and UAV rotation smaller than 5e-6 rad. The torque
    disturbance is four orders of magnitude below that of the generalized Jacobian with
    external forces (Sec. 5.2). The arm moves so as to minimise the horizontal distance between
    the UAV and arm CoGs, which reduces the workspace. Vertical UAV translation not visibly
    affected. IK computation time 3.89 s for the 5 s task.
