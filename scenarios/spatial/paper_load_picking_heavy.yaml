name: paper_load_picking_heavy
description: >-
  Sec. 7.2's load picking (scenarios/paper/s7_egj_load.yaml: the Table 1 robot, planar
  base) with a heavier load, 0.3 kg instead of 0.2 kg, and servo efforts on its joints 2 and 3 (1.9 and 0.9 N m;
  joint 1 unlimited). Validated with the hover PID (ideal actuators), measured: the exact
  methods ask more than the servos have, gj max_joint_torque_ratio 1.11 (joint 3, 1.00 N m)
  and egj 1.16 (joint 2, 2.00 N m, holding the lifted load; joint 3 1.04 N m), both with
  the EE within 0.1 mm. The QP (qp-daqp, zero torque as a hard exact-penalty row,
  joint_effort_limits: the one-step effort rows and the static-torque rows, 90% of the
  effort, docs/actuators.md) keeps max_joint_torque_ratio 0.985 (joint 2 1.83 N m, joint 3
  0.89 N m) with the EE within 0.3 mm: tracking never relaxes; the zero-torque row gives
  instead (torque_relaxed on 1282 of 12001 steps), the reaction torque reaching 1.16 N m
  (egj 4e-4, gj 0.28): the attitude torque the UAV must supply so that the servos can
  hold the load.
model:
  n_joints: 3
  joint_limits:
    joint_2: {effort_Nm: 1.9}
    joint_3: {effort_Nm: 0.9}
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
  mass_kg: 0.3
  spring_stiffness_N_per_m: 200.0
  grasp_time_s: 1.6
method:
  name: qp-daqp
  options:
    torque_mode: hard
    ddq_max_rad_s2: 20.0
    joint_effort_limits: true
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
