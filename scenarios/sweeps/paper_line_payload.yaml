name: paper_line_payload
description: >-
  The paper's 3-DOF line (Sec. 6.2, s6_egj_line) with a point mass at the EE that the IK does
  not know (validation.model.ee_payload_kg, 0 to 0.2 kg; the Sec. 7 load is 0.2 kg), for the
  generalized Jacobian (gj), the extended one (egj) and the QP (qp-proxqp).
base: ../paper/s6_egj_line.yaml
axes:
  method.name: [gj, egj, qp-proxqp]
  validation.model.ee_payload_kg: {start: 0.0, stop: 0.2, num: 5}
