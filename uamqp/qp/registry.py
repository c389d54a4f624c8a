"""Every QP method name, by backend: ``qp-<backend>``. No implicit default: each name is
explicit, and only installed backends are offered (:func:`qp_method_factories`).

Native adapters (persistent where the solver allows): ``qp-proxqp``, ``qp-osqp``,
``qp-daqp``, ``qp-quadprog``. Every other solver qpsolvers knows is reachable as
``qp-<solver>`` through ``qpsolvers.solve_problem`` when installed.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Mapping
from typing import Any

from uamqp.qp.backends import NATIVE_BACKENDS, QpsolversBackend
from uamqp.qp.controller import QpMethod
from uamqp.qp.options import QpOptions

# native backend -> importable module
_NATIVE_MODULES = {"proxqp": "proxsuite", "osqp": "osqp", "daqp": "daqp",
                   "quadprog": "quadprog"}
# solvers reachable through qpsolvers -> pip package that provides them
_QPSOLVERS_PACKAGES = {
    "clarabel": "clarabel", "cvxopt": "cvxopt", "ecos": "ecos", "gurobi": "gurobipy",
    "highs": "highspy", "hpipm": "hpipm_python", "kvxopt": "kvxopt", "mosek": "mosek",
    "piqp": "piqp", "qpalm": "qpalm", "qpoases": "qpoases", "qpswift": "qpSWIFT",
    "scs": "scs", "sip": "sip-python",
}
_HINTS = {"proxqp": "pip install proxsuite", "osqp": "pip install osqp",
          "daqp": "pip install uamqp[dense] (or pip install daqp)",
          "quadprog": "pip install uamqp[dense] (or pip install quadprog)"}


def all_qp_method_names() -> list[str]:
    """Every QP method name uamqp knows, installed or not."""
    return [f"qp-{s}" for s in (*_NATIVE_MODULES, *_QPSOLVERS_PACKAGES)]


def install_hint(name: str) -> str:
    """How to install the backend of method ``name`` ("" if the name is not a QP method)."""
    if not name.startswith("qp-"):
        return ""
    s = name[3:]
    if s in _HINTS:
        return f"qp backend {s!r}: {_HINTS[s]}"
    if s in _QPSOLVERS_PACKAGES:
        return f"qp backend {s!r} via qpsolvers: pip install {_QPSOLVERS_PACKAGES[s]}"
    return f"known QP methods: {', '.join(all_qp_method_names())}"


def _installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def _factory(backend_factory: Callable, name: str):
    def make(uam, dt_s: float, exact_options, options: Mapping[str, Any]) -> QpMethod:
        opts = QpOptions.from_mapping(options, uam.n_joints)
        return QpMethod(uam.n_joints, dt_s, uam.params.links, opts, backend_factory, name)
    return make


def qp_method_factories() -> dict[str, Callable]:
    """``{name: factory(uam, dt_s, exact_options, options) -> QpMethod}`` for installed
    backends only."""
    out: dict[str, Callable] = {}
    for s, mod in _NATIVE_MODULES.items():
        if _installed(mod):
            out[f"qp-{s}"] = _factory(NATIVE_BACKENDS[s], f"qp-{s}")
    try:
        import qpsolvers

        avail = set(qpsolvers.available_solvers)
    except ImportError:
        avail = set()
    for s in _QPSOLVERS_PACKAGES:
        if s in avail:
            out[f"qp-{s}"] = _factory(
                lambda p, it, _s=s: QpsolversBackend(p, _s, it), f"qp-{s}")
    return out


__all__ = ["all_qp_method_names", "install_hint", "qp_method_factories"]
