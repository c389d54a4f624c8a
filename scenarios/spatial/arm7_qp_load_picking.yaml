name: arm7_qp_load_picking
description: >-
  A 7-DOF arm with mixed joint axes (z, y, z, y, z, y, x; full link inertias) below a
  hexarotor-class UAV (4.5 kg) on a free flyer, started balanced, with realistic limits on
  the elbow (joint 4, +-1.75 rad) and the wrist pitch (joint 6, +-1.5 rad, 1.5 rad/s) and an
  acceleration limit of 20 rad/s^2. Sec. 7.2's load picking in 3-D: reach a grasp point 4 cm forward, 3 cm sideways and
  8 cm down, grasp a 0.2 kg load resting on a 200 N/m support at 1.6 s, lift it off and bring
  it back, with the QP: EE position as the equality, the reaction torque bounded per axis
  (0.01 N m, exact-penalty rows that give where the limits leave no room), every limit kept.
  The load's weight enters the zero-torque target (Eq. 33) as the IK's external force. The
  exact EGJ runs into a singularity here (rates over 10^4 rad/s at t = 1.1 s: the validation
  diverges, a named status).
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
  type: load_picking
  displacement_m: [0.04, 0.03, -0.08]
  forward_duration_s: 1.5
  rest_until_s: 2.0
  contact_free_s: 7.0
  end_s: 12.0
  accel_time_s: 0.4
payload:
  mass_kg: 0.2
  spring_stiffness_N_per_m: 200.0
  grasp_time_s: 1.6
task:
  position_axes: xyz
  zero_torque_axes: [roll, pitch, yaw]
method:
  name: qp-daqp
  options:
    torque_mode: bounded
    tau_max_Nm: 0.01
    ddq_max_rad_s2: 20.0
validation:
  mode: pid
  dt_s: 1.0e-3
