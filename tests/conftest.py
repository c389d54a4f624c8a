import numpy as np
import pytest

from uamqp.model import UamParams, build_uam_model


@pytest.fixture(params=[2, 3, 4], ids=lambda n: f"n{n}")
def uam_n(request):
    return build_uam_model(UamParams.table1(request.param))


@pytest.fixture
def rng():
    return np.random.default_rng(20221130)
