"""QP formulation of one IK step (docs/qp.md): tasks, limits, one dense problem, backends,
the controller with its fallback ladder, and the registry of ``qp-<backend>`` names."""

from uamqp.qp.controller import QpMethod
from uamqp.qp.options import QpOptions
from uamqp.qp.registry import all_qp_method_names, install_hint, qp_method_factories

__all__ = ["QpMethod", "QpOptions", "all_qp_method_names", "install_hint",
           "qp_method_factories"]
