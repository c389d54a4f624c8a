name: arm7_rotor_strike
description: >-
  The 7-DOF arm of arm7_egj_line (link capsules r 0.015 m) under a hexarotor (body cylinder
  r 0.12 m, length 0.08 m; six rotor disks r 0.12 m, 0.01 m thick, hubs at 0.30 m, z 0.03 m),
  started trimmed with its EE 0.18 m below rotor 1's disk, asked to rise 0.21 m straight up
  into the disk and come back down the same way. QP (qp-daqp, EE position as the equality,
  zero torque as exact-penalty rows, ddq_max 100 rad/s^2, EE feedback 20/s). Without the
  collision section link_7 strikes rotor_1 (validated min distance -0.0190 m at t = 2.43 s,
  below 0 from t = 2.09 to 2.85 s, no other pair below 0; EE error <= 0.53 mm). With the
  dampers (d_i 0.05 m, d_s 0.01 m) the validated min distance is 0.01001 m (plan 0.01001 m),
  link_7 / rotor_1 at t = 2.78 s: tracking relaxes on 1025 steps (t = 1.91-2.93 s), each
  naming collision link_7 / rotor_1 and no other pair (the nearest self pair, link_5 /
  link_7, starts at 0.030 m and never binds), the EE error peaks at 28 mm and is back to
  0.53 mm at the end (the run tracks again after the obstacle).
model:
  base: free_flyer
  uav_mass_kg: 4.5
  uav_inertia_matrix_kgm2: [0.09, 0.09, 0.16]
  mount: {xyz_m: [0.0, 0.0, -0.08]}
  arm:
    - {axis: [0, 0, 1], mass_kg: 0.35, com_xyz_m: [0, 0, -0.03], inertia_kgm2: [4.0e-4, 4.0e-4, 2.0e-4]}
    - {axis: [0, 1, 0], offset_xyz_m: [0, 0, -0.06], mass_kg: 0.30, com_xyz_m: [0, 0, -0.06], inertia_kgm2: [4.0e-4, 4.0e-4, 1.0e-4]}
    - {axis: [0, 0, 1], offset_xyz_m: [0, 0, -0.12], mass_kg: 0.25, com_xyz_m: [0, 0, -0.05], inertia_kgm2: [2.5e-4, 2.5e-4, 8.0e-5]}
    - {axis: [0, 1, 0], offset_xyz_m: [0, 0, -0.10], mass_kg: 0.25, com_xyz_m: [0, 0, -0.06], inertia_kgm2: [3.0e-4, 3.0e-4, 8.0e-5]}
    - {axis: [0, 0, 1], offset_xyz_m: [0, 0, -0.12], mass_kg: 0.15, com_xyz_m: [0, 0, -0.04], inertia_kgm2: [1.0e-4, 1.0e-4, 4.0e-5]}
    - {axis: [0, 1, 0], offset_xyz_m: [0, 0, -0.08], mass_kg: 0.12, com_xyz_m: [0, 0, -0.03], inertia_kgm2: [5.0e-5, 5.0e-5, 2.0e-5]}
    - {axis: [1, 0, 0], offset_xyz_m: [0, 0, -0.06], mass_kg: 0.08, com_xyz_m: [0, 0, -0.03], inertia_kgm2: [3.0e-5, 3.0e-5, 1.0e-5]}
  ee_xyz_m: [0.0, 0.0, -0.06]
initial:
  q_rad: [0.0059, -0.3066, -0.0026, -1.9259, 0.0729, 0.2584, 0.0177]
hover_pid:
  trim_initial_moment: true
ik:
  ee_feedback_gain_per_s: 20.0
trajectory:
  type: line
  displacement_m: [0.0, 0.0, 0.21]
  half_duration_s: 2.5
  accel_time_s: 0.4
task:
  position_axes: xyz
  zero_torque_axes: [roll, pitch, yaw]
method:
  name: qp-daqp
  options:
    torque_mode: hard
    ddq_max_rad_s2: 100.0
validation:
  mode: pid
  dt_s: 1.0e-3
collision:
  uav:
    body: {type: cylinder, radius_m: 0.12, length_m: 0.08}
    rotors:
      - {xyz_m: [0.30, 0.0, 0.03], radius_m: 0.12}
      - {xyz_m: [0.15, 0.259808, 0.03], radius_m: 0.12}
      - {xyz_m: [-0.15, 0.259808, 0.03], radius_m: 0.12}
      - {xyz_m: [-0.30, 0.0, 0.03], radius_m: 0.12}
      - {xyz_m: [-0.15, -0.259808, 0.03], radius_m: 0.12}
      - {xyz_m: [0.15, -0.259808, 0.03], radius_m: 0.12}
  link_radius_m: 0.015
  influence_m: 0.05
  safety_m: 0.01
  approach_speed_m_s: 0.5
