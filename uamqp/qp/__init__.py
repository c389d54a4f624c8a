"""The QP of one IK step (docs/qp.md): viable joint bounds (``viability``), the one QP of a
step (``formulation``), its options (``options``) and the backends with persistent
workspaces (``backends``). The QP method over a robot is :class:`uamqp.core.qp.QpMethod`."""
