"""One registry of every way of solving a step, by the name a scenario file or the CLI uses.

It sits above the packages that implement the methods (``uamqp.ik``: trolley, gj, egj on the
planar model; ``uamqp.qp``: the planar QP; ``uamqp.core``: gj, egj, the QP and the baselines
``fixed-base`` and ``pink`` over any :class:`~uamqp.robot.model.RobotModel`), so that none of
them imports another's registry. The planar paper scenarios run on the planar path (its
float fast path); every spatial scenario, and any scenario with a core-only method, runs on
the core.
"""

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


CORE_ONLY = ("fixed-base", "pink")
"""Methods that exist on the spatial core only (baselines: arm-only IK, pink's QP IK)."""
PEERS_HINT = 'pink: pip install "uamqp[peers]"'


def _pink_installed() -> bool:
    import importlib.util

    return importlib.util.find_spec("pink") is not None


def available_methods() -> list[str]:
    """Names usable in ``method.name`` and ``--methods``: exact ones, installed QPs, then the
    installed core-only baselines."""
    core = [m for m in CORE_ONLY if m != "pink" or _pink_installed()]
    return list(EXACT_METHODS) + sorted(qp_method_factories()) + core


def known_method_names() -> list[str]:
    """Every name uamqp knows, installed or not (for scenario validation)."""
    return list(EXACT_METHODS) + sorted(all_qp_method_names()) + list(CORE_ONLY)


def is_core_only(name: str) -> bool:
    """Whether ``name`` runs on the spatial core only (``fixed-base``, ``pink``)."""
    return name in CORE_ONLY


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
    if name in CORE_ONLY:
        keys = core_option_keys(name)
        for key, value in options.items():
            if key not in keys:
                raise ParameterError(f"method.options.{key}", value,
                                     f"an option of {name!r}: {', '.join(sorted(keys)) or 'none'}")
    elif name in EXACT_METHODS:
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


_CORE_READY = False


def register_core_methods() -> None:
    """Register the QP backends and the baselines with the core's registry (once)."""
    global _CORE_READY
    if _CORE_READY:
        return
    from uamqp.core.baselines import register_baselines
    from uamqp.core.qp import register_qp_methods

    register_qp_methods()
    register_baselines()
    _CORE_READY = True


def core_option_keys(name: str) -> frozenset[str]:
    """The ``method.options`` keys core method ``name`` takes."""
    register_core_methods()
    from uamqp.core.methods import CORE_METHODS

    return CORE_METHODS[name][1] if name in CORE_METHODS else frozenset()


def make_core_method(name: str, robot, task=None, dt_s: float = 1e-3,
                     options: Mapping[str, Any] | None = None):
    """A method of the spatial core by name (``gj``, ``egj``, ``qp-<backend>``,
    ``fixed-base``, ``pink``) for ``robot`` (:class:`~uamqp.robot.model.RobotModel`) and
    ``task`` (:class:`~uamqp.core.tasks.TaskSpec`) at control step ``dt_s`` (s).

    Raises:
        SolverNotFoundError: unknown or uninstalled name (with the install hint).
        ParameterError: ``method.options.<key>`` the method does not take.
    """
    register_core_methods()
    from uamqp.core.methods import CORE_METHODS
    from uamqp.core.methods import make_core_method as _make

    if name not in CORE_METHODS:
        hint = PEERS_HINT if name == "pink" else install_hint(name)
        raise SolverNotFoundError(name, sorted(CORE_METHODS), hint)
    return _make(name, robot, task, dt_s, options)
