"""Property (issue 17, item 6): a mutated URDF (values, tags, attributes) either loads as a
consistent model or raises a ModelError, within a time and memory bound; never anything
else, and never a model that silently lost a link's mass or inertia."""

from __future__ import annotations

import copy
import math
import resource
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uamqp.errors import ModelError
from uamqp.robot.urdf import load_urdf

FIXTURE = Path(__file__).parent / "data" / "urdf" / "uam_fixture.urdf"
TREE = ET.parse(FIXTURE)
N_ELEMENTS = sum(1 for _ in TREE.getroot().iter())
TIME_BOUND_S = 5.0  # per file; a valid one loads in a few milliseconds
MEMORY_BOUND_KB = 300 * 1024  # growth of the peak resident size per file

VALUES = ["nan", "inf", "-inf", "-1", "0", "-0", "1e308", "-4e-4", "", "abc", "1 2", "0 0 0",
          "1 0 0", "0 0 1 0", "nan 0 0", "1e-300", "3", "0.5", "1" * 400, "1e9 0 0",
          "revolute", "continuous", "prismatic", "fixed", "floating", "mimic", "tool"]
TAGS = ["inertial", "mass", "inertia", "origin", "axis", "limit", "mimic", "parent", "child",
        "link", "joint", "robot", "visual", "xacro:macro"]
ATTRS = ["name", "type", "value", "xyz", "rpy", "ixx", "ixy", "iyy", "izz", "lower", "upper",
         "velocity", "effort", "link", "joint", "multiplier"]

mutation = st.one_of(
    st.tuples(st.just("set"), st.integers(0, N_ELEMENTS - 1), st.sampled_from(ATTRS),
              st.sampled_from(VALUES)),
    st.tuples(st.just("drop_attr"), st.integers(0, N_ELEMENTS - 1), st.sampled_from(ATTRS),
              st.just("")),
    st.tuples(st.just("remove"), st.integers(1, N_ELEMENTS - 1), st.just(""), st.just("")),
    st.tuples(st.just("duplicate"), st.integers(1, N_ELEMENTS - 1), st.just(""), st.just("")),
    st.tuples(st.just("retag"), st.integers(1, N_ELEMENTS - 1), st.sampled_from(TAGS),
              st.just("")),
    st.tuples(st.just("add"), st.integers(0, N_ELEMENTS - 1), st.sampled_from(TAGS),
              st.sampled_from(VALUES)),
)


def mutate(ops: list[tuple[str, int, str, str]]) -> ET.ElementTree:
    tree = copy.deepcopy(TREE)
    for op, index, name, value in ops:
        elements = list(tree.getroot().iter())
        el = elements[index % len(elements)]
        parent = next((p for p in tree.getroot().iter() if el in list(p)), None)
        if op == "set":
            el.set(name, value)
        elif op == "drop_attr":
            el.attrib.pop(name, None)
        elif op == "remove" and parent is not None:
            parent.remove(el)
        elif op == "duplicate" and parent is not None:
            parent.insert(list(parent).index(el), copy.deepcopy(el))
        elif op == "retag" and parent is not None:
            el.tag = name.replace(":", "_")
        elif op == "add":
            ET.SubElement(el, name.replace(":", "_"), {"xyz": value, "value": value})
    return tree


def xml_masses(tree: ET.ElementTree) -> float:
    return sum(float(m.get("value")) for link in tree.getroot().findall("link")
               if (i := link.find("inertial")) is not None and (m := i.find("mass")) is not None)


def check_consistent(robot, tree: ET.ElementTree) -> None:
    """What a loaded model must be: every body finite with a physical inertia, the total
    mass that of the file's links, one coordinate per movable joint."""
    model = robot.model
    for inertia in model.inertias.tolist()[1:]:
        assert math.isfinite(inertia.mass) and inertia.mass >= 0
        assert np.all(np.isfinite(inertia.lever)) and np.all(np.isfinite(inertia.inertia))
        assert np.linalg.eigvalsh(inertia.inertia).min() >= -1e-9
    assert robot.total_mass_kg > 0
    assert math.isclose(robot.total_mass_kg, xml_masses(tree), rel_tol=1e-9, abs_tol=1e-12)
    movable = [j for j in tree.getroot().findall("joint")
               if j.get("type") in ("revolute", "continuous", "prismatic")]
    assert robot.n == len(movable) and robot.nv == 6 + robot.n


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.lists(mutation, min_size=1, max_size=3))
def test_a_mutated_urdf_loads_consistently_or_raises_model_error(ops):
    tree = mutate(ops)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "model.urdf"
        tree.write(path, encoding="unicode")
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t0 = time.perf_counter()
        try:
            robot = load_urdf(path, "tool")
        except ModelError as e:
            assert e.field in ("model.urdf", "model.ee_frame") and str(e)
            robot = None
        elapsed = time.perf_counter() - t0
        grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0
    assert elapsed < TIME_BOUND_S, f"{elapsed:.1f} s for {ops}"
    assert grown < MEMORY_BOUND_KB, f"{grown} kB for {ops}"
    if robot is not None:
        check_consistent(robot, tree)


def test_the_unmutated_fixture_is_consistent():
    check_consistent(load_urdf(FIXTURE, "tool"), TREE)
