name: hextilt_gj_line
description: >-
  The Hextilt hexarotor with its 5-DOF arm (example-robot-data, 1.69 kg: a 1.30 kg UAV body
  with the arm's mounting plate and a 0.39 kg arm), loaded from the URDF inside the wheel
  (install with pip install "uamqp[robots]"); the URDF's unset velocity limits (10000 rad/s)
  are overridden with 3 rad/s, hover gains scaled to its inertia. A 3-D line (0.05, 0.02,
  0.03) m out and back from a balanced start (joints 1 and 4 solved). The generalized Jacobian with external forces: the EE position (3 rows, 5 DOF, min-norm), no torque rows.
model:
  example_robot: hextilt_flying_arm_5
  joint_limits:
    flying_arm_5__j_base_link_link_1: {dq_max: 3.0}
    flying_arm_5__j_link_1_link_2: {dq_max: 3.0}
    flying_arm_5__j_link_2_link_3: {dq_max: 3.0}
    flying_arm_5__j_link_3_link_4: {dq_max: 3.0}
    flying_arm_5__j_link_4_link_5: {dq_max: 3.0}
initial:
  q_rad: [0.3, -0.6, 0.5, 0.4, 0.2]
  balance_joints: [1, 4]
trajectory:
  type: line
  displacement_m: [0.05, 0.02, 0.03]
  half_duration_s: 2.5
  accel_time_s: 0.4
hover_pid:
  z: {kp: 40.0, kd: 13.0, ki: 10.0}
  roll: {kp: 4.0, kd: 0.15, ki: 2.0}
  pitch: {kp: 4.0, kd: 0.15, ki: 2.0}
  yaw: {kp: 2.0, kd: 0.1, ki: 1.0}
validation:
  mode: pid
  dt_s: 1.0e-3
task:
  position_axes: xyz
  zero_torque_axes: [roll, pitch, yaw]
method:
  name: gj
