"""wholebody_cwc.testing and its pytest plugin: pass on good plans and motions, fail naming the
first bad knot or sample on corrupted ones."""

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wholebody_cwc import WholeBodyMotion
from wholebody_cwc.testing import (
    assert_motion_feasible,
    assert_motion_follows,
    assert_plan_consistent,
)

ROOT = Path(__file__).resolve().parent.parent


def test_a_good_plan_passes(flat_walk_plan, paper_flat_plan):
    assert_plan_consistent(flat_walk_plan)
    assert_plan_consistent(paper_flat_plan)


@pytest.mark.parametrize(
    ("field", "knot", "change", "message", "named"),
    [
        ("r", 17, np.array([0.0, 0.01, 0.0]), "eq. 11 position residual", 17),
        ("rd", 9, np.array([0.02, 0.0, 0.0]), "eq. 11 velocity residual", 9),
        ("k_O_dot", 30, np.array([0.0, 0.0, 5.0]), "eq. 11 momentum residual", 30),
        ("margin", 5, 10.0, "reported margin above", 5),
        ("s", 12, -50.0, "above its bound s (eq. 18)", 12),
    ],
)
def test_a_corrupted_plan_fails_at_the_knot(flat_walk_plan, field, knot, change, message, named):
    plan = copy.deepcopy(flat_walk_plan)
    getattr(plan, field)[knot] += change
    with pytest.raises(AssertionError) as info:
        assert_plan_consistent(plan)
    line = next(line for line in str(info.value).splitlines() if message in line)
    assert f": knot {named} (t = {flat_walk_plan.t[named]:.3f} s)" in line


def test_a_wrench_outside_its_cone_and_a_com_outside_its_region_fail(flat_walk_plan):
    plan = copy.deepcopy(flat_walk_plan)
    plan.rdd[40] += [30.0, 0.0, 0.0]  # 3 g sideways: no foot can push that
    plan.margin[40] = -1e3
    with pytest.raises(AssertionError, match=r"outside its contact wrench cone .*: knot 40"):
        assert_plan_consistent(plan)
    plan = copy.deepcopy(flat_walk_plan)
    plan.r[-1] += [0.0, 0.0, 1.0]
    with pytest.raises(AssertionError) as info:
        assert_plan_consistent(plan)
    assert f"region: knot {plan.n_knots - 1}" in str(info.value)
    assert "boundary" in str(info.value) or plan.boundary.get("final_com") is None


def test_a_zmp_plan_is_consistent_but_for_eq_11(talos):
    from conftest import TIMING

    from wholebody_cwc import ContactSchedule
    from wholebody_cwc.planning.scenarios import flat_walk_footsteps
    from wholebody_cwc.planning.zmp_baseline import plan_zmp

    schedule = ContactSchedule.from_footsteps(*flat_walk_footsteps(talos, 3, 0.2), TIMING)
    plan = plan_zmp(schedule, talos.mass, talos.nominal_com_height, talos.name,
                    initial_com=talos.nominal_com)
    with pytest.raises(AssertionError, match="eq. 11 velocity residual"):
        assert_plan_consistent(plan)  # the closed-form LIPM at the knots is not eq. 11's
    assert_plan_consistent(plan, check_integration=False)


def test_the_motion_follows_and_is_feasible(talos, flat_walk_plan, flat_walk_motion):
    assert_motion_follows(flat_walk_plan, flat_walk_motion, talos, com_tol=1e-3)
    assert_motion_feasible(flat_walk_motion, flat_walk_plan, talos)


def test_a_corrupted_motion_fails_at_the_sample(talos, flat_walk_plan, flat_walk_motion):
    q = flat_walk_motion.q.copy()
    q[40:43, 0] += 0.01  # the whole robot 1 cm forward for three samples
    motion = WholeBodyMotion(flat_walk_motion.t, q, flat_walk_motion.v,
                             flat_walk_motion.joint_names, flat_walk_motion.robot)
    with pytest.raises(AssertionError) as info:
        assert_motion_follows(flat_walk_plan, motion, talos)
    text = str(info.value)
    assert "CoM away from the plan: sample 40" in text and "(3 samples fail)" in text
    assert "stance sole away from its foothold: sample 40" in text


def test_an_infeasible_motion_names_joint_and_sample(talos, flat_walk_plan, flat_walk_motion):
    dynamics = flat_walk_motion.dynamics(talos, flat_walk_plan)
    dynamics.torque_ratio[77, 5] = 1.5
    dynamics.margin[90] = -2.0
    with pytest.raises(AssertionError) as info:
        assert_motion_feasible(flat_walk_motion, flat_walk_plan, talos, dynamics=dynamics,
                               self_collision=False)
    text = str(info.value)
    assert "joint torque beyond its URDF limit, |value| / limit: sample 77" in text
    assert f"joint {dynamics.joint_names[5]}" in text
    assert "whole-body CWC margin not above 0 (floor - margin): sample 90" in text


def test_the_example_test_file_runs_with_the_plugin():
    """examples/test_my_walk.py, run by pytest as a user would (fixtures from the plugin)."""
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         str(ROOT / "examples" / "test_my_walk.py")],
        cwd=ROOT / "examples", capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "passed" in result.stdout
