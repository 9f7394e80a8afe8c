import numpy as np
import pytest

from wholebody_cwc import BoundaryConditions, ContactSchedule, CwcPlanner, GaitTiming, Humanoid
from wholebody_cwc.scenarios import flat_walk_footsteps

#: Timing of the planner tests' walks [s].
TIMING = GaitTiming(
    dt=0.05,
    initial_double_support=0.6,
    single_support=0.5,
    double_support=0.2,
    final_double_support=0.6,
)


@pytest.fixture(scope="session")
def talos() -> Humanoid:
    return Humanoid.from_name("talos")


@pytest.fixture(scope="session")
def g1() -> Humanoid:
    return Humanoid.from_name("g1")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20161115)


@pytest.fixture(scope="module")
def walk(talos):
    """(planner, boundary) of a 3-step flat Talos walk with the paper's box regions."""
    left, right, steps = flat_walk_footsteps(talos, 3, 0.2)
    schedule = ContactSchedule.from_footsteps(left, right, steps, TIMING)
    planner = CwcPlanner(
        schedule,
        talos.mass,
        "talos",
        nominal_com_height=talos.nominal_com_height,
        regions="paper-box",
    )
    return planner, BoundaryConditions(initial_com=talos.nominal_com)
