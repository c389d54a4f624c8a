name: s7_gj_load
description: >-
  Sec. 7.3, Figs. 22-23 (J_G): 3-DOF arm picking a 0.2 kg load from a 200 N/m elastic support
  (Sec. 7.2), generalized Jacobian with external forces (Eq. 26 with the load force of
  Eqs. 35-36), validated with the hover PID.
model:
  n_joints: 3
initial:
  q_rad: [-0.4, 1.7]             # q3 solved for balance: -2.5333 rad
  solve_last_for_balance: true
trajectory:
  type: load_picking
  displacement_m: [0.08, -0.12]
  forward_duration_s: 1.5
  rest_until_s: 2.0
  contact_free_s: 7.0
  end_s: 12.0
  accel_time_s: 0.4
payload:
  mass_kg: 0.2
  spring_stiffness_N_per_m: 200.0
  grasp_time_s: 1.6
method:
  name: gj
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
paper:
  section: "7.3"
  figures: "Figs. 22-23"
  max_ee_error_m: 12.0e-5
  max_base_dx_m: 0.10
  max_reaction_torque_Nm: 0.6
  computation_time_s: 9.88
  notes: >-
    EE position error always smaller than 12e-5 m. At the start the arm exerts almost 0.6 N m
    on the base, which rotates and translates the UAV; after the grasp the base translates
    along x up to 10 cm, overtaking the initial load position (8 cm), then moves back to about
    2.5 cm at the end, with oscillations in torque, rotation and x while U2 stabilises the
    angle. The UAV rises in the first second (arm moving down), then descends until the load
    leaves the support. IK computation time 9.88 s for the 12 s task.
