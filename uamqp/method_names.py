"""The method names uamqp knows and what each one needs installed, without importing any
solver: the command line and the scenario schema check a name here before Pinocchio and the
QP backends are imported. :mod:`uamqp.methods` builds its registry (:data:`METHODS
<uamqp.methods.METHODS>`) over exactly these names.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass

DIST = "uamqp-ik"
"""The distribution name of the install hints (the import name is ``uamqp``)."""

PEERS_HINT = f'pink (pin-pink) is not installed: pip install "{DIST}[peers]"'
"""How to install the ``pink`` baseline."""

EXACT_NAMES = ("trolley", "gj", "egj")
"""The paper's exact inverses (Secs. 4-6)."""

NATIVE_QP = {"proxqp": ("proxsuite", "pip install proxsuite"),
             "osqp": ("osqp", "pip install osqp"),
             "daqp": ("daqp", f"pip install \"{DIST}[dense]\" (or pip install daqp)"),
             "quadprog": ("quadprog", f"pip install \"{DIST}[dense]\" (or pip install quadprog)")}
"""QP backend -> (the module it needs, how to install it), with uamqp's own adapters."""

QPSOLVERS = {
    "clarabel": ("clarabel", "clarabel"), "cvxopt": ("cvxopt", "cvxopt"),
    "ecos": ("ecos", "ecos"), "gurobi": ("gurobipy", "gurobipy"),
    "highs": ("highspy", "highspy"), "hpipm": ("hpipm_python", "hpipm_python"),
    "kvxopt": ("kvxopt", "kvxopt"), "mosek": ("mosek", "mosek"), "piqp": ("piqp", "piqp"),
    "qpalm": ("qpalm", "qpalm"), "qpoases": ("qpoases", "qpoases"),
    "qpswift": ("qpSWIFT", "qpSWIFT"), "scs": ("scs", "scs"), "sip": ("sip", "sip-python"),
}
"""Solvers reachable through qpsolvers -> (the module, its pip package)."""


@dataclass(frozen=True)
class MethodName:
    """What one method name needs.

    Attributes:
        name: as in ``method.name`` and ``--methods``.
        kind: ``exact``, ``qp`` or ``baseline``.
        module: the importable module it needs ("" for none).
        hint: how to install that module ("" for none).
    """

    name: str
    kind: str
    module: str = ""
    hint: str = ""

    @property
    def installed(self) -> bool:
        """Whether :attr:`module` can be imported (found, not imported)."""
        return module_installed(self.module)


def _names() -> dict[str, MethodName]:
    out = {n: MethodName(n, "exact") for n in EXACT_NAMES}
    for s, (mod, hint) in NATIVE_QP.items():
        out[f"qp-{s}"] = MethodName(f"qp-{s}", "qp", mod, f"qp backend {s!r}: {hint}")
    for s, (mod, pkg) in QPSOLVERS.items():
        out[f"qp-{s}"] = MethodName(f"qp-{s}", "qp", mod,
                                    f"qp backend {s!r} via qpsolvers: pip install {pkg}")
    out["fixed-base"] = MethodName("fixed-base", "baseline")
    out["pink"] = MethodName("pink", "baseline", "pink", PEERS_HINT)
    return out


METHOD_NAMES: dict[str, MethodName] = _names()
"""Every method name uamqp knows, installed or not, in registry order."""


def known_method_names() -> list[str]:
    """Every name uamqp knows, installed or not (for scenario validation)."""
    return list(METHOD_NAMES)


def install_hint(name: str) -> str:
    """How to install what method ``name`` needs ("" when nothing is needed or unknown)."""
    e = METHOD_NAMES.get(name)
    return e.hint if e is not None else ""


def missing_methods(names: list[str]) -> list[str]:
    """Those of ``names`` (known names, ``name[:options]`` allowed) whose package is not
    installed."""
    return [n for n in names
            if not METHOD_NAMES[n.partition(":")[0].strip()].installed]


__all__ = ["DIST", "EXACT_NAMES", "METHOD_NAMES", "NATIVE_QP", "PEERS_HINT", "QPSOLVERS",
           "MethodName", "install_hint", "known_method_names", "missing_methods"]


def module_installed(module: str) -> bool:
    """Whether ``module`` can be imported (found, not imported); an empty name: yes."""
    if not module:
        return True
    try:
        return importlib.util.find_spec(module) is not None
    except (ValueError, ImportError):  # a module set to None in sys.modules
        return False
