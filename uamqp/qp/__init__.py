"""The QP of one IK step (docs/qp.md): viable joint bounds (``viability``), the one QP of a
step (``formulation``), the strict hierarchy of well-scaled QPs that the iterative
backends solve it as (``hierarchy``), its options (``options``) and the backends with
persistent workspaces (``backends``). The QP method over any robot:
:class:`uamqp.qp.method.QpMethod` (``method``)."""
