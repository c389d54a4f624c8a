"""The IK core: one implementation of every method over any robot model (planar base or
free flyer, any arm).

Files follow the maths: ``tasks`` (which rows), ``rows`` (the generalized Jacobian and the
zero-torque rows, Eqs. 23-25, 34), ``methods`` (the exact inverses trolley / gj / egj),
``qp`` (the QP of a step), ``baselines`` (fixed-base, pink), ``result`` (the step result),
``momentum_model`` (the IK's own model, Eqs. 27-28, 31), ``planner`` (the paper's open loop,
Sec. 5.1) and ``closed_loop`` (measured state in, arm rates out). The registry of method
names is :mod:`uamqp.methods`; the public API is :mod:`uamqp`.
"""
