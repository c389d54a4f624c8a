name: paper_line_mass_grid
description: >-
  Link-mass error against unmodelled EE payload on the paper's 3-DOF line, egj and the QP:
  heat maps over the two model errors.
base: ../paper/s6_egj_line.yaml
axes:
  method.name: [egj, qp-proxqp]
  validation.model.arm_mass_scale: {start: 0.9, stop: 1.1, num: 5}
  validation.model.ee_payload_kg: {start: 0.0, stop: 0.1, num: 5}
