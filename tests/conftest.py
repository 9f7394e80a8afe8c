import numpy as np
import pytest

from wholebody_cwc import Humanoid


@pytest.fixture(scope="session")
def talos() -> Humanoid:
    return Humanoid.from_name("talos")


@pytest.fixture(scope="session")
def g1() -> Humanoid:
    return Humanoid.from_name("g1")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20161115)
