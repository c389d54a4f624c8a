name: paper_gj_line_free_flyer
description: >-
  The paper's 3-DOF robot on a free flyer with the generalized Jacobian with external forces
  (Sec. 5.2, the 3-DOF line): the spatial twin of scenarios/paper/s5_gj3_line.yaml, which it
  must reproduce.
model:
  base: free_flyer
  n_joints: 3
initial:
  q_rad: [0.6, -1.7333]
trajectory:
  type: line
  displacement_m: [0.10, 0.06]
task:
  position_axes: xz
  zero_torque_axes: [pitch]
method:
  name: gj
