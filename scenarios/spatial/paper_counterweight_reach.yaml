name: paper_counterweight_reach
description: >-
  Sec. 8's counterweight: the paper's 3-DOF robot (free flyer) with a 1 kg mass on a
  prismatic rail along the UAV's body x axis through its CoG (+-0.3 m, 1 m/s; the last arm
  coordinate), reaching 0.20 m forward and back with EGJ (x, z and the pitch torque row: 3
  rows, 4 DOF, min-norm). The counterweight slides back as the arm reaches out, so the arm
  CoG never has to stay under the UAV: the reach the plain 3-DOF EGJ cannot make
  (paper_no_counterweight_reach) completes with a well-conditioned matrix and rates within
  the limits.
model:
  base: free_flyer
  n_joints: 3
  counterweight: {mass_kg: 1.0, axis: [1.0, 0.0, 0.0], q_min: -0.3, q_max: 0.3, dq_max: 1.0}
initial:
  q_rad: [0.6, -1.7333]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.20, 0.0]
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
