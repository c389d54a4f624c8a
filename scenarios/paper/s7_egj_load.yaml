name: s7_egj_load
description: >-
  Sec. 7.3, Figs. 22-23 (J_ext): the load-picking task of Sec. 7.2 with the extended
  generalized Jacobian (Eqs. 29 and 34, load torque from the previous step), validated with
  the hover PID.
model:
  n_joints: 3
initial:
  q_rad: [-0.4, 1.7]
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
  name: egj
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
paper:
  section: "7.3"
  figures: "Figs. 22-23"
  max_ee_error_m: 6.0e-4
  max_base_phi_rad: 5.0e-5
  max_reaction_torque_Nm: 1.5e-3
  computation_time_s: 9.28
  notes: >-
    EE position error smaller than 6e-4 m at all times. Torque disturbance two orders of
    magnitude below J_G (smaller than 1.5e-3 N m) and UAV rotation smaller than 5e-5 rad. The
    UAV keeps its initial horizontal position except for small millimetre oscillations
    attributed to the algorithm (zero torque imposed while picking a load off the system CoG;
    the load torque enters Eq. 34 with one step of delay). Vertical motion as with J_G. IK
    computation time 9.28 s for the 12 s task.
