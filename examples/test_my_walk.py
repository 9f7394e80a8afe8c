"""A user's own pytest file: a walk checked with wholebody_cwc.testing and the plugin's fixtures.

Run it with ``python -m pytest examples/test_my_walk.py``: the fixtures ``talos``,
``flat_walk_plan`` and ``flat_walk_motion`` come from the plugin that installing wholebody_cwc
registers (pytest11 entry point); nothing to import for them.
"""

import pytest

from wholebody_cwc.testing import (
    assert_motion_feasible,
    assert_motion_follows,
    assert_plan_consistent,
)


def test_plan_is_consistent(flat_walk_plan):
    assert_plan_consistent(flat_walk_plan)  # eq. 11, cones and margins, s, region, boundary


def test_motion_follows_plan(flat_walk_plan, flat_walk_motion, talos):
    assert_motion_follows(flat_walk_plan, flat_walk_motion, talos, com_tol=1e-3, sole_tol=1e-3)


def test_motion_is_feasible(flat_walk_plan, flat_walk_motion, talos):
    # torques, velocities, the motion's own CWC margin > 0, no self-collision
    assert_motion_feasible(flat_walk_motion, flat_walk_plan, talos)


def test_my_own_walk(talos):
    """Your own footsteps: plan, track, check."""
    from wholebody_cwc import BoundaryConditions, ContactSchedule, CwcPlanner, GaitTiming
    from wholebody_cwc.planning.scenarios import flat_walk_footsteps
    from wholebody_cwc.wholebody.tracker import track_plan

    left, right, steps = flat_walk_footsteps(talos, 2, 0.15)
    timing = GaitTiming(dt=0.05, initial_double_support=0.6, single_support=0.5,
                        double_support=0.2, final_double_support=0.6)
    schedule = ContactSchedule.from_footsteps(left, right, steps, timing)
    plan = CwcPlanner(schedule, talos.mass, talos.name, regions="paper-box",
                      nominal_com_height=talos.nominal_com_height).plan(
        BoundaryConditions(initial_com=talos.nominal_com))
    assert_plan_consistent(plan)
    motion = track_plan(talos, plan, progress=False)
    assert_motion_follows(plan, motion, talos)
    with pytest.raises(AssertionError, match="CoM away from the plan"):
        assert_motion_follows(plan, motion, talos, com_tol=1e-9)  # a bound no tracker meets


if __name__ == "__main__":
    raise SystemExit(pytest.main([__file__, "-q"]))
