name: paper_line_link_mass
description: >-
  The paper's 3-DOF line (s6_egj_line) when every arm link of the real robot is heavier or
  lighter than the IK's model (validation.model.arm_mass_scale 0.8 to 1.2, i.e. -20 % to
  +20 % link-mass error; mass and inertia scale together), for gj, egj and qp-proxqp.
base: ../paper/s6_egj_line.yaml
axes:
  method.name: [gj, egj, qp-proxqp]
  validation.model.arm_mass_scale: {start: 0.8, stop: 1.2, num: 9}
