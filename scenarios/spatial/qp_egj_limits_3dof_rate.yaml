name: qp_egj_limits_3dof_rate
description: >-
  qp/qp_egj_limits_3dof (the Table 1 robot, planar base, on the Sec. 6.2 line, joint 3
  limited to +-2.0 rad, ddq_max 20 rad/s^2)
  with a reaction-torque rate bound |tau(k) - tau(k-1)| <= 20 N m/s dt (an attitude loop's
  bandwidth; docs/actuators.md). Where joint 3 brakes at its limit the shipped case's
  validated reaction torque steps by 0.66 N m in 1 ms (656 N m/s); here the QP ramps it:
  measured (qp-daqp, validated with the hover PID) max reaction-torque rate 58.5 N m/s, and
  the price of the ramp: the torque peaks at 0.91 N m and the tracking gives way on 587 of
  5001 steps (max EE error 6.9 mm instead of 0.44 mm; status degraded, every step usable,
  every joint limit kept).
model:
  n_joints: 3
  links:
    - {}
    - {}
    - {q_min_rad: -2.0, q_max_rad: 2.0}
initial:
  q_rad: [0.6, -1.7333]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
  half_duration_s: 2.5
  accel_time_s: 0.4
method:
  name: qp-daqp
  options:
    torque_mode: hard
    ddq_max_rad_s2: 20.0
    tau_rate_max_Nm_s: 20.0
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
