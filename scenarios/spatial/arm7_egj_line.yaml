name: arm7_egj_line
description: >-
  A 7-DOF arm with mixed joint axes (z, y, z, y, z, y, x; full link inertias) hung below a
  hexarotor-class UAV (4.5 kg) on a free flyer, started balanced (joints 2 and 3 solved so
  that the arm CoG lies on the vertical through the UAV CoG). A 3-D line out and back (0.06, 0.04, 0.05) m: EGJ tracks the EE position (3 rows) and holds all three reaction-torque components at zero (3 rows): 6 rows, 7 DOF, min-norm.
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
  q_rad: [0.2, 0.6, 0.3, -1.4, 0.2, 1.0, 0.1]
  balance_joints: [2, 3]
trajectory:
  type: line
  displacement_m: [0.06, 0.04, 0.05]
  half_duration_s: 2.5
  accel_time_s: 0.4
task:
  position_axes: xyz
  zero_torque_axes: [roll, pitch, yaw]
method:
  name: egj
validation:
  mode: pid
  dt_s: 1.0e-3
