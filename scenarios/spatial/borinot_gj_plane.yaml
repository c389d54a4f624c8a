name: borinot_gj_plane
description: >-
  The Borinot quadrotor with its 2-DOF arm (example-robot-data, 2.91 kg; pip install
  "uamqp[robots]"). Both arm joints turn about the world y axis, so the arm moves in the x-z
  plane: the generalized Jacobian tracks the EE in that plane (position_axes xz: 2 rows, 2
  DOF, an exact inverse, the spatial form of the paper's 2-DOF case, Sec. 5.2) along a 4 cm,
  3 cm line, while the UAV floats under its hover controller (velocity limits overridden
  with 3 rad/s, hover gains scaled to its inertia). Its arm hangs 6 cm to the side of the
  UAV CoG, so no posture balances it: the hover controller trims the start's gravity moment
  (hover_pid.trim_initial_moment), which makes the start an equilibrium.
model:
  example_robot: borinot_flying_arm_2
  joint_limits:
    flying_arm_2__j_bl_link1: {dq_max: 3.0}
    flying_arm_2__j_link1_link2: {dq_max: 3.0}
initial:
  q_rad: [0.3, -0.6]
trajectory:
  type: line
  displacement_m: [0.04, 0.03]
  half_duration_s: 2.5
  accel_time_s: 0.4
task:
  position_axes: xz
  zero_torque_axes: [pitch]
hover_pid:
  z: {kp: 30.0, kd: 12.0, ki: 6.0}
  roll: {kp: 2.0, kd: 0.15, ki: 1.0}
  pitch: {kp: 2.0, kd: 0.15, ki: 1.0}
  yaw: {kp: 1.0, kd: 0.1, ki: 0.5}
  trim_initial_moment: true
method:
  name: gj
validation:
  mode: pid
  dt_s: 1.0e-3
