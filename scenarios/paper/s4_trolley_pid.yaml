name: s4_trolley_pid
description: >-
  Sec. 4.3, Fig. 8: the trolley-model IK of Sec. 4.2 (2-DOF arm, line task) validated with the
  Eq. 2 hover PID instead of ideal control; the ideal-control assumption makes tracking fail.
model:
  n_joints: 2
initial:
  q_rad: [0.3]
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
  mode: pid
  dt_s: 1.0e-3
paper:
  section: "4.3"
  figures: "Fig. 8"
  max_ee_error_m: 1.3
  max_base_dx_m: 1.3
  notes: >-
    Tracking fails: EE position error of 1.3 m, equal to the UAV base translation. The UAV
    rotates under the torque disturbance; after the task the PID needs several seconds to
    counteract it and a horizontal base translation of 1.3 m remains, which the PID cannot
    correct.
