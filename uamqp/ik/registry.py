"""One registry of every way of solving a step, by the name a scenario file or the CLI uses."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from uamqp.errors import ParameterError, SolverNotFoundError
from uamqp.ik.methods import (
    ExactOptions,
    ExtendedGeneralizedJacobianMethod,
    GeneralizedJacobianMethod,
    IkMethod,
    TrolleyMethod,
)
from uamqp.model.builder import UamModel
from uamqp.qp.options import QpOptions
from uamqp.qp.registry import all_qp_method_names, install_hint, qp_method_factories

# factory(uam, dt_s, exact_options, method_options) -> IkMethod
MethodFactory = Callable[[UamModel, float, ExactOptions, Mapping[str, Any]], IkMethod]

EXACT_METHODS: dict[str, MethodFactory] = {
    "trolley": lambda uam, dt, opts, _: TrolleyMethod(uam.n_joints, opts),
    "gj": lambda uam, dt, opts, _: GeneralizedJacobianMethod(uam.n_joints, opts),
    "egj": lambda uam, dt, opts, _: ExtendedGeneralizedJacobianMethod(uam.n_joints, opts),
}


def available_methods() -> list[str]:
    """Names usable in ``method.name`` and ``--methods``: exact ones, then installed QPs."""
    return list(EXACT_METHODS) + sorted(qp_method_factories())


def known_method_names() -> list[str]:
    """Every name uamqp knows, installed or not (for scenario validation)."""
    return list(EXACT_METHODS) + sorted(all_qp_method_names())


def is_qp(name: str) -> bool:
    """Whether ``name`` is a known QP method (it takes the QP options of docs/qp.md)."""
    return name in all_qp_method_names()


def check_method_options(name: str, options: Mapping[str, Any], n_joints: int) -> None:
    """Check ``options`` (a scenario's ``method.options``) against method ``name``.

    The exact methods (trolley, gj, egj) take no options; the QP methods take those of
    :class:`~uamqp.qp.options.QpOptions`. Unknown names are left to the caller.

    Raises:
        ParameterError: ``field`` is ``method.options.<key>``.
    """
    if name in EXACT_METHODS:
        for key, value in options.items():
            raise ParameterError(f"method.options.{key}", value,
                                 f"no option at all: method {name!r} takes none (the qp-* "
                                 f"methods take options, docs/qp.md)")
    elif is_qp(name):
        QpOptions.from_mapping(options, n_joints)


def check_method_mode(name: str, mode: str) -> None:
    """Check that method ``name`` models the UAV controller of ``validation.mode``.

    gj, egj and the QP methods integrate a momentum model of the UAV under the hover PID
    (``pid``) or under no controller (``free``); only the trolley models ``ideal`` (z and phi
    locked). The trolley ignores the momentum, so any mode validates it (Sec. 4.3 runs it
    under the PID on purpose).

    Raises:
        ParameterError: ``field`` is ``validation.mode``.
    """
    if mode == "ideal" and name != "trolley":
        raise ParameterError("validation.mode", mode,
                             f"'pid' or 'free' for method {name!r}: 'ideal' locks the UAV's "
                             f"z and phi, which only method 'trolley' models")


def options_for(name: str, own_name: str, own_options: Mapping[str, Any]) -> dict[str, Any]:
    """The options method ``name`` runs with on a scenario whose own method is ``own_name``
    with ``own_options``: the scenario's options for its own method and, QP settings being
    shared by every backend, for another QP method; none for any other method."""
    if name == own_name or (is_qp(name) and is_qp(own_name)):
        return dict(own_options)
    return {}


def make_method(name: str, uam: UamModel, dt_s: float, options: ExactOptions | None = None,
                extra: Mapping[str, Any] | None = None) -> IkMethod:
    """Instantiate a method by name for ``uam`` at control step ``dt_s`` (s).

    ``extra`` is the scenario's ``method.options`` (checked by :func:`check_method_options`);
    unknown or uninstalled names raise :class:`SolverNotFoundError` listing what is
    available."""
    factories = {**EXACT_METHODS, **qp_method_factories()}
    if name not in factories:
        raise SolverNotFoundError(name, available_methods(), install_hint(name))
    check_method_options(name, extra or {}, uam.n_joints)
    return factories[name](uam, dt_s, options or ExactOptions(), extra or {})
