name: paper_line_monte_carlo
description: >-
  Monte Carlo on the paper's 3-DOF line: each link's mass error drawn independently
  (normal, 5 % standard deviation) and the UAV mass uniform in +-5 % of its 4.2 kg, the
  same 30 draws for gj, egj and qp-proxqp.
base: ../paper/s6_egj_line.yaml
axes:
  method.name: [gj, egj, qp-proxqp]
  validation.model.link_mass_scale.0: {distribution: normal, mean: 1.0, std: 0.05}
  validation.model.link_mass_scale.1: {distribution: normal, mean: 1.0, std: 0.05}
  validation.model.link_mass_scale.2: {distribution: normal, mean: 1.0, std: 0.05}
  validation.model.uav_mass_kg: {distribution: uniform, low: 3.99, high: 4.41}
samples: 30
seed: 2022
