"""The physics experiments: the slip measure, the bisection, pushes survived and not, the tasks."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wholebody_cwc import physics_experiments as pe
from wholebody_cwc.exceptions import InvalidInputError
from wholebody_cwc.sim.slip import stance_slips


# ------------------------------------------------------------------------- the slip measure
def test_stance_slips_of_a_hand_made_trajectory_with_a_known_slide():
    t = np.arange(0.0, 3.0, 0.01)
    active = (t < 0.8) | ((t >= 1.2) & (t < 2.2)) | (t >= 2.6)
    position = np.zeros((len(t), 3))
    # swing 1: the foot moves 0.3 m forward (not slip: it is not in stance)
    position[(t >= 0.8) & (t < 1.2), 0] = np.linspace(0, 0.3, np.sum((t >= 0.8) & (t < 1.2)))
    position[t >= 1.2, 0] = 0.3
    # the second stance slides 7 mm along a 15 deg slope between 1.5 s and 1.7 s, then sticks
    slide = np.clip((t - 1.5) / 0.2, 0, 1) * 0.007
    direction = np.array([math.cos(math.radians(15)), 0.0, math.sin(math.radians(15))])
    position[t >= 1.2] += slide[t >= 1.2, None] * direction
    # the impact: the first 20 ms of the third stance settle by 3 mm (not slip)
    third = t >= 2.6
    position[third] = position[np.flatnonzero(t < 2.2)[-1]]
    position[third & (t < 2.62), 2] += 0.003
    stances = stance_slips(t, position, active, impact_time=0.02)
    assert [round(s["start_s"], 2) for s in stances] == [0.0, 1.2, 2.6]
    assert [round(s["end_s"], 2) for s in stances] == [0.79, 2.19, 2.99]
    assert stances[0]["slip_m"] == 0.0
    assert stances[1]["slip_m"] == pytest.approx(0.007, abs=1e-12)
    assert stances[2]["slip_m"] == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 0.05), st.floats(0.05, 0.9))
def test_stance_slip_is_the_largest_distance_from_the_settled_position(amplitude, when):
    t = np.linspace(0.0, 1.0, 101)
    position = np.zeros((101, 3))
    position[:, 1] = amplitude * np.exp(-((t - when) / 0.05) ** 2)  # out and back
    (stance,) = stance_slips(t, position, np.ones(101, bool), impact_time=0.0)
    assert stance["slip_m"] == pytest.approx(np.max(np.abs(position[:, 1] - position[0, 1])))


def test_stance_slips_rejects_mismatched_samples():
    with pytest.raises(InvalidInputError, match="expected"):
        stance_slips(np.arange(3.0), np.zeros((4, 3)), np.ones(3, bool))
    with pytest.raises(InvalidInputError, match="increase"):
        stance_slips(np.array([0.0, 0.0, 1.0]), np.zeros((3, 3)), np.ones(3, bool))


# ------------------------------------------------------------------------- the bisection
@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 300.0), st.floats(1.0, 80.0), st.floats(0.25, 2.0))
def test_the_bisection_brackets_the_threshold(threshold, high, tolerance):
    found, tried = pe.largest_survived(lambda m: m <= threshold, high, tolerance)
    assert found <= threshold < found + tolerance + 1e-9 or found >= 1e3 / 2
    assert all(ok == (m <= threshold) for m, ok in tried)


# ------------------------------------------------------------------------- configuration
def test_the_experiment_config_and_tasks(tmp_path):
    quick = pe.ExperimentConfig.quick()
    cases, tasks = pe.experiment_tasks("push", quick, tmp_path)
    assert len(cases) == 4 and len(tasks) == 4 * 8 + 2 * 8  # + the CWC plans re-planned
    assert {t.params["phase"] for t in tasks} == {"mid-single"}
    assert sorted({t.params["direction_deg"] for t in tasks}) == [45.0 * k for k in range(8)]
    cases, tasks = pe.experiment_tasks("slip", quick, tmp_path)
    assert sorted({t.params["mu"] for t in tasks}) == [0.2, 0.3, 0.4]
    assert len({t.key for t in tasks}) == len(tasks) == 12
    for bad, match in (({"planners": ("lqr",)}, "planner"), ({"mus": (0.0,)}, "mu"),
                       ({"phases": ("mid",)}, "push phase"),
                       ({"terrains": ("moon",)}, "terrain"), ({"robots": ("atlas",)}, "robot")):
        with pytest.raises(InvalidInputError, match=match):
            pe.ExperimentConfig(**bad)
    with pytest.raises(InvalidInputError, match="slip, push"):
        pe.experiment_tasks("jump", quick, tmp_path)


def test_failure_mu_and_rank_correlation():
    rows = [{"robot": "talos", "terrain": "tilted", "planner": p, "mu": mu,
             "failed": mu < limit}
            for p, limit in (("zmp", 0.45), ("cwc", 0.25)) for mu in (0.6, 0.4, 0.3, 0.2)]
    assert pe.failure_mu(rows) == {("talos", "tilted", "zmp"): 0.4,
                                   ("talos", "tilted", "cwc"): 0.2}
    pushes = [{"margin_at_push": m, "survived_impulse_Ns": 2 * m + 1} for m in (1, 5, 3, 9)]
    assert pe.rank_correlation(pushes) == pytest.approx(1.0)


# ------------------------------------------------------------------------- pushes in physics
@pytest.fixture(scope="module")
def talos_case(tmp_path_factory):
    """A prepared 2-step Talos flat walk (robust polytope CWC plan)."""
    folder = tmp_path_factory.mktemp("cases") / "talos-flat-cwc"
    row = pe.prepare_case("talos", "flat", "cwc-polytope-robust", 2, str(folder))
    assert row["min_margin"] > 0 and row["mu_plan"] == 1.0
    return str(folder)


def test_a_push_the_cwc_plan_survives_and_a_larger_one_it_does_not(talos_case):
    times = pe.push_times(pe._load_case(talos_case)[1])
    assert times["mid-single"] < times["touchdown"] < times["double"]
    small = pe.simulate_push(talos_case, "mid-single", (0.0, 10.0, 0.0))
    assert small["survived"] and not small["fell"], small
    assert small["max_slip_m"] <= pe.PUSH_SLIP_LIMIT
    large = pe.simulate_push(talos_case, "mid-single", (0.0, 150.0, 0.0))
    # it falls, or is stopped before: its CoM strays beyond PUSH_STOP_DEVIATION
    assert not large["survived"] and (large["fell"] or large["stopped_on_deviation"]), large


def test_the_experiment_command_refuses_bad_options(tmp_path, capsys):
    from wholebody_cwc.cli import main

    assert main(["experiment", "push", "--planner", "lqr", "--out", str(tmp_path / "a")]) == 2
    assert "planner ['lqr']" in capsys.readouterr().err
    assert main(["experiment", "slip", "--quick", "--mu", "-0.2", "--out",
                 str(tmp_path / "b")]) == 2
    assert "mu = -0.2" in capsys.readouterr().err
    assert main(["experiment", "slip", "--quick", "--scheduler", "tcp://127.0.0.1:9",
                 "--out", str(tmp_path / "c")]) == 2
    assert "no Dask scheduler answers at 'tcp://127.0.0.1:9'" in capsys.readouterr().err


def test_a_push_from_the_snapshot_is_the_whole_walk_simulated_from_its_start(talos_case):
    """The snapshot at the push time (MuJoCo, the controller's ProxQP warm start, the feet)
    gives the whole run's result.

    Not always bit for bit: ProxQP 0.8 solves one problem to results that differ by ~1e-10
    between solver objects (its buffers' addresses), so two whole runs from t = 0 differ too
    (measured: up to 2.5e-5 in q after this walk); the tolerance is 40 times that.
    """
    from wholebody_cwc.sim.simulation import Push, simulate

    resumed = pe.simulate_push(talos_case, "mid-single", (0.0, 25.0, 0.0), keep_result=True)
    whole = pe.simulate_push(talos_case, "mid-single", (0.0, 25.0, 0.0), from_snapshot=False,
                             keep_result=True)
    a, b = resumed.pop("result"), whole.pop("result")
    assert resumed["survived"] and whole["survived"]
    assert {k: v for k, v in resumed.items() if k in ("fell", "stopped_on_slip",
                                                       "stopped_on_deviation")} == \
        {k: v for k, v in whole.items() if k in ("fell", "stopped_on_slip",
                                                  "stopped_on_deviation")}
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-3)
    assert resumed["com_deviation_horizontal_max_m"] == pytest.approx(
        whole["com_deviation_horizontal_max_m"], abs=1e-4)
    # a snapshot resumes only the run it was taken of
    humanoid, plan, motion, boxes, dynamics = pe._load_case(talos_case)
    snapshot = pe.push_snapshot(talos_case, "mid-single")
    early = pe.push_settings(pushes=(Push(snapshot.time - 0.5, (0.0, 5.0, 0.0)),))
    with pytest.raises(InvalidInputError, match="before the snapshot's time"):
        simulate(humanoid, plan, motion, boxes, dynamics, early, start=snapshot)
    other = replace(pe.push_settings(), fall_distance=0.5)
    with pytest.raises(InvalidInputError, match="settings differ"):
        simulate(humanoid, plan, motion, boxes, dynamics, other, start=snapshot)


def test_a_push_beyond_the_deviation_stop_ends_early_and_would_not_have_survived(talos_case):
    stopped = pe.simulate_push(talos_case, "mid-single", (0.0, 60.0, 0.0))
    assert stopped["stopped_on_deviation"] and not stopped["survived"], stopped
    assert stopped["com_deviation_horizontal_max_m"] > pe.PUSH_STOP_DEVIATION
    whole = pe.simulate_push(talos_case, "mid-single", (0.0, 60.0, 0.0), stop_deviation=None)
    assert not whole["survived"] and whole["simulated_s"] > stopped["simulated_s"], whole
