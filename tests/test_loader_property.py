"""Property (issue 10): a mutated shipped scenario file either loads or raises the project's
own error, within a time and memory bound; never anything else."""

import time
import tracemalloc
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uamqp.errors import UamqpError
from uamqp.methods import known_method_names
from uamqp.scenarios import load_scenario
from uamqp.scenarios.shipped import shipped_files

FILES = shipped_files()
TEXTS = [p.read_text() for p in FILES]
METHODS = known_method_names()
TIME_BOUND_S = 10.0  # per file; a valid one loads in a few milliseconds
MEMORY_BOUND_B = 200 * 2**20  # peak Python allocations per file

SNIPPETS = ["&a", "*a", "<<: *a", "1e308", "-1e308", ".nan", ".inf", "~", "!!binary", "[", "]",
            "{", "}", ":", "- ", "\t", "\n", "'", '"', "#", "1e-3", "0x10", "yes", "null",
            "!!python/object:os.system", "%YAML 1.1", "---", "...", "a: &a [*a]", "é", "\x00",
            "[" * 60, "{a: " * 60]

leaves = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=20),
    st.sampled_from(["1e-3", "off", "hard", "line", "egj", "qp-proxqp", "closed", "free"]),
)
keys = st.one_of(st.text(max_size=8), st.integers(-3, 3), st.booleans(), st.none(),
                 st.sampled_from(["name", "q_rad", "type", "options", "links", "<<"]))
values = st.recursive(leaves, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=4)),
    max_leaves=12)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


def _at(node: Any, path: tuple) -> Any:
    for key in path:
        node = node[key]
    return node


@st.composite
def text_mutants(draw) -> str:
    """A shipped file with characters deleted, replaced or inserted (YAML-meaningful ones)."""
    text = draw(st.sampled_from(TEXTS))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        new = draw(st.one_of(st.sampled_from(SNIPPETS), st.text(max_size=6)))
        text = text[:i] + new + text[j:]
    return text


@st.composite
def value_mutants(draw) -> str:
    """A shipped file with one value anywhere in its tree replaced or deleted, or a key
    added to one of its mappings, dumped back to YAML."""
    data = yaml.safe_load(draw(st.sampled_from(TEXTS)))
    path = draw(st.sampled_from(_paths(data)[1:]))
    parent, key = _at(data, path[:-1]), path[-1]
    action = draw(st.sampled_from(["replace", "delete", "add"]))
    if action == "replace":
        parent[key] = draw(values)
    elif action == "delete":
        del parent[key]
    elif isinstance(parent[key], dict):
        parent[key][draw(keys)] = draw(values)
    else:
        parent[draw(keys) if isinstance(parent, dict) else key] = draw(values)
    return yaml.safe_dump(data, allow_unicode=True)


def _load_within_bounds(text: str) -> None:
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        load_scenario(text, methods=METHODS)
    except UamqpError:
        pass
    finally:
        elapsed = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert elapsed < TIME_BOUND_S, f"{elapsed:.1f} s"
    assert peak < MEMORY_BOUND_B, f"{peak / 2**20:.0f} MiB"


COMMON = settings(max_examples=60, deadline=TIME_BOUND_S * 1000, derandomize=True,
                  suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@COMMON
@given(text_mutants())
def test_text_mutants_load_or_raise_our_error(text):
    _load_within_bounds(text)


@COMMON
@given(value_mutants())
def test_value_mutants_load_or_raise_our_error(text):
    _load_within_bounds(text)


def test_the_shipped_files_themselves_load():
    assert len(FILES) >= 13
    for p in FILES:
        load_scenario(p, methods=METHODS)
