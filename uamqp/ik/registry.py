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
from uamqp.model.builder import UamModel

# factory(uam, dt_s, exact_options, method_options) -> IkMethod
MethodFactory = Callable[[UamModel, float, ExactOptions, Mapping[str, Any]], IkMethod]

EXACT_METHODS: dict[str, MethodFactory] = {
    "trolley": lambda uam, dt, opts, _: TrolleyMethod(uam.n_joints, opts),
    "gj": lambda uam, dt, opts, _: GeneralizedJacobianMethod(uam.n_joints, opts),
    "egj": lambda uam, dt, opts, _: ExtendedGeneralizedJacobianMethod(uam.n_joints, opts),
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


def make_method(name: str, uam: UamModel, dt_s: float, options: ExactOptions | None = None,
                extra: Mapping[str, Any] | None = None) -> IkMethod:
    """Instantiate a method by name for ``uam`` at control step ``dt_s`` (s).

    ``extra`` is the scenario's ``method.options`` (QP settings); unknown or uninstalled
    names raise :class:`SolverNotFoundError` listing what is available."""
    factories = {**EXACT_METHODS, **_qp_methods()}
    if name not in factories:
        hint = ""
        try:
            from uamqp.qp.registry import install_hint

            hint = install_hint(name)
        except ImportError:
            pass
        raise SolverNotFoundError(name, available_methods(), hint)
    return factories[name](uam, dt_s, options or ExactOptions(), extra or {})
