name: s6_egj_circle
description: >-
  Sec. 6.2, Figs. 19-20: 3-DOF arm, circle task, extended generalized Jacobian (Eqs. 29 and
  34), validated with the hover PID.
model:
  n_joints: 3
initial:
  q_rad: [-0.6, 2.6]
  solve_last_for_balance: true
trajectory:
  type: circle
  diameter_m: 0.10
  duration_s: 5.0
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
  figures: "Figs. 19-20"
  max_ee_error_m: 12.0e-5
  max_base_dx_m: 0.001
  max_base_dz_m: 0.0095
  computation_time_s: 3.88
  notes: >-
    EE position error smaller than 12e-5 m. The base translation is mainly vertical: it reaches
    9.5 mm in z and stays smaller than 1 mm in x. Torque disturbance and UAV rotation of the
    same order of magnitude as for the line task (Figs. 17-18). IK computation time 3.88 s for
    the 5 s task.
