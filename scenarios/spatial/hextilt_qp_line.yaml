name: hextilt_qp_line
description: >-
  The Hextilt hexarotor with its 5-DOF arm (example-robot-data, 1.69 kg; pip install
  "uamqp[robots]") on a 3-D line (0.05, 0.02, 0.03) m out and back, with the URDF's position
  limits (+-1.67 rad), 3 rad/s and 20 rad/s^2. Three position rows and three torque rows for
  five DOF: hard zero torque cannot hold, the exact EGJ has no answer (insufficient_dof). The
  QP keeps the EE position as the equality and bounds the reaction torque per axis (0.02 N m,
  exact-penalty rows: where the bound cannot hold the step is torque_relaxed and pays the
  least torque over it), every limit kept. Started from a posture no joint values balance
  (the arm's CoG sits 7 mm to the side), trimmed by the hover controller.
model:
  example_robot: hextilt_flying_arm_5
  joint_limits:
    flying_arm_5__j_base_link_link_1: {dq_max: 3.0}
    flying_arm_5__j_link_1_link_2: {dq_max: 3.0}
    flying_arm_5__j_link_2_link_3: {dq_max: 3.0}
    flying_arm_5__j_link_3_link_4: {dq_max: 3.0}
    flying_arm_5__j_link_4_link_5: {dq_max: 3.0}
initial:
  q_rad: [0.2, -0.8, 0.6, 0.3, 0.0]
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
  trim_initial_moment: true
task:
  position_axes: xyz
  zero_torque_axes: [roll, pitch, yaw]
method:
  name: qp-daqp
  options:
    torque_mode: bounded
    tau_max_Nm: 0.02
    ddq_max_rad_s2: 20.0
validation:
  mode: pid
  dt_s: 1.0e-3
