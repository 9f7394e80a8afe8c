import numpy as np
import pytest

from wholebody_cwc import BoundaryConditions, ContactSchedule, CwcPlanner, GaitTiming
from wholebody_cwc.planning.scenarios import flat_walk_footsteps

#: Timing of the planner tests' walks [s].
TIMING = GaitTiming(
    dt=0.05,
    initial_double_support=0.6,
    single_support=0.5,
    double_support=0.2,
    final_double_support=0.6,
)


# The session fixtures ``talos`` and ``g1`` (and ``paper_flat_plan``, ``flat_walk_plan``,
# ``flat_walk_motion``) come from the package's own pytest plugin, wholebody_cwc.pytest_plugin
# (a pytest11 entry point, active whenever the package is installed): one definition serves the
# users' suites and this one, so the names cannot drift apart or shadow each other.


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20161115)


def walk_planner(robot, left, right, steps, timing=TIMING, **options):
    """(planner, boundary) of ``robot`` walking ``steps`` from its soles ``left`` / ``right``.

    The footsteps are timed by ``timing``; ``options`` go to :class:`CwcPlanner` (e.g.
    ``regions``); the walk starts at the robot's nominal CoM.
    """
    schedule = ContactSchedule.from_footsteps(left, right, steps, timing)
    planner = CwcPlanner(
        schedule, robot.mass, robot.name, nominal_com_height=robot.nominal_com_height, **options
    )
    return planner, BoundaryConditions(initial_com=robot.nominal_com)


@pytest.fixture(scope="module")
def walk(talos):
    """(planner, boundary) of a 3-step flat Talos walk with the paper's box regions."""
    return walk_planner(talos, *flat_walk_footsteps(talos, 3, 0.2), regions="paper-box")
