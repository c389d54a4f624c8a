name: s5_gj3_line
description: >-
  Sec. 5.2, Figs. 12-13: 3-DOF (redundant) arm, line task, generalized Jacobian with external
  forces (Eq. 26, minimum-norm right pseudo-inverse Eq. 8), validated with the hover PID.
model:
  n_joints: 3
initial:
  q_rad: [0.6, -1.7333]          # q3 solved for balance: 1.0273 rad
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
  half_duration_s: 2.5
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
  figures: "Figs. 12-13"
  max_ee_error_m: 4.0e-5
  computation_time_s: 3.96
  notes: >-
    EE position error smaller than 4e-5 m at all times. As with the 2-DOF arm the base rotates
    and translates because of the manipulator's torque disturbance. IK computation time 3.96 s
    for the 5 s task.
