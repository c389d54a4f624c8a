name: paper_no_counterweight_reach
description: >-
  The reach of paper_counterweight_reach without the counterweight: the paper's 3-DOF robot
  (free flyer) reaching 0.20 m forward and back with EGJ (x, z and the pitch torque row: 3
  rows, 3 DOF). Zero reaction torque keeps the arm CoG near the vertical through the UAV CoG,
  which this reach cannot allow: the matrix approaches singularity and the exact answer
  demands joint rates over the 4 rad/s limit (status rate_limit_exceeded), then past 10x it
  to flip the arm: the run stops with status diverged, naming the joint; see the comparison
  in docs/spatial.md.
model:
  base: free_flyer
  n_joints: 3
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
