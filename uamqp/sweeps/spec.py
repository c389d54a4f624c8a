"""A sweep file: a base scenario, fixed changes (``set``) and the ``axes`` to vary, expanded
into cases that are each validated like a scenario file before any case runs.

An axis maps a dotted scenario field (``model.links.1.mass_kg``, ``method.name``,
``validation.model.ee_payload_kg``, ``hover_pid.phi.kp``) to its values: a list, a range
``{start, stop, num}`` (``num`` evenly spaced values, both ends included, rounded to 12
significant digits so that 0.15 is 0.15) or a distribution
``{distribution: uniform, low, high}`` / ``{distribution: normal, mean, std}``. The list and
range axes form a grid (the first axis varies slowest); with distribution axes every grid
point is run with the same ``samples`` random draws (numpy ``default_rng(seed)``, one
stream in axis order), so the methods are compared on identical model errors.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import Field, JsonValue, ValidationError

from uamqp.errors import ScenarioError
from uamqp.method_names import known_method_names
from uamqp.scenarios import load_scenario
from uamqp.scenarios.loader import check_scenario_data, parse_yaml, yaml_problem
from uamqp.scenarios.schema import Scenario
from uamqp.scenarios.shipped import resolve_scenario
from uamqp.scenarios.values import Int
from uamqp.scenarios.values import Spec as _Spec

MAX_CASES = 20_000
"""Most cases of one sweep (grid points times samples); validating them all takes up to about
a minute (docs/sweeps.md, "Limits")."""
MAX_PROBLEMS = 20
"""Most problems listed in one error (the rest are counted)."""
DEFAULT_FIGURES = ("max_ee_error_m", "max_reaction_torque_Nm")
"""Figures of interest plotted by default (summary.json keys)."""


class PlotSpec(_Spec):
    """What the sweep's figures show: ``figures`` (summary keys) against the axis ``x``
    (default: the first numeric grid axis), one line per combination of the other grid
    axes; ``log_y`` a log scale where every value is > 0."""

    figures: Annotated[tuple[Annotated[str, Field(min_length=1)], ...],
                       Field(min_length=1, max_length=10)] = DEFAULT_FIGURES
    x: Annotated[str, Field(min_length=1)] | None = None
    log_y: bool = True


class SweepSpec(_Spec):
    """The sweep file (module docstring)."""

    name: Annotated[str, Field(pattern=r"^[a-z0-9_-]+$")]
    description: str = ""
    base: Annotated[str, Field(min_length=1)]
    set: dict[str, JsonValue] = Field(default_factory=dict)
    axes: Annotated[dict[str, JsonValue], Field(min_length=1, max_length=10)]
    samples: Annotated[Int, Field(ge=1, le=MAX_CASES)] | None = None
    seed: Annotated[Int, Field(ge=0, le=2**63 - 1)] = 0
    plot: PlotSpec = Field(default_factory=PlotSpec)
    case_plots: bool = False
    case_trajectories: bool = False


@dataclass(frozen=True)
class Axis:
    """One parsed axis: grid ``values`` (list or range) or a ``distribution`` with its
    parameters (uniform: low, high; normal: mean, std)."""

    key: str
    kind: Literal["list", "range", "uniform", "normal"]
    values: tuple[Any, ...] = ()
    params: tuple[float, float] = (0.0, 0.0)

    @property
    def random(self) -> bool:
        return self.kind in ("uniform", "normal")

    def describe(self) -> Any:
        """The axis as written (JSON types), for sweep.json."""
        if self.random:
            a, b = ("low", "high") if self.kind == "uniform" else ("mean", "std")
            return {"distribution": self.kind, a: self.params[0], b: self.params[1]}
        return list(self.values)


@dataclass
class Case:
    """One case: its ordinal, the swept values by axis key, the Monte Carlo sample index
    (None without distribution axes) and the validated scenario."""

    index: int
    values: dict[str, Any]
    sample: int | None
    scenario: Scenario

    @property
    def digest(self) -> str:
        return self.scenario.digest()


@dataclass
class Sweep:
    """A loaded sweep: the file's spec, where it was read, the base scenario's path and the
    cases (all valid)."""

    spec: SweepSpec
    path: Path
    base_path: Path
    base: Scenario
    axes: list[Axis]
    cases: list[Case] = field(default_factory=list)

    @property
    def grid_axes(self) -> list[Axis]:
        return [a for a in self.axes if not a.random]

    @property
    def random_axes(self) -> list[Axis]:
        return [a for a in self.axes if a.random]


_DIST_KEYS = {"uniform": ("low", "high"), "normal": ("mean", "std")}


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def parse_axis(key: str, value: Any) -> tuple[Axis | None, list[tuple[str, str]]]:
    """One ``axes`` entry: the :class:`Axis`, or None and its problems (``axes.<key>``)."""
    where = f"axes.{key}"
    bad = [p for p in key.split(".") if not p]
    if bad or not key:
        return None, [(where, f"{key!r} is not a dotted scenario field such as "
                       "model.links.1.mass_kg")]
    if isinstance(value, list):
        if not value:
            return None, [(where, "an empty list: give one or more values")]
        return Axis(key, "list", tuple(value)), []
    if not isinstance(value, dict):
        return None, [(where, f"{value!r}: expected a list of values, a range {{start, stop, "
                       "num}} or a distribution {distribution: uniform|normal, ...}")]
    if "distribution" in value:
        return _parse_distribution(key, value)
    need = {"start", "stop", "num"}
    if set(value) != need:
        return None, [(where, f"keys {sorted(value)}: a range has exactly start, stop, num "
                       "(a distribution has 'distribution')")]
    start, stop, num = value["start"], value["stop"], value["num"]
    if not (_number(start) and _number(stop)):
        return None, [(where, f"start = {start!r}, stop = {stop!r}: finite numbers")]
    if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_CASES:
        return None, [(f"{where}.num", f"{num!r}: an integer in 1 .. {MAX_CASES}")]
    vals = (float(start),) if num == 1 else tuple(
        float(f"{x:.12g}") for x in np.linspace(start, stop, num))
    return Axis(key, "range", vals), []


def _parse_distribution(key: str, value: dict[str, Any]
                        ) -> tuple[Axis | None, list[tuple[str, str]]]:
    where = f"axes.{key}"
    kind = value["distribution"]
    if kind not in _DIST_KEYS:
        return None, [(f"{where}.distribution", f"{kind!r}: allowed uniform, normal")]
    a, b = _DIST_KEYS[kind]
    if set(value) != {"distribution", a, b}:
        return None, [(where, f"keys {sorted(value)}: a {kind} distribution has exactly "
                       f"distribution, {a}, {b}")]
    x, y = value[a], value[b]
    if not (_number(x) and _number(y)):
        return None, [(where, f"{a} = {x!r}, {b} = {y!r}: finite numbers")]
    if kind == "uniform" and not x < y:
        return None, [(where, f"low = {x!r} must be < high = {y!r}")]
    if kind == "normal" and not y > 0:
        return None, [(f"{where}.std", f"{y!r}: a standard deviation > 0")]
    return Axis(key, kind, params=(float(x), float(y))), []


def set_path(data: dict[str, Any], key: str, value: Any) -> str | None:
    """Set the dotted field ``key`` of the scenario mapping ``data`` to ``value`` (mappings
    created on the way; list items by 0-based index). Returns a problem message or None."""
    parts = key.split(".")
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        here = ".".join(parts[:depth]) or "the scenario"
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                return f"{here} is a list of {len(node)} items: {part!r} is not an index 0 .. " \
                       f"{len(node) - 1}"
            idx: Any = int(part)
        elif isinstance(node, dict):
            idx = part
            if not last and node.get(part) is None:
                node[part] = {}
        else:
            return f"{here} is the value {node!r}, not a mapping with a field {part!r}"
        if last:
            node[idx] = value
        else:
            node = node[idx]
    return None


def _read_spec(path: Path) -> SweepSpec:
    name = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(name, [("<file>", f"cannot read {name!r}: {e}")]) from e
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as e:
        raise ScenarioError(name, [yaml_problem(e)]) from e
    if not isinstance(data, dict):
        raise ScenarioError(name, [("<root>", "the top level must be a mapping with name, "
                                    "base and axes")])
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as e:
        raise ScenarioError(name, _spec_problems(e)) from None


def _spec_problems(err: ValidationError) -> list[tuple[str, str]]:
    """(dotted key path, message) of the sweep file's schema errors."""
    out = []
    for e in err.errors(include_url=False):
        key = ".".join(str(p) for p in e["loc"]) or "<root>"
        if e["type"] == "extra_forbidden":
            allowed = ", ".join(SweepSpec.model_fields) if len(e["loc"]) == 1 else ""
            msg = f"unknown key {e['loc'][-1]!r}" + (f"; allowed keys: {allowed}" if allowed
                                                      else "")
        elif e["type"] == "missing":
            msg = "required key is missing"
        else:
            msg = f"{e['msg']}; got {e.get('input')!r}"[:300]
        out.append((key, msg))
    return out


def _resolve_base(spec: SweepSpec, path: Path) -> Path:
    """``base``: relative to the sweep file, absolute, or a shipped scenario name."""
    p = Path(spec.base).expanduser()
    cand = p if p.is_absolute() else path.resolve().parent / p
    if cand.is_file():
        return cand
    try:
        return resolve_scenario(spec.base)
    except ScenarioError as e:
        raise ScenarioError(str(path), [("base", f"{spec.base!r}: no such file relative to "
                                         f"the sweep file, and {e.problems[0][1]}")]) from None


def load_sweep(path: str | Path, progress: Callable[[int, int], None] | None = None
               ) -> Sweep:
    """Read a sweep file and build and validate every case.

    Raises:
        ScenarioError: every problem of the file, its base scenario or any case (dotted key
            paths: ``axes.<field>`` for a swept field, ``set.<field>``, ``base.<field>``).
    """
    path = Path(path)
    spec = _read_spec(path)
    base_path = _resolve_base(spec, path)
    base = load_scenario(base_path, methods=known_method_names())
    axes, problems = [], []
    for key, value in spec.axes.items():
        axis, p = parse_axis(key, value)
        problems += p
        if axis is not None:
            axes.append(axis)
    sweep = Sweep(spec, path, base_path, base, axes)
    if not problems:  # a bad axis may be the distribution the samples are for
        problems += _count_problems(sweep)
    if problems:
        raise ScenarioError(str(path), problems)
    sweep.cases = build_cases(sweep, progress)
    return sweep


def _count_problems(sweep: Sweep) -> list[tuple[str, str]]:
    spec, rnd = sweep.spec, sweep.random_axes
    if rnd and spec.samples is None:
        return [("samples", f"required with the distribution axes "
                 f"{', '.join(a.key for a in rnd)}: the number of random draws")]
    if spec.samples is not None and not rnd:
        return [("samples", "only used with a distribution axis; remove it (the list and "
                 "range axes form a grid)")]
    n = math.prod(len(a.values) for a in sweep.grid_axes) * (spec.samples or 1)
    if n > MAX_CASES:
        return [("axes", f"{n} cases: at most {MAX_CASES}")]
    return []


def _draws(sweep: Sweep) -> dict[str, list[float]]:
    """The random values of each distribution axis (``samples`` each), seeded."""
    rng = np.random.default_rng(sweep.spec.seed)
    n = sweep.spec.samples or 0
    out = {}
    for a in sweep.random_axes:
        x = (rng.uniform(a.params[0], a.params[1], n) if a.kind == "uniform"
             else rng.normal(a.params[0], a.params[1], n))
        out[a.key] = [float(v) for v in x]
    return out


def build_cases(sweep: Sweep, progress: Callable[[int, int], None] | None = None
                ) -> list[Case]:
    """Every case in order, validated (the robot and start of each distinct model once);
    raises one ScenarioError listing each problem once, with the number of cases that
    have it. ``progress(done, total)`` is called as cases are validated."""
    base_data = sweep.base.resolved()
    problems: list[tuple[str, str]] = []
    for key, value in sweep.spec.set.items():
        msg = set_path(base_data, key, value)
        if msg:
            problems.append((f"set.{key}", msg))
    draws = _draws(sweep)
    grid = list(itertools.product(*(a.values for a in sweep.grid_axes)))
    samples = range(sweep.spec.samples) if sweep.random_axes else [None]
    methods, base_dir = known_method_names(), sweep.base._base_dir
    cases: list[Case] = []
    seen: dict[str, int] = {}
    memo: dict = {}
    total = len(grid) * len(samples)
    for index, (point, k) in enumerate(itertools.product(grid, samples)):
        if progress is not None:
            progress(index, total)
        values = dict(zip((a.key for a in sweep.grid_axes), point))
        values.update({key: d[k] for key, d in draws.items()})
        values = {a.key: values[a.key] for a in sweep.axes}
        data = _copy_paths(base_data, values)
        for key, v in values.items():
            msg = set_path(data, key, v)
            if msg:
                problems.append((f"axes.{key}", msg))
        sc, p = check_scenario_data(data, base_dir=base_dir, methods=methods, memo=memo)
        problems += _case_problems(sweep, index, values, p, seen)
        if sc is not None and not p:
            cases.append(Case(index, values, k, sc))
    if progress is not None:
        progress(total, total)
    if problems:
        raise ScenarioError(str(sweep.path), _counted(problems, seen))
    return cases


def _copy_paths(data: dict[str, Any], keys: Any) -> dict[str, Any]:
    """A copy of the scenario mapping ``data`` that :func:`set_path` may change at ``keys``
    without touching ``data``: the containers along each key's path are copied, the rest is
    shared (a deep copy per case was most of a large sweep's validation time)."""
    out = dict(data)
    for key in keys:
        node: Any = out
        for part in key.split(".")[:-1]:
            if isinstance(node, dict) and isinstance(node.get(part), (dict, list)):
                slot: Any = part
            elif (isinstance(node, list) and part.isdigit() and int(part) < len(node)
                  and isinstance(node[int(part)], (dict, list))):
                slot = int(part)
            else:
                break
            node[slot] = copy.copy(node[slot])
            node = node[slot]
    return out


def _counted(problems: list[tuple[str, str]], seen: dict[str, int]) -> list[tuple[str, str]]:
    """The problems, at most :data:`MAX_PROBLEMS`, each with the number of cases that have
    it (``seen``: key path -> cases)."""
    shown = []
    for key, msg in problems[:MAX_PROBLEMS]:
        more = seen.get(key, 1) - 1
        shown.append((key, msg + (f"; and {more} more case{'s' * (more > 1)} with this "
                                  "problem" if more > 0 else "")))
    if len(problems) > MAX_PROBLEMS:
        shown.append(("...", f"{len(problems) - MAX_PROBLEMS} more problems not shown"))
    return shown


def _case_problems(sweep: Sweep, index: int, values: dict[str, Any],
                   problems: list[tuple[str, str]], seen: dict[str, int]
                   ) -> list[tuple[str, str]]:
    """A case's scenario problems with sweep key paths (``axes.<key>`` where a swept field
    is at fault, ``set.<key>`` for a fixed change, ``base.<key>`` otherwise), each key path
    once (the first case that shows it named; ``seen`` counts the cases per key path)."""
    out = []
    where = ", ".join(f"{k} = {v!r}" for k, v in values.items())
    for key, msg in problems:
        prefix = "base"
        for ax in values:
            if key == ax or key.startswith(ax + ".") or ax.startswith(key + "."):
                prefix = "axes"
                key = ax
                break
        else:
            for s in sweep.spec.set:
                if key == s or key.startswith(s + "."):
                    prefix, key = "set", s
                    break
        full = f"{prefix}.{key}"
        seen[full] = seen.get(full, 0) + 1
        if seen[full] > 1:
            continue
        out.append((full, f"{msg} (case {index}: {where})"))
    return out
