name: qp_load_limits
description: >-
  Load picking (Sec. 7.2-7.3, Figs. 22-23 task: 0.2 kg load, 200 N/m contact spring) under a
  joint limit: joint 2 of the 3-DOF arm limited to [-0.5, 1.85] rad. The exact extended
  generalized Jacobian (egj, Eq. 34 with the load torque) drives joint 2 to 1.96 rad, past
  the limit by 0.11 rad. The QP (torque_mode hard, 0.02 rad margin, ddq_max 20 rad/s^2 with
  the viable braking bound) completes the task and keeps every limit; while joint 2 sits at
  its limit the 3-DOF arm has no freedom left for zero torque, so the torque row gives
  (torque_relaxed steps) and the QP pays the least reaction torque the limit allows
  (docs/qp_results/qp_load_limits), against egj's 5e-4 N m with the limit broken.
model:
  n_joints: 3
  links:
    - {}
    - {q_min_rad: -0.5, q_max_rad: 1.85}
    - {}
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
  name: qp-daqp
  options:
    torque_mode: hard
    position_margin_rad: 0.02
    ddq_max_rad_s2: 20.0
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
