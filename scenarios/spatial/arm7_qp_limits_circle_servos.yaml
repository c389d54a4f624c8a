name: arm7_qp_limits_circle_servos
description: >-
  arm7_qp_limits_circle (the QP's plan is the same) validated with realistic actuators
  instead of ideal ones: every joint follows the plan through a 20 Hz servo (PD on the
  commanded rate, gravity compensated, torque saturated at 0.7 N m per joint) and the hover
  controller's thrust and torques pass through a hexarotor's allocation (6 rotors on a
  0.3 m arm, 0..15 N each). `python scripts/compare_actuators.py` validates both and writes
  the side-by-side table into docs/actuators.md. Measured: the plan asks up to 0.76 N m of
  a joint (ideal validation: 1.09 times the servos' 0.7 N m), so here the servos saturate
  for 1.2 s in all (actuator_saturation_s; the rotors never do) and the EE leaves the
  circle by up to 73 mm (ideal: 0.36 mm); the servos' lag smooths the reaction torque's
  rate (94 N m/s instead of 400) but its peak grows (0.77 N m instead of 0.36). The QP's
  plan is only as good as the actuators that follow it. Planned with joint_effort_limits at
  the servos' 0.7 N m (the script's third column) the EE error falls to 29 mm, but the
  servos still saturate for 0.65 s and the zero-torque rows give way (reaction torque up to
  7.3 N m): docs/actuators.md says why.
model:
  base: free_flyer
  uav_mass_kg: 4.5
  uav_inertia_matrix_kgm2: [0.09, 0.09, 0.16]
  mount: {xyz_m: [0.0, 0.0, -0.08]}
  arm:
    - {axis: [0, 0, 1], mass_kg: 0.35, com_xyz_m: [0, 0, -0.03], inertia_kgm2: [4.0e-4, 4.0e-4, 2.0e-4]}
    - {axis: [0, 1, 0], offset_xyz_m: [0, 0, -0.06], mass_kg: 0.30, com_xyz_m: [0, 0, -0.06], inertia_kgm2: [4.0e-4, 4.0e-4, 1.0e-4]}
    - {axis: [0, 0, 1], offset_xyz_m: [0, 0, -0.12], mass_kg: 0.25, com_xyz_m: [0, 0, -0.05], inertia_kgm2: [2.5e-4, 2.5e-4, 8.0e-5]}
    - {axis: [0, 1, 0], offset_xyz_m: [0, 0, -0.10], mass_kg: 0.25, com_xyz_m: [0, 0, -0.06], inertia_kgm2: [3.0e-4, 3.0e-4, 8.0e-5], q_min: -1.75, q_max: 1.75, dq_max: 1.5}
    - {axis: [0, 0, 1], offset_xyz_m: [0, 0, -0.12], mass_kg: 0.15, com_xyz_m: [0, 0, -0.04], inertia_kgm2: [1.0e-4, 1.0e-4, 4.0e-5]}
    - {axis: [0, 1, 0], offset_xyz_m: [0, 0, -0.08], mass_kg: 0.12, com_xyz_m: [0, 0, -0.03], inertia_kgm2: [5.0e-5, 5.0e-5, 2.0e-5], q_min: -1.5, q_max: 1.5, dq_max: 1.5}
    - {axis: [1, 0, 0], offset_xyz_m: [0, 0, -0.06], mass_kg: 0.08, com_xyz_m: [0, 0, -0.03], inertia_kgm2: [3.0e-5, 3.0e-5, 1.0e-5]}
  ee_xyz_m: [0.0, 0.0, -0.06]
initial:
  q_rad: [0.2, 0.6, 0.3, -1.4, 0.2, 1.0, 0.1]
  balance_joints: [2, 3]
trajectory:
  type: circle
  diameter_m: 0.10
  duration_s: 5.0
  accel_time_s: 0.4
  normal: [0.3, -1.0, 0.4]
  direction: [-1.0, -0.2, 0.0]
task:
  position_axes: xyz
  zero_torque_axes: [roll, pitch, yaw]
method:
  name: qp-daqp
  options:
    torque_mode: hard
    ddq_max_rad_s2: 20.0
validation:
  mode: pid
  dt_s: 1.0e-3
  actuators:
    servo: {bandwidth_hz: 20.0, damping_ratio: 1.0, effort_Nm: [0.7, 0.7, 0.7, 0.7, 0.7, 0.7, 0.7]}
    rotors:
      thrust_max_N: 15.0
      drag_coefficient_m: 0.016
      layout: {count: 6, arm_length_m: 0.3, first_angle_rad: 0.0}
