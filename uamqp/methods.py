"""The one registry of every way of solving a step, by the name a scenario file or the CLI
uses, built once at import (nothing is added later).

Every method works on any :class:`~uamqp.robot.model.RobotModel` (the paper's planar robot
is one of them) and returns a :class:`~uamqp.core.result.StepResult`:

* exact inverses (:mod:`uamqp.core.methods`): ``trolley`` (Sec. 4), ``gj`` (Sec. 5),
  ``egj`` (Sec. 6);
* the QP of a step (:mod:`uamqp.qp.method`, docs/qp.md): ``qp-<backend>`` for the native
  backends (proxqp, osqp, daqp, quadprog) and for every other solver qpsolvers knows;
* baselines (:mod:`uamqp.core.baselines`): ``fixed-base`` (arm-only IK) and ``pink``.

A method whose package is not installed is known (scenario validation accepts its name) but
not available: :func:`make_method` raises :class:`~uamqp.errors.SolverNotFoundError` with
the pip command that adds it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from uamqp.core.baselines import (
    FixedBaseIK,
    PinkIK,
    PinkOptions,
    fixed_base_factory,
    pink_factory,
)
from uamqp.core.methods import (
    ExactMethod,
    ExtendedGeneralizedJacobian,
    GeneralizedJacobian,
    IkMethod,
    Trolley,
    exact_factory,
    exact_options,
)
from uamqp.core.tasks import TaskSpec
from uamqp.errors import ParameterError, SolverNotFoundError
from uamqp.method_names import METHOD_NAMES, NATIVE_QP, QPSOLVERS, module_installed
from uamqp.qp.backends import NATIVE_BACKENDS, QpsolversBackend
from uamqp.qp.method import QpMethod, qp_factory
from uamqp.qp.options import QpOptions
from uamqp.robot.model import RobotModel

MethodFactory = Callable[[RobotModel, TaskSpec, float, Mapping[str, Any]], IkMethod]


@dataclass(frozen=True)
class MethodEntry:
    """One registered method.

    Attributes:
        factory: ``(robot, task, dt_s, options) -> IkMethod``.
        option_keys: the ``method.options`` keys it takes.
        module: the importable module it needs ("" for none).
        hint: how to install that module.
        kind: ``exact``, ``qp`` or ``baseline``.
        check: ``(options, n_joints) -> None``, raises ParameterError on a bad value.
    """

    factory: MethodFactory
    option_keys: frozenset[str]
    module: str
    hint: str
    kind: str
    check: Callable[[Mapping[str, Any], int], Any]

    @property
    def installed(self) -> bool:
        return module_installed(self.module)


def _qpsolvers_backend(solver: str):
    def make(problem, max_iter):
        return QpsolversBackend(problem, solver, max_iter)
    return make


def _exact_check(options: Mapping[str, Any], n_joints: int) -> None:
    exact_options(options)


def _build_registry() -> dict[str, MethodEntry]:
    """The factories of :data:`uamqp.method_names.METHOD_NAMES`, over exactly its names."""
    exact = ExactMethod.option_keys
    qp_keys = QpMethod.option_keys
    factories: dict[str, tuple[MethodFactory, frozenset[str], Callable]] = {
        cls.name: (exact_factory(cls), exact, _exact_check)
        for cls in (Trolley, GeneralizedJacobian, ExtendedGeneralizedJacobian)}
    for s in NATIVE_QP:
        factories[f"qp-{s}"] = (qp_factory(NATIVE_BACKENDS[s], f"qp-{s}"), qp_keys,
                                QpOptions.from_mapping)
    for s in QPSOLVERS:
        factories[f"qp-{s}"] = (qp_factory(_qpsolvers_backend(s), f"qp-{s}"), qp_keys,
                                QpOptions.from_mapping)
    factories[FixedBaseIK.name] = (fixed_base_factory, FixedBaseIK.option_keys, _exact_check)
    factories[PinkIK.name] = (pink_factory, PinkIK.option_keys,
                              lambda opts, n: PinkOptions(**opts))
    if list(factories) != list(METHOD_NAMES):  # one list of names: method_names.py
        raise RuntimeError(f"uamqp.method_names and uamqp.methods disagree: "
                           f"{sorted(set(factories) ^ set(METHOD_NAMES))}")
    return {n: MethodEntry(f, keys, METHOD_NAMES[n].module, METHOD_NAMES[n].hint,
                           METHOD_NAMES[n].kind, check)
            for n, (f, keys, check) in factories.items()}


METHODS: Mapping[str, MethodEntry] = _build_registry()
"""Every method name uamqp knows, installed or not."""


def available_methods() -> list[str]:
    """Names usable now in ``method.name`` and ``--methods``: exact methods, installed QP
    backends, installed baselines."""
    order = {"exact": 0, "qp": 1, "baseline": 2}
    names = [k for k, e in METHODS.items() if e.installed]
    return sorted(names, key=lambda k: (order[METHODS[k].kind],
                                        k if METHODS[k].kind == "qp" else ""))


def known_method_names() -> list[str]:
    """Every name uamqp knows, installed or not (for scenario validation)."""
    return list(METHODS)


def install_hint(name: str) -> str:
    """How to install what method ``name`` needs ("" when nothing is missing or unknown)."""
    e = METHODS.get(name)
    return e.hint if e is not None else ""


def is_qp(name: str) -> bool:
    """Whether ``name`` is a QP method (it takes the QP options of docs/qp.md)."""
    e = METHODS.get(name)
    return e is not None and e.kind == "qp"


SCENARIO_KEYS = frozenset({"singular_condition"})
"""Method options a scenario sets under its own key (``method.singular_condition``), never
under ``method.options``."""


def check_method_options(name: str, options: Mapping[str, Any], n_joints: int) -> None:
    """Check ``options`` (a scenario's ``method.options``) against method ``name`` for an
    ``n_joints``-DOF arm: only the keys it takes, each with a valid value (unknown names are
    left to the caller).

    Raises:
        ParameterError: ``field`` is ``method.options.<key>``.
    """
    e = METHODS.get(name)
    if e is None:
        return
    keys = e.option_keys - SCENARIO_KEYS
    for key, value in options.items():
        if key not in keys:
            allowed = (f"an option of {name!r}: {', '.join(sorted(keys))}" if keys else
                       f"no option: method {name!r} takes none (its singular threshold is "
                       f"method.singular_condition)")
            raise ParameterError(f"method.options.{key}", value, allowed)
    e.check(options, n_joints)


def check_method_mode(name: str, mode: str) -> None:
    """Check that method ``name`` models the UAV controller of ``validation.mode``.

    gj, egj and the QP methods integrate a momentum model of the UAV under the hover PID
    (``pid``) or under no controller (``free``); only the trolley models ``ideal`` (z and
    attitude locked). The trolley ignores the momentum, so any mode validates it (Sec. 4.3
    runs it under the PID on purpose).

    Raises:
        ParameterError: ``field`` is ``validation.mode``.
    """
    if mode == "ideal" and name != Trolley.name:
        raise ParameterError("validation.mode", mode,
                             f"'pid' or 'free' for method {name!r}: 'ideal' locks the UAV's "
                             f"height and attitude, which only method 'trolley' models")


def options_for(name: str, own_name: str, own_options: Mapping[str, Any]) -> dict[str, Any]:
    """The options method ``name`` runs with on a scenario whose own method is ``own_name``
    with ``own_options``: the scenario's options for its own method and, QP settings being
    shared by every backend, for another QP method; none for any other method."""
    if name == own_name or (is_qp(name) and is_qp(own_name)):
        return dict(own_options)
    return {}


def make_method(name: str, robot: RobotModel, task: TaskSpec | None = None,
                dt_s: float = 1e-3, options: Mapping[str, Any] | None = None,
                row_limits: Sequence[Any] = ()) -> IkMethod:
    """A method by name for ``robot`` and ``task`` at control step ``dt_s``.

    Args:
        name: a key of :data:`METHODS` (``trolley``, ``gj``, ``egj``, ``qp-<backend>``,
            ``fixed-base``, ``pink``).
        robot: any :class:`~uamqp.robot.model.RobotModel`.
        task: the EE and zero-torque rows (default: every position axis and every torque
            axis the base has).
        dt_s: control step, s.
        options: the scenario's ``method.options`` (docs/qp.md for the QP's).
        row_limits: limit objects whose rows G dq <= h a QP method adds to its step (the
            collision dampers of :class:`~uamqp.qp.collision.CollisionLimit`); QP methods only.

    Raises:
        SolverNotFoundError: unknown or uninstalled name (with the install hint).
        ParameterError: ``method.options.<key>`` the method does not take, ``ik.dt_s``,
            or a task the robot's base cannot act on.
    """
    e = METHODS.get(name)
    if e is None or not e.installed:
        raise SolverNotFoundError(name, available_methods(), install_hint(name))
    if not (isinstance(dt_s, (int, float)) and dt_s == dt_s and 0 < dt_s < float("inf")):
        raise ParameterError("ik.dt_s", dt_s, "a finite number > 0 (s)")
    opts = dict(options or {})
    for key, value in opts.items():
        if key not in e.option_keys:
            check_method_options(name, {key: value}, robot.n)
    task = task or TaskSpec.default_for(robot.base)
    if not row_limits:
        return e.factory(robot, task, float(dt_s), opts)
    if e.kind != "qp":
        raise ParameterError("collision", f"{len(row_limits)} limit object(s)",
                             f"a qp-<backend> method: {name!r} takes no inequality rows")
    return e.factory(robot, task, float(dt_s), opts, row_limits=tuple(row_limits))
