"""Read a scenario (YAML file or text) into a validated :class:`~uamqp.scenarios.schema.Scenario`.

Every problem found (YAML syntax, duplicate or unknown keys, wrong types, ranges,
cross-field consistency, parameters the library rejects) is reported in one
:class:`~uamqp.errors.ScenarioError` whose ``problems`` are ``(key_path, message)`` pairs with
dotted key paths such as ``trajectory.displacement_m`` or ``model.links.1.mass_kg``.
"""

from __future__ import annotations

import difflib
import re
import types
import typing
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from uamqp.errors import ConfigurationError, ParameterError, ScenarioError
from uamqp.scenarios.schema import Scenario
from uamqp.scenarios.trajectory import TRAJECTORY_TYPES

ROOT_KEY = "<root>"
YAML_KEY = "<yaml>"
FILE_KEY = "<file>"


# ---------------------------------------------------------------------------------------------
# YAML


MAX_YAML_DEPTH = 50
"""Deepest nesting of sequences and mappings in a scenario file (the shipped ones: 4)."""


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate mapping keys (a silent override is always a typo)
    and values nested deeper than :data:`MAX_YAML_DEPTH`."""

    _depth = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"values are nested more than {MAX_YAML_DEPTH} levels deep",
                    self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False
                       ) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    seen: dict[Any, yaml.Mark] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
        except TypeError:  # unhashable key: let the base constructor report it
            break
        if duplicate:
            first = seen[key]
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping", node.start_mark,
                f"found duplicate key {key!r} (first defined at line {first.line + 1})",
                key_node.start_mark)
        seen[key] = key_node.start_mark
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.2 scalars where PyYAML's YAML 1.1 surprises: only true/false are booleans (``off``,
# ``yes`` stay strings, as in ``torque_mode: off``; the schema still reads them as booleans
# where a boolean is expected), and ``1e-3`` (no dot) is a number. The float resolver is
# checked after the built-in ones, so only what they leave as a string changes.
_BOOL = "tag:yaml.org,2002:bool"
_StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _BOOL]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_StrictLoader.add_implicit_resolver(
    _BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))

MAX_FILE_CHARS = 1_000_000
"""Largest scenario text read, characters (the shipped files are about 2 000)."""
MAX_YAML_NODES = 100_000
"""Most values a document may hold once its aliases are expanded (the shipped files hold
about 150): a file of nested aliases (a "billion laughs" bomb) is rejected before it is
built."""


def _expanded_size(root: yaml.Node, limit: int) -> tuple[int, int]:
    """(values, nesting depth) of the document rooted at ``root`` with every alias expanded,
    the count stopped just past ``limit``; a recursive alias counts as past ``limit``."""
    memo: dict[int, tuple[int, int]] = {}
    active: set[int] = set()

    def count(node: yaml.Node) -> tuple[int, int]:
        key = id(node)
        if key in memo:
            return memo[key]
        if key in active:
            return limit + 1, 0
        total, depth = 1, 0
        if isinstance(node, (yaml.SequenceNode, yaml.MappingNode)):
            active.add(key)
            children = (node.value if isinstance(node, yaml.SequenceNode)
                        else [c for pair in node.value for c in pair])
            for child in children:
                n, d = count(child)
                total, depth = total + n, max(depth, d)
                if total > limit:
                    break
            active.discard(key)
        memo[key] = min(total, limit + 1), depth + 1
        return memo[key]

    return count(root)


def parse_yaml(text: str) -> Any:
    """Parse YAML text with the scenario loader's rules (duplicate keys rejected, ``1e-3``
    a number, at most :data:`MAX_YAML_NODES` values and :data:`MAX_YAML_DEPTH` levels with
    the aliases expanded).

    Raises:
        yaml.YAMLError: bad syntax, duplicate key, or too many expanded values.
    """
    loader = _StrictLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size, depth = _expanded_size(node, MAX_YAML_NODES)
        if size > MAX_YAML_NODES or depth > MAX_YAML_DEPTH:
            raise yaml.composer.ComposerError(
                None, None, f"the document holds more than {MAX_YAML_NODES} values or is "
                f"nested more than {MAX_YAML_DEPTH} levels deep once its aliases (*name) "
                f"are expanded, or an alias refers to itself; write the values out",
                node.start_mark)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def yaml_problem(err: yaml.YAMLError) -> tuple[str, str]:
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    where = "" if mark is None else f" at line {mark.line + 1}, column {mark.column + 1}"
    problem = getattr(err, "problem", None) or str(err)
    context = getattr(err, "context", None)
    detail = f"{context}: {problem}" if context else problem
    return YAML_KEY, f"invalid YAML{where}: {detail}"


# ---------------------------------------------------------------------------------------------
# pydantic errors -> (key path, message)


def _unwrap(tp: Any) -> Any:
    """Strip Annotated and Optional from a type annotation."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
            continue
        args = typing.get_args(tp)
        if args and type(None) in args and len(args) == 2:
            tp = next(a for a in args if a is not type(None))
            continue
        return tp


def _walk(loc: tuple[Any, ...]) -> tuple[list[str], Any]:
    """Dotted key path of a pydantic location and the schema type found there.

    The tag segments pydantic inserts for unions (the ``trajectory`` discriminator, the member
    of a union such as ``Vec2 | Vec3``) are dropped.
    """
    tp: Any = Scenario
    out: list[str] = []
    for part in loc:
        tp = _unwrap(tp)
        if isinstance(part, int):
            out.append(str(part))
            args = typing.get_args(tp)
            tp = args[0] if args else None
            continue
        union = typing.get_origin(tp) in (typing.Union, types.UnionType)
        members = typing.get_args(tp) if union else ()
        if members and part in TRAJECTORY_TYPES and TRAJECTORY_TYPES[part] in members:
            tp = TRAJECTORY_TYPES[part]
            continue
        if union:  # pydantic's tag of the union member tried (e.g. 'tuple[...]'): not a key
            tp = None
            continue
        out.append(str(part))
        if isinstance(tp, type) and issubclass(tp, BaseModel) and part in tp.model_fields:
            tp = tp.model_fields[part].annotation
        else:
            tp = None
    return out, tp


def _fields_of(tp: Any) -> list[str]:
    tp = _unwrap(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return list(tp.model_fields)
    return []


def _bounded_repr(value: Any, budget: int) -> str:
    """repr() of ``value``, stopped once about ``budget`` characters are written (never
    renders more of a large nested value than is shown)."""
    out: list[str] = []
    used = 0

    def put(text: str) -> bool:
        nonlocal used
        out.append(text[: max(budget - used, 0) + 1])
        used += len(text)
        return used <= budget

    def walk(v: Any) -> bool:
        if isinstance(v, dict):
            if not put("{"):
                return False
            for i, (k, x) in enumerate(v.items()):
                if not (put(", " if i else "") and walk(k) and put(": ") and walk(x)):
                    return False
            return put("}")
        if isinstance(v, (list, tuple)):
            o, c = ("[", "]") if isinstance(v, list) else ("(", ",)" if len(v) == 1 else ")")
            if not put(o):
                return False
            for i, x in enumerate(v):
                if not (put(", " if i else "") and walk(x)):
                    return False
            return put(c)
        if isinstance(v, str) and len(v) > budget:
            return put(repr(v[: budget + 1]))
        return put(repr(v))

    walk(value)
    return "".join(out)


def _short(value: Any, limit: int = 80) -> str:
    text = _bounded_repr(value, limit)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _join(parts: list[str]) -> str:
    return ".".join(p for p in parts if p != "") or ROOT_KEY


def _convert(err: ValidationError) -> list[tuple[str, str]]:
    problems: list[tuple[str, str]] = []
    for e in err.errors(include_url=False):
        loc = tuple(e["loc"])
        kind = e["type"]
        ctx = e.get("ctx") or {}
        value = e.get("input")
        if kind == "scenario_problems":
            parts, _ = _walk(loc)
            for rel, msg in ctx["problems"]:
                problems.append((_join(parts + (rel.split(".") if rel else [])), msg))
            continue
        if kind == "extra_forbidden":
            parts, parent = _walk(loc[:-1])
            key = str(loc[-1])
            allowed = _fields_of(parent)
            hint = difflib.get_close_matches(key, allowed, n=1)
            msg = f"unknown key {key!r} (value {_short(value)})"
            if hint:
                msg += f"; did you mean {hint[0]!r}?"
            if allowed:
                msg += f"; allowed keys: {', '.join(allowed)}"
            problems.append((_join(parts + [key]), msg))
            continue
        parts, here = _walk(loc)
        if kind == "missing":
            problems.append((_join(parts), "required key is missing"))
        elif kind in ("union_tag_invalid", "union_tag_not_found"):
            tags = ", ".join(repr(t) for t in TRAJECTORY_TYPES)
            got = "missing" if kind == "union_tag_not_found" else _short(ctx.get("tag"))
            problems.append((_join(parts + ["type"]),
                             f"trajectory type is {got}; allowed types: {tags}"))
        elif kind in ("model_type", "model_attributes_type", "dict_type"):
            keys = _fields_of(here)
            what = f" with keys {', '.join(keys)}" if keys else ""
            problems.append((_join(parts), f"expected a mapping{what}, got {_short(value)}"))
        else:
            problems.append((_join(parts), f"{e['msg']}; got {_short(value)}"))
    return problems


# ---------------------------------------------------------------------------------------------
# library parameter errors -> key paths

_TRAJ_FIELDS = {"grasp_time_s": "payload.grasp_time_s", "lift_m": "payload"}
"""Path fields that are not the trajectory section's own keys (every other field of a path is
named as its ``trajectory.<key>``)."""
_MODEL_FIELDS = ("uav_mass_kg", "uav_inertia_kgm2", "mount_x_m", "mount_z_m", "gravity_mps2",
                 "links")


def _parameter_key(field: str) -> str:
    """Scenario key path of a :class:`ParameterError` field of the library."""
    m = re.fullmatch(r"links\[(\d+)\](?:\.(\w+))?", field)
    if m:
        return "model.links." + m.group(1) + (f".{m.group(2)}" if m.group(2) else "")
    if field in _MODEL_FIELDS:
        return f"model.{field}"
    head, _, tail = field.partition(".")
    if head in ("line", "circle", "load_picking"):
        return _TRAJ_FIELDS.get(tail, f"trajectory.{tail}")
    if head == "simulation":
        return f"validation.{tail}"
    if field == "initial_q":
        return "initial.q_rad"
    return field


def _parameter_problem(err: ParameterError) -> tuple[str, str]:
    key = _parameter_key(err.field)
    msg = f"{_short(err.value)} is invalid: expected {err.allowed}"
    if key == "payload" and err.field.endswith("lift_m"):
        msg = (f"the support deflection m_c g / k_S = {_short(err.value)} m is too large for "
               f"the return leg: expected {err.allowed}; lower payload.mass_kg or raise "
               f"payload.spring_stiffness_N_per_m")
    elif key != err.field:
        msg += f" (library field {err.field})"
    return key, msg


def _memo_key(s: Scenario) -> str:
    """What the robot and start checks of ``s`` depend on: its model and initial sections
    (and the folder relative URDF paths are read from)."""
    return "\n".join([s.model.model_dump_json(), s.initial.model_dump_json(),
                      str(s._base_dir)])


def _library_problems(s: Scenario, memo: dict | None = None) -> list[tuple[str, str]]:
    """Build every library object once (robot model, simulated robot, initial coordinates,
    path, options), so that what the library rejects is reported now; the robot and its
    start once per distinct (model, initial) in ``memo`` (shared by a sweep's cases)."""
    from uamqp.scenarios.mismatch import simulated_robot

    problems: list[tuple[str, str]] = []
    for build in (s.hover_params, s.payload_params, s.plan_options, s.simulation_settings,
                  s.exact_options):
        try:
            build()
        except ParameterError as e:
            problems.append(_parameter_problem(e))
    key = _memo_key(s)
    robot, robot_problems = memo[key] if memo and key in memo else _robot_and_start(s)
    if memo is not None:
        memo[key] = (robot, robot_problems)
    if robot_problems:
        return problems + robot_problems
    more = _library_errors(lambda: (simulated_robot(s, robot),
                                    s.build_trajectory(np.zeros(3))))
    if more:
        return problems + more
    return problems + _method_problems(s, robot.n)


def _robot_and_start(s: Scenario) -> tuple[Any, list[tuple[str, str]]]:
    """(the robot or None, the problems of building it and its initial coordinates)."""
    out: list = []
    problems = _library_errors(lambda: (out.append(s.build_robot()), s.initial_theta(out[0])))
    return (out[0] if out and not problems else None), problems


def _library_errors(build: Any) -> list[tuple[str, str]]:
    """The problem ``build()`` raises (ModelError, ParameterError, ConfigurationError)."""
    from uamqp.errors import ModelError

    try:
        build()
    except ModelError as e:
        return [(e.field, e.detail)]
    except ParameterError as e:
        return [_parameter_problem(e)]
    except ConfigurationError as e:
        where, _, msg = str(e).partition(": ")
        return [(where if where.startswith("initial") else "initial", msg or str(e))]
    return []


def _method_problems(s: Scenario, n: int) -> list[tuple[str, str]]:
    """``method.options`` the method does not take or whose values are invalid for an
    ``n``-DOF arm, and a ``validation.mode`` it does not model."""
    from uamqp.methods import check_method_mode, check_method_options

    problems: list[tuple[str, str]] = []
    for check in (lambda: check_method_options(s.method.name, s.method.options, n),
                  lambda: check_method_mode(s.method.name, s.validation.mode)):
        try:
            check()
        except ParameterError as e:
            problems.append(_parameter_problem(e))
    return problems


# ---------------------------------------------------------------------------------------------
# entry point


_NAME = re.compile(r"[\w.~-]*(/[\w.~-]+)+|[\w.~-]+\.ya?ml")
"""A one-word string with a '/' or a .yaml suffix: a file path or a shipped scenario name."""


def _read(path_or_text: str | Path, source: str | None) -> tuple[str, str]:
    if isinstance(path_or_text, str) and _NAME.fullmatch(path_or_text):
        from uamqp.scenarios.shipped import resolve_scenario  # a path or a shipped name

        path_or_text = resolve_scenario(path_or_text)
    if isinstance(path_or_text, Path):
        name = source or str(path_or_text)
        try:
            with open(path_or_text, encoding="utf-8") as fh:
                return fh.read(MAX_FILE_CHARS + 1), name
        except (OSError, UnicodeDecodeError) as e:
            raise ScenarioError(name, [(FILE_KEY, f"cannot read {str(path_or_text)!r}: {e}")]
                                ) from e
    if isinstance(path_or_text, str):
        return path_or_text, source or "<string>"
    raise TypeError(f"load_scenario expects a pathlib.Path or YAML text, got "
                    f"{type(path_or_text).__name__}")


def _method_problem(data: dict[Any, Any], methods: Collection[str]) -> tuple[str, str] | None:
    method = data.get("method")
    if not isinstance(method, dict):
        return None
    name = method.get("name")
    if not isinstance(name, str) or not name or name in methods:
        return None
    allowed = sorted(methods)
    hint = difflib.get_close_matches(name, allowed, n=1)
    msg = f"unknown method {name!r}; allowed: {', '.join(allowed) or '(none registered)'}"
    if hint:
        msg += f" (did you mean {hint[0]!r}?)"
    return "method.name", msg


def load_scenario(path_or_text: str | Path, *, methods: Collection[str] | None = None,
                  source: str | None = None) -> Scenario:
    """Read and validate one scenario.

    Args:
        path_or_text: a :class:`pathlib.Path` to a YAML file; a one-word ``str`` with a
            ``/`` or ending ``.yaml`` is a file path or a shipped scenario's name
            (``"paper/s6_egj_line"``, :func:`uamqp.scenarios.shipped.shipped_names`); any
            other ``str`` is YAML text.
        methods: the registered IK method names; if given, ``method.name`` must be one of them.
        source: name used in error messages (default: the path, or ``"<string>"``).

    Raises:
        ScenarioError: listing every problem found, each with its dotted key path.
    """
    text, name = _read(path_or_text, source)
    if len(text) > MAX_FILE_CHARS:
        raise ScenarioError(name, [(FILE_KEY, f"the file has {len(text)} characters; a "
                                    f"scenario may have at most {MAX_FILE_CHARS}")])
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as e:
        raise ScenarioError(name, [yaml_problem(e)]) from e
    if not isinstance(data, dict):
        got = "an empty document" if data is None else f"a {type(data).__name__} {_short(data)}"
        hint = "" if not isinstance(data, str) else " (to load a file, pass a pathlib.Path)"
        raise ScenarioError(name, [(ROOT_KEY, f"the top level must be a mapping of sections "
                                    f"(name, initial, trajectory, method, ...), got {got}{hint}")])
    bad_keys = [k for k in data if not isinstance(k, str)]
    if bad_keys:
        raise ScenarioError(name, [(ROOT_KEY, f"section names must be strings, got {bad_keys!r}")])

    base_dir = str(Path(name).resolve().parent) if isinstance(path_or_text, Path) else None
    scenario, problems = check_scenario_data(data, base_dir=base_dir, methods=methods)
    if problems or scenario is None:
        raise ScenarioError(name, problems)
    return scenario


def check_scenario_data(data: dict[str, Any], *, base_dir: str | None = None,
                        methods: Collection[str] | None = None, memo: dict | None = None
                        ) -> tuple[Scenario | None, list[tuple[str, str]]]:
    """Validate one scenario given as its parsed mapping (what :func:`load_scenario` does
    after reading the YAML): the scenario (None if the schema rejects it) and every problem
    found, as ``(dotted key path, message)`` pairs; ``base_dir`` is the folder relative
    paths (URDFs) are relative to. ``memo`` (a dict shared by the cases of a sweep) keeps
    the robot and start checks of each distinct model and initial section."""
    problems: list[tuple[str, str]] = []
    if methods is not None:
        p = _method_problem(data, methods)
        if p is not None:
            problems.append(p)
    try:
        scenario = Scenario.model_validate(data, context={"base_dir": base_dir})
    except ValidationError as e:
        return None, problems + _convert(e)
    problems.extend(_library_problems(scenario, memo))
    return scenario, problems


__all__ = ["Scenario", "check_scenario_data", "load_scenario"]
