name: s4_trolley_ideal
description: >-
  Sec. 4.2, Figs. 6-7: 2-DOF arm on the trolley model (UAV free to move along x only), line
  task, IK with the trolley generalized Jacobian (Eq. 16), validated with ideal control (z and
  phi locked, as the ADAMS rotation and vertical-translation constraint).
model:
  n_joints: 2
initial:
  q_rad: [0.3]                   # q2 solved for balance: -1.3899 rad
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
  half_duration_s: 2.5
  accel_time_s: 0.4
method:
  name: trolley
ik:
  dt_s: 1.0e-3
validation:
  mode: ideal
  dt_s: 1.0e-3
paper:
  section: "4.2"
  figures: "Figs. 6-7"
  max_ee_error_m: 8.0e-5
  max_base_dx_m: 0.03
  max_reaction_torque_Nm: 2.0
  notes: >-
    EE position error smaller than 8e-5 m at all times. UAV base translation minimal (about
    3 cm) and the base returns to its original position at the end of the trajectory. Torque
    disturbance up to 2 N m, counteracted by the ideal controller.
