name: arm7_link_mass
description: >-
  A spatial robot: the 7-DOF parametric arm on a free-flying UAV (spatial/arm7_egj_line)
  with every arm link's mass off by -10 % to +10 % (validation.model.arm_mass_scale) and an
  unmodelled 0.05 kg at the EE, for gj and egj on the spatial core.
base: ../spatial/arm7_egj_line.yaml
axes:
  method.name: [gj, egj]
  validation.model.arm_mass_scale: [0.9, 0.95, 1.0, 1.05, 1.1]
  validation.model.ee_payload_kg: [0.0, 0.05]
