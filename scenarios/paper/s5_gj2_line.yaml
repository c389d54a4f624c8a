name: s5_gj2_line
description: >-
  Sec. 5.2, Figs. 10-11: 2-DOF (non-redundant) arm, line task, generalized Jacobian with
  external forces (Eq. 26, Eqs. 27-28), validated with the hover PID.
model:
  n_joints: 2
initial:
  q_rad: [0.3]
  solve_last_for_balance: true
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
  half_duration_s: 2.5
  accel_time_s: 0.4
method:
  name: gj
ik:
  dt_s: 1.0e-3
validation:
  mode: pid
  dt_s: 1.0e-3
paper:
  section: "5.2"
  figures: "Figs. 10-11"
  max_ee_error_m: 4.0e-5
  max_base_dx_m: 0.10
  computation_time_s: 2.51
  notes: >-
    EE position error smaller than 4e-5 m at all times even though the base has horizontal
    translations bigger than 10 cm (max_base_dx_m is a lower bound here). The reaction torque
    rotates the UAV, U1 gets a horizontal component and the base translates along x; at the
    end U2 stabilises the rotation and the base tends to return to its initial position.
    IK computation time 2.51 s for the 5 s task.
