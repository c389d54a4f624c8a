"""One registry of every way of solving a step, by the name a scenario file or the CLI uses."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from uamqp.errors import SolverNotFoundError
from uamqp.ik.methods import (
    ExactOptions,
    ExtendedGeneralizedJacobianMethod,
    GeneralizedJacobianMethod,
    IkMethod,
    TrolleyMethod,
)

MethodFactory = Callable[[int, ExactOptions, Mapping[str, Any]], IkMethod]

EXACT_METHODS: dict[str, MethodFactory] = {
    "trolley": lambda n, opts, _: TrolleyMethod(n, opts),
    "gj": lambda n, opts, _: GeneralizedJacobianMethod(n, opts),
    "egj": lambda n, opts, _: ExtendedGeneralizedJacobianMethod(n, opts),
}


def _qp_methods() -> dict[str, MethodFactory]:
    try:
        from uamqp.qp.registry import qp_method_factories
    except ImportError:  # the QP layer is optional at import time
        return {}
    return qp_method_factories()


def available_methods() -> list[str]:
    """Names usable in ``method.name`` and ``--methods``: exact ones, then installed QPs."""
    return list(EXACT_METHODS) + sorted(_qp_methods())


def known_method_names() -> list[str]:
    """Every name uamqp knows, installed or not (for scenario validation)."""
    try:
        from uamqp.qp.registry import all_qp_method_names
    except ImportError:
        return list(EXACT_METHODS)
    return list(EXACT_METHODS) + sorted(all_qp_method_names())


def make_method(name: str, n_joints: int, options: ExactOptions | None = None,
                extra: Mapping[str, Any] | None = None) -> IkMethod:
    """Instantiate a method by name; unknown or uninstalled names list what is available."""
    factories = {**EXACT_METHODS, **_qp_methods()}
    if name not in factories:
        hint = ""
        try:
            from uamqp.qp.registry import install_hint

            hint = install_hint(name)
        except ImportError:
            pass
        raise SolverNotFoundError(name, available_methods(), hint)
    return factories[name](n_joints, options or ExactOptions(), extra or {})
