name: hextilt_rotor_strike
description: >-
  The Hextilt hexarotor with its 5-DOF arm (example-robot-data, pip install "uamqp[robots]")
  checked against its own collision geometry: the body mesh's convex hull and the six rotor
  disks of EXAMPLE_ROTORS, each arm link a capsule fitted to its mesh hull (arm_shapes:
  capsule; link_2 / link_4 and link_3 / link_5 overlap at the start and are excluded). From
  [-0.273, 1.0, 0.8, -0.094, 0.206] rad the EE is driven up a line (0.04, 0, 0.16) m, out in
  2 s and back, into the space under the body and the rotors. QP (qp-daqp, EE position as
  the equality, reaction torque bounded at 0.02 N m, ddq_max 100 rad/s^2, EE feedback 20/s).
  Without the collision section link_2 enters the body hull (validated min distance -0.105 m
  at t = 2.95 s, below 0 from t = 1.10 to 3.76 s) and the plan ends 122 mm off the path (the
  joint limits). With the dampers (d_i 0.03 m, d_s 0.005 m, xi 0.5 m/s) the plan and the
  validated run keep 0.0049995 m (link_5 / the body hull at t = 1.44 s), tracking relaxes on
  1874 steps, 1972 steps between t = 1.0 and 2.97 s name the pair (link_5 / body on 1862 of
  them, link_2 / link_5 on 292), no step fails, and the EE error peaks at 72 mm and is 0.39
  mm at the end. The same section with the links as hulls (arm_shapes: hull) fails at t =
  1.216 s (infeasible step, link_5 6.4 mm under the body hull): docs/qp.md.
model:
  example_robot: hextilt_flying_arm_5
  joint_limits:
    flying_arm_5__j_base_link_link_1: {dq_max: 3.0}
    flying_arm_5__j_link_1_link_2: {dq_max: 3.0}
    flying_arm_5__j_link_2_link_3: {dq_max: 3.0}
    flying_arm_5__j_link_3_link_4: {dq_max: 3.0}
    flying_arm_5__j_link_4_link_5: {dq_max: 3.0}
initial:
  q_rad: [-0.273, 1.0, 0.8, -0.094, 0.206]
trajectory:
  type: line
  displacement_m: [0.04, 0.0, 0.16]
  half_duration_s: 2.0
  accel_time_s: 0.4
hover_pid:
  z: {kp: 40.0, kd: 13.0, ki: 10.0}
  roll: {kp: 4.0, kd: 0.15, ki: 2.0}
  pitch: {kp: 4.0, kd: 0.15, ki: 2.0}
  yaw: {kp: 2.0, kd: 0.1, ki: 1.0}
  trim_initial_moment: true
ik:
  ee_feedback_gain_per_s: 20.0
task:
  position_axes: xyz
  zero_torque_axes: [roll, pitch, yaw]
method:
  name: qp-daqp
  options:
    torque_mode: bounded
    tau_max_Nm: 0.02
    ddq_max_rad_s2: 100.0
validation:
  mode: pid
  dt_s: 1.0e-3
collision:
  arm_shapes: capsule
  influence_m: 0.03
  safety_m: 0.005
  approach_speed_m_s: 0.5
