import os

import numpy as np
import pytest
from hypothesis import settings

from uamqp import kernel
from uamqp.robot import paper_robot
from uamqp.robot.table1 import UamParams

# Property tests draw the same examples on every run (CI must not pass or fail by chance);
# widen the search offline with HYPOTHESIS_PROFILE=explore.
settings.register_profile("deterministic", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=1000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.fixture(params=[2, 3, 4], ids=lambda n: f"n{n}")
def paper_n(request):
    """The Table 1 robot with n = 2, 3, 4 links on the planar base."""
    return paper_robot(UamParams.table1(request.param), "planar")


@pytest.fixture
def rng():
    return np.random.default_rng(20221130)


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if a run (the computation) starts: every module that imported
    ``run_scenario`` (the commands, imported here first so that none binds ``boom`` for
    good) calls ``boom``."""
    import importlib
    import sys

    import uamqp.runner
    from uamqp.cli.main import COMMANDS

    def boom(*a, **k):
        raise AssertionError("the computation started before its input and output were "
                             "checked")

    for name in COMMANDS:
        importlib.import_module(f"uamqp.cli.{name}")
    # ... and the pipeline modules they import after their checks
    for name in ("uamqp.reports.compare", "uamqp.reports.reproduction", "uamqp.reports.bench",
                 "uamqp.reports.spatial_report", "uamqp.reports.results", "uamqp.sweeps",
                 "uamqp.sweeps.execute"):
        importlib.import_module(name)
    real = uamqp.runner.run_scenario
    for name, mod in list(sys.modules.items()):
        if name.startswith("uamqp") and getattr(mod, "run_scenario", None) is real:
            monkeypatch.setattr(mod, "run_scenario", boom)


@pytest.fixture
def unlimited():
    """``unlimited(method)``: the method without its velocity-limit check, for the algebra of a
    step at random states (their rates are a linear-algebra answer, not a motion)."""
    from uamqp.core.result import RateCheck

    def strip(method):
        method.rate_check = RateCheck(np.full(method.n, np.inf), method.robot.arm_names)
        return method
    return strip


@pytest.fixture
def reference(monkeypatch):
    """A callable that builds objects of the numpy reference (the compiled kernel disabled
    while they are made: tests/test_kernel*.py)."""
    def build(factory, *args, **kw):
        with monkeypatch.context() as m:
            m.setattr(kernel, "COMPILED", None)
            return factory(*args, **kw)
    return build
