import os

import numpy as np
import pytest
from hypothesis import settings

from uamqp.model import UamParams, build_uam_model

# Property tests draw the same examples on every run (CI must not pass or fail by chance);
# widen the search offline with HYPOTHESIS_PROFILE=explore.
settings.register_profile("deterministic", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=1000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.fixture(params=[2, 3, 4], ids=lambda n: f"n{n}")
def uam_n(request):
    return build_uam_model(UamParams.table1(request.param))


@pytest.fixture
def rng():
    return np.random.default_rng(20221130)
