"""Re-planning in the simulation loop: the settings, the new plan tracked, no exception escapes."""

import json
import math

import numpy as np
import pytest

from wholebody_cwc import physics_experiments as pe
from wholebody_cwc.exceptions import InvalidInputError
from wholebody_cwc.sim import Push, SimulationSettings, simulate
from wholebody_cwc.sim.reference import WalkReference
from wholebody_cwc.sim.replanning import LoopReplanner, Replanning
from wholebody_cwc.walk import walk_replanner


# ------------------------------------------------------------------------- settings
@pytest.mark.parametrize(("field", "value", "expected"), [
    ("rate", 0.0, "> 0"), ("rate", -20.0, "> 0"), ("rate", math.nan, "> 0"),
    ("com_threshold", 0.0, "> 0"), ("velocity_threshold", math.inf, "> 0"),
    ("min_interval", -0.01, ">= 0"), ("horizon", 0.0, "> 0"), ("horizon", "long", "> 0"),
])
def test_replanning_settings_reject_bad_values(field, value, expected):
    with pytest.raises(InvalidInputError) as error:
        Replanning(**{field: value})
    message = str(error.value)
    assert f"Replanning.{field} = {value!r}" in message and expected in message


def test_replanning_settings_reject_names_and_a_replanning_that_never_replans():
    with pytest.raises(InvalidInputError, match="terminal = 'final'.*nominal, capture"):
        Replanning(terminal="final")
    with pytest.raises(InvalidInputError, match="momentum_bound"):
        Replanning(momentum_bound="exact")
    with pytest.raises(InvalidInputError, match="never re-plans"):
        Replanning(rate=None, com_threshold=None, velocity_threshold=None)
    with pytest.raises(InvalidInputError, match="SimulationSettings.replanning"):
        SimulationSettings(replanning={"rate": 20})
    assert Replanning(rate=None).com_threshold == 0.02  # a detector alone is fine


# ------------------------------------------------------------------------- in the loop
@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """A prepared 2-step Talos flat walk (robust polytope CWC plan) and its re-planner."""
    folder = str(tmp_path_factory.mktemp("cases") / "talos-flat-cwc")
    pe.prepare_case("talos", "flat", "cwc-polytope-robust", 2, folder)
    humanoid, plan, motion, boxes, dynamics = pe._load_case(folder)
    replanner = pe._replanner(folder, "flat", 2, "cwc-polytope-robust")
    return folder, humanoid, plan, motion, boxes, dynamics, replanner


def test_simulate_with_replanning_needs_the_plans_replanner(case):
    _, humanoid, plan, motion, boxes, dynamics, _ = case
    settings = SimulationSettings(replanning=Replanning(), duration=0.1)
    with pytest.raises(InvalidInputError, match="replanner=walk_replanner"):
        simulate(humanoid, plan, motion, boxes, dynamics, settings)
    with pytest.raises(InvalidInputError, match="knots"):
        walk_replanner(humanoid, plan, "flat", 3)  # not the plan's walk


def test_the_new_plans_centroidal_references_replace_the_nominals(case):
    """A re-plan from a kicked state: the CoM references are the new plan's, the rest stays."""
    _, humanoid, plan, motion, _, dynamics, replanner = case
    reference = WalkReference(humanoid, plan, motion, dynamics)
    loop = LoopReplanner(replanner, Replanning(), humanoid, plan)
    t = 1.9  # mid single support, a knot time
    j = int(np.argmin(np.abs(motion.t - t)))
    q, v = motion.q[j].copy(), motion.v[j].copy()
    v[:3] += np.array([0.0, 0.3, 0.0])  # a kick of the base [m/s] (base axes)
    nominal = reference.at(t)
    sample = reference.at(t)
    record = loop.step(t, q, v, sample)
    assert record.reason == "rate" and record.status == "solved", record
    assert record.horizon_knots == 65 and record.iterations > 0 and record.wall_time_s > 0
    com, velocity, momentum = loop.measure(q, v)
    new = loop.plan.at(t)
    np.testing.assert_allclose(sample.com, new["r"], atol=1e-12)
    np.testing.assert_allclose(sample.com_velocity, new["rd"], atol=1e-12)
    np.testing.assert_allclose(sample.k_g, new["k_G"], atol=1e-12)
    # the plan starts from the measured state (t is a knot: pinned exactly)
    np.testing.assert_allclose(sample.com, com, atol=1e-6)
    np.testing.assert_allclose(sample.com_velocity, velocity, atol=1e-5)
    assert np.linalg.norm(sample.com_velocity - nominal.com_velocity) > 0.1
    # the whole-body references are the motion's
    for name in ("sole_position", "sole_rotation", "joint_q", "torso_rotation", "tau"):
        np.testing.assert_array_equal(getattr(sample, name), getattr(nominal, name))
    # a non-finite measured state is recorded as an error, the previous plan kept
    previous = loop.plan
    v[0] = np.nan
    record = loop.step(t + 0.05, q, v, sample)
    assert record.status == "error" and "InvalidInputError" in record.message
    assert loop.plan is previous and loop.summary()["infeasible"] == 1


def test_a_short_walk_replans_at_a_fixed_rate(case, tmp_path):
    _, humanoid, plan, motion, boxes, dynamics, replanner = case
    settings = SimulationSettings(
        replanning=Replanning(rate=20.0, com_threshold=None, velocity_threshold=None),
        duration=0.3)
    result = simulate(humanoid, plan, motion, boxes, dynamics, settings, replanner=replanner)
    stats = result.metrics["replan"]
    assert stats["count"] == 7  # t = 0, 0.05, ..., 0.3 s
    assert stats["reasons"] == {"rate": 7, "disturbance": 0}
    assert stats["status_counts"]["solved"] == 7 and stats["infeasible"] == 0
    assert [r["t"] for r in stats["records"]] == pytest.approx([0.05 * k for k in range(7)])
    assert 0 < stats["median_s"] <= stats["max_s"]
    assert not result.fell and result.metrics["com_deviation_max_m"] < 0.005
    result.save(tmp_path / "sim.npz", tmp_path / "sim.json")
    saved = json.loads((tmp_path / "sim.json").read_text())
    assert saved["replan"]["count"] == 7
    assert saved["settings"]["replanning"]["rate"] == 20.0


def test_a_huge_push_is_counted_infeasible_and_does_not_raise(case):
    _, humanoid, plan, motion, boxes, dynamics, replanner = case
    settings = SimulationSettings(
        pushes=(Push(1.9, (0.0, 300.0, 0.0)),), duration=2.05, settle_time=0.0,
        # the detector alone, at most every 50 ms: re-plans after the push only
        replanning=Replanning(rate=None, min_interval=0.05))
    result = simulate(humanoid, plan, motion, boxes, dynamics, settings, replanner=replanner)
    stats = result.metrics["replan"]
    assert stats["count"] >= 1 and stats["reasons"]["rate"] == 0
    assert stats["infeasible"] >= 1, stats["status_counts"]
    assert stats["status_counts"]["error"] == 0
    assert result.fell


# ------------------------------------------------------------------------- --controller
def test_the_controller_option_makes_keyed_tasks_and_rows(case, tmp_path):
    from wholebody_cwc.cli import build_parser

    quick = pe.ExperimentConfig.quick()
    assert quick.controllers == ("open-loop", "replan")
    _, tasks = pe.experiment_tasks("push", quick, tmp_path)
    keys = [task.key for task in tasks]
    assert len(set(keys)) == len(keys) == 4 * 8 + 2 * 8  # no re-planning of the ZMP plans
    replan = [task for task in tasks if task.params["controller"] == "replan"]
    assert {task.params["planner"] for task in replan} == {"cwc-polytope-robust"}
    assert all("-replan-" in task.key for task in replan)
    assert pe.ExperimentConfig().controllers == ("open-loop",)  # the default stays open loop
    with pytest.raises(InvalidInputError, match="controller"):
        pe.ExperimentConfig(controllers=("mpc",))
    args = build_parser().parse_args(["experiment", "push", "--controller", "all", "--out", "x"])
    assert args.controller == "all"
    # one re-planning push in physics (the detector alone: a few re-plans), its row fields
    folder, humanoid, plan, motion, _, _, replanner = case
    outcome = pe.simulate_push(folder, "mid-single", (0.0, 20.0, 0.0), "replan", replanner,
                               Replanning(rate=None, velocity_threshold=0.05,
                                          min_interval=0.05))
    assert outcome["survived"], outcome
    assert outcome["replan"]["count"] == len(outcome["replan_times_s"]) >= 1
    assert outcome["replan"]["reasons"]["disturbance"] == outcome["replan"]["count"]
    stats = pe.replan_stats([outcome])
    assert stats["count"] == outcome["replan"]["count"] and stats["errors"] == 0
    assert 0 < stats["median_s"] <= stats["max_s"]
    rows = [{"planner": "cwc-polytope-robust", "robot": "talos", "terrain": "flat",
             "push_phase": "mid-single", "direction_deg": 90.0, "margin_at_push": 60.0,
             "controller": controller, "survived_impulse_Ns": value,
             **({"replan_stats": stats} if controller == "replan" else {})}
            for controller, value in (("open-loop", 30.0), ("replan", 45.0))]
    table = pe.format_table("push", rows)
    assert "cwc-polytope-robust+replan" in table and "re-plans " in table
