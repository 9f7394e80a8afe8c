"""Pytest fixtures for tests of plans and whole-body motions (a ``pytest11`` plugin).

Installing wholebody_cwc registers this module with pytest (entry point ``wholebody_cwc`` in
``pyproject.toml``); every test session then has these fixtures, each built once per session
on first use (nothing is imported or computed when no test asks for them):

* ``talos``, ``g1``: the registry humanoids (:meth:`Humanoid.from_name`);
* ``paper_flat_plan``: the paper's flat-ground experiment planned with eq. 23 and the paper's box
  regions (549 knots, Talos);
* ``flat_walk_plan``: a short Talos walk (3 steps of 0.2 m, 50 ms knots, paper box regions), the
  default CWC planner;
* ``flat_walk_motion``: that plan tracked by :func:`~wholebody_cwc.track_plan` (100 Hz).

Disable the plugin with ``pytest -p no:wholebody_cwc``.
"""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def talos():
    """The Talos humanoid (session-cached)."""
    from wholebody_cwc import Humanoid

    return Humanoid.from_name("talos")


@pytest.fixture(scope="session")
def g1():
    """The Unitree G1 humanoid (session-cached)."""
    from wholebody_cwc import Humanoid

    return Humanoid.from_name("g1")


@pytest.fixture(scope="session")
def paper_flat_plan():
    """The paper's flat-ground CWC plan (eq. 23, paper box regions; session-cached)."""
    from wholebody_cwc import BoundaryConditions, CwcPlanner, get_scenario

    scenario = get_scenario("paper-flat")
    robot = scenario.robot
    planner = CwcPlanner(scenario.schedule, robot.mass, robot.name, regions="paper-box",
                         nominal_com_height=robot.nominal_com_height, objective="paper")
    return planner.plan(BoundaryConditions(initial_com=scenario.initial_com))


@pytest.fixture(scope="session")
def flat_walk_plan(talos):
    """A short flat Talos walk planned as ``walk`` does (session-cached).

    The default CWC planner with the walk's weights and one momentum-consistent re-plan
    (:func:`~wholebody_cwc.momentum_consistent_plan`), so its k_G is one the body makes.
    """
    from wholebody_cwc import (
        BoundaryConditions,
        ContactSchedule,
        CwcPlanner,
        GaitTiming,
        momentum_consistent_plan,
    )
    from wholebody_cwc.planning.scenarios import flat_walk_footsteps
    from wholebody_cwc.walk import walk_plan_weights

    timing = GaitTiming(dt=0.05, initial_double_support=0.6, single_support=0.5,
                        double_support=0.2, final_double_support=0.6)
    left, right, steps = flat_walk_footsteps(talos, 3, 0.2)
    schedule = ContactSchedule.from_footsteps(left, right, steps, timing)
    planner = CwcPlanner(schedule, talos.mass, talos.name, regions="paper-box",
                         nominal_com_height=talos.nominal_com_height)
    weights, replan_weights = walk_plan_weights()
    boundary = BoundaryConditions(initial_com=talos.nominal_com)
    return momentum_consistent_plan(planner, talos, boundary, weights,
                                    replan_weights=replan_weights)


@pytest.fixture(scope="session")
def flat_walk_motion(talos, flat_walk_plan):
    """``flat_walk_plan`` tracked by the whole-body tracker at 100 Hz (session-cached)."""
    from wholebody_cwc.wholebody.tracker import track_plan

    return track_plan(talos, flat_walk_plan, progress=False)
