"""QP formulation of one IK step (docs/qp.md): viable joint bounds, the one QP of a step
(``formulation``), backends, the planar controller and the registry of ``qp-<backend>``
names. The core QP methods (``uamqp.core.qp``) are registered by the method registry,
:mod:`uamqp.methods`, which sits above both."""

from uamqp.qp.controller import QpMethod
from uamqp.qp.options import QpOptions
from uamqp.qp.registry import all_qp_method_names, install_hint, qp_method_factories

__all__ = ["QpMethod", "QpOptions", "all_qp_method_names", "install_hint",
           "qp_method_factories"]
