import numpy as np
import pytest

import msvi  # noqa: F401


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
