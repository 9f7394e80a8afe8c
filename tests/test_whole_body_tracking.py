"""Whole-body tracking of CWC plans (PlaCo IK), judged by Pinocchio from q and v alone."""

import csv

import numpy as np
import pinocchio as pin
import pytest
from conftest import walk_planner
from hypothesis import given, settings
from hypothesis import strategies as st

from wholebody_cwc import (
    ContactSurface,
    Footstep,
    InvalidInputError,
)
from wholebody_cwc.geometry.spatial import rotation_about_axis
from wholebody_cwc.planning.scenarios import flat_walk_footsteps
from wholebody_cwc.wholebody.foot_schedule import foot_schedule
from wholebody_cwc.wholebody.motion import NPZ_KEYS, WholeBodyMotion
from wholebody_cwc.wholebody.tracker import (
    SwingParameters,
    TrackingWeights,
    swing_orientation_weight,
    track_plan,
)

CLEARANCE = 0.05


def _plan(robot, left, right, steps):
    planner, boundary = walk_planner(robot, left, right, steps, regions="paper-box")
    return planner.plan(boundary)


def _tilted_steps(robot, mu=0.6, angle=15.0):
    """Two steps onto blocks 5 and 10 cm high, tilted 15° about y (left) and x (right)."""
    q = robot.q_nominal
    left0, right0 = robot.sole_contact(q, "left", mu), robot.sole_contact(q, "right", mu)
    steps = []
    for k, (foot, axis, sign) in enumerate(
        (("left", [0, 1, 0], 1), ("right", [1, 0, 0], -1)), start=1
    ):
        base = left0 if foot == "left" else right0
        rotation = rotation_about_axis(axis, sign * np.radians(angle))
        position = base.position + [0.25 * k, 0.0, 0.05 * k]
        surface = ContactSurface(f"{foot}{k}", position, rotation, base.vertices, mu)
        steps.append(Footstep(foot, surface))
    return left0, right0, steps


@pytest.fixture(scope="module")
def cases(talos, g1):
    """Plan + tracked motions (momentum task on and off) for the three scenarios."""
    plans = {
        "talos-flat": (talos, _plan(talos, *flat_walk_footsteps(talos, 3, 0.2))),
        "talos-tilted": (talos, _plan(talos, *_tilted_steps(talos))),
        "g1-flat": (g1, _plan(g1, *flat_walk_footsteps(g1, 3, 0.12))),
    }
    out = {}
    for name, (robot, plan) in plans.items():
        swing = SwingParameters(clearance=CLEARANCE)
        on = track_plan(robot, plan, swing=swing, progress=(name == "talos-flat"))
        off = track_plan(robot, plan, swing=swing, momentum=False, progress=False)
        out[name] = (robot, plan, on, off)
    return out


SCENARIOS = ["talos-flat", "talos-tilted", "g1-flat"]


def _knot_samples(motion, plan):
    index = np.searchsorted(motion.t, plan.t - 1e-9)
    assert np.allclose(motion.t[index], plan.t, atol=1e-12), "every knot must be a sample"
    return index


def _momentum_rms(robot, plan, motion):
    model, data = robot.model, robot.model.createData()
    reference = plan.at(motion.t)["k_G"]
    errors = [
        np.linalg.norm(pin.computeCentroidalMomentum(model, data, q, v).angular - k)
        for q, v, k in zip(motion.q, motion.v, reference, strict=True)
    ]
    return float(np.sqrt(np.mean(np.square(errors))))


@pytest.mark.parametrize("name", SCENARIOS)
def test_com_and_stance_soles_follow_the_plan_at_every_knot(cases, name):
    robot, plan, motion, _ = cases[name]
    model, data = robot.model, robot.model.createData()
    for i, j in enumerate(_knot_samples(motion, plan)):
        q = motion.q[j]
        com = pin.centerOfMass(model, data, q)
        assert np.linalg.norm(com - plan.r[i]) <= 1e-3
        pin.framesForwardKinematics(model, data, q)
        for contact in plan.phases[plan.phase[i]]["contacts"]:
            pose = data.oMf[model.getFrameId(robot.sole_frame(contact["foot"]))]
            assert np.linalg.norm(pose.translation - contact["position"]) <= 1e-3
            angle = np.linalg.norm(pin.log3(np.array(contact["rotation"]).T @ pose.rotation))
            assert np.degrees(angle) <= 0.5
    report = motion.consistency_report(robot, plan)
    assert report.com_error_max <= 1e-3
    assert report.stance_position_error_max <= 1e-3
    assert report.stance_angle_error_max <= 0.5


@pytest.mark.parametrize("name", SCENARIOS)
def test_joint_and_velocity_limits_are_respected(cases, name):
    robot, plan, motion, off = cases[name]
    model = robot.model
    for m in (motion, off):
        joints = m.q[:, 7:]
        assert np.all(joints >= model.lowerPositionLimit[7:] - 1e-9)
        assert np.all(joints <= model.upperPositionLimit[7:] + 1e-9)
        report = m.consistency_report(robot, plan)
        assert report.joint_limit_violation_count == 0
        assert report.velocity_limit_violation_count == 0


@pytest.mark.parametrize("name", SCENARIOS)
def test_momentum_task_tracks_plan_momentum_closer(cases, name):
    robot, plan, on, off = cases[name]
    rms_on, rms_off = _momentum_rms(robot, plan, on), _momentum_rms(robot, plan, off)
    # the trunk stays upright (trunk_orientation 1000): the momentum comes from the limbs only;
    # measured 0.77 (Talos flat) of the error without the task
    assert rms_on < 0.85 * rms_off
    assert on.consistency_report(robot, plan).momentum_error_rms == pytest.approx(rms_on)
    assert on.info["momentum_task"] and not off.info["momentum_task"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_swing_clears_both_footholds(cases, name):
    robot, plan, motion, _ = cases[name]
    report = motion.consistency_report(robot, plan)
    schedule = foot_schedule(plan)
    assert len(report.swing_clearances) == len(schedule.swings) >= 2
    assert report.swing_clearance_min > 0.02
    if name.endswith("flat"):  # flat soles stay level: clearance is the parameter itself
        assert report.swing_clearance_min == pytest.approx(CLEARANCE, abs=1e-3)


def test_velocities_are_finite_differences_of_q(cases):
    robot, plan, motion, _ = cases["talos-flat"]
    j = len(motion.t) // 2
    h = motion.t[j + 1] - motion.t[j - 1]
    expected = pin.difference(robot.model, motion.q[j - 1], motion.q[j + 1]) / h
    assert np.allclose(motion.v[j, 6:], expected[6:], atol=1e-9)  # joints: exact central rule
    assert np.allclose(motion.v[j, :6], expected[:6], atol=1e-4)  # root: two steps vs one
    assert np.abs(motion.v[0]).max() < 0.05  # the plan starts at rest
    assert motion.t[0] == plan.t[0] and motion.t[-1] == pytest.approx(plan.t[-1])


def test_tracking_is_faster_than_real_time(cases):
    for name in SCENARIOS:
        info = cases[name][2].info
        # documented bar: >= 20x; a loose margin here for loaded test machines (CPU time)
        assert info["realtime_factor_cpu"] > 10, name
        assert info["rate_hz"] == 100.0


def test_npz_round_trip_is_exact(cases, tmp_path):
    _, _, motion, _ = cases["g1-flat"]
    path = motion.save_npz(tmp_path / "motion.npz")
    with np.load(path) as data:
        assert sorted(data.files) == sorted([*NPZ_KEYS, "provenance"])
    loaded = WholeBodyMotion.load_npz(path)
    for key in ("t", "q", "v"):
        assert np.array_equal(getattr(loaded, key), getattr(motion, key))
        assert getattr(loaded, key).dtype == np.float64
    assert loaded.joint_names == motion.joint_names
    assert loaded.robot == motion.robot == "g1"


def test_csv_is_readable(cases, tmp_path):
    robot, _, motion, _ = cases["talos-flat"]
    path = motion.save_csv(tmp_path / "motion.csv")
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    header = rows[0]
    assert header[0] == "t" and header[1:8] == [
        "base_x",
        "base_y",
        "base_z",
        "base_qx",
        "base_qy",
        "base_qz",
        "base_qw",
    ]
    assert header[8:] == motion.joint_names == list(robot.model.names)[2:]
    values = np.array(rows[1:], dtype=float)
    assert values.shape == (motion.n_samples, 1 + robot.nq)
    assert np.array_equal(values[:, 0], motion.t)
    assert np.array_equal(values[:, 1:], motion.q)


def test_bad_inputs_raise_clear_errors(cases, talos, g1, tmp_path):
    _, plan, motion, _ = cases["talos-flat"]
    t, q, v, names = motion.t, motion.q, motion.v, motion.joint_names
    bad_q = q.copy()
    bad_q[3, 9] = np.nan
    with pytest.raises(InvalidInputError, match="NaN"):
        WholeBodyMotion(t, bad_q, v, names, "talos")
    with pytest.raises(InvalidInputError, match="shape"):
        WholeBodyMotion(t, q[:, :-1], v, names, "talos")
    with pytest.raises(InvalidInputError, match="shape"):
        WholeBodyMotion(t[:-1], q, v, names, "talos")
    with pytest.raises(InvalidInputError, match="increasing"):
        WholeBodyMotion(t[::-1], q, v, names, "talos")
    unnormalized = q.copy()
    unnormalized[:, 3:7] *= 2.0
    with pytest.raises(InvalidInputError, match="quaternion"):
        WholeBodyMotion(t, unnormalized, v, names, "talos")
    with pytest.raises(InvalidInputError, match="robot"):
        motion.consistency_report(g1, plan)
    renamed = WholeBodyMotion(t, q, v, names, "g1")
    with pytest.raises(InvalidInputError, match="nq/nv"):
        renamed.consistency_report(g1, plan)
    with pytest.raises(InvalidInputError, match="plan is for robot 'talos'"):
        track_plan(g1, plan, progress=False)
    with pytest.raises(InvalidInputError, match="rate_hz"):
        track_plan(talos, plan, rate_hz=-5.0, progress=False)
    with pytest.raises(InvalidInputError, match="momentum"):
        TrackingWeights(momentum=-1.0)
    with pytest.raises(InvalidInputError, match="posture_time_constant"):
        TrackingWeights(posture_time_constant=0.0)
    with pytest.raises(InvalidInputError, match="clearance"):
        SwingParameters(clearance=0.0)
    late = WholeBodyMotion(t + 1.0, q, v, names, "talos")
    with pytest.raises(InvalidInputError, match="outside the plan"):
        late.consistency_report(talos, plan)
    np.savez(tmp_path / "partial.npz", t=t, q=q)
    with pytest.raises(InvalidInputError, match="missing keys"):
        WholeBodyMotion.load_npz(tmp_path / "partial.npz")
    (tmp_path / "garbage.npz").write_text("not a zip file")
    with pytest.raises(InvalidInputError, match="cannot read"):
        WholeBodyMotion.load_npz(tmp_path / "garbage.npz")


def test_report_summary_names_every_metric(cases):
    robot, plan, motion, _ = cases["talos-tilted"]
    text = motion.consistency_report(robot, plan).summary()
    for word in ("CoM error", "k_G error", "stance soles", "joint limits", "swing clearance"):
        assert word in text
    assert "mm" in text and "kg m^2/s" in text and "deg" in text


def test_unreachable_com_raises_planning_error_naming_the_time(cases):
    from dataclasses import replace

    from wholebody_cwc import PlanningError

    robot, plan, _, _ = cases["talos-flat"]
    r = plan.r.copy()
    knot = len(plan.t) // 2
    r[knot:, 2] += 0.5  # the CoM jumps half a metre up: out of the legs' reach
    with pytest.raises(PlanningError, match=r"t = \d+\.\d+ s \(phase \d+\)") as info:
        track_plan(robot, replace(plan, r=r), progress=False)
    # plan.at interpolates (t[k-1], t[k]] from knot k-1: the raised r[knot] shows from the
    # interval after it, knot + 1 (the one time convention of CentroidalPlan.at)
    assert info.value.knot == knot + 1
    assert info.value.phase == plan.phase[knot + 1]


@settings(max_examples=200, deadline=None)
@given(u=st.floats(0.0, 1.0), full=st.floats(1.0, 1e6), fraction=st.floats(0.0, 1.0))
def test_swing_orientation_weight_is_full_at_the_ends_and_mid_in_between(u, full, fraction):
    mid = fraction * full
    weight = swing_orientation_weight(u, full, mid)
    assert mid - 1e-9 * full <= weight <= full * (1 + 1e-12)
    assert weight == pytest.approx(swing_orientation_weight(1.0 - u, full, mid), rel=1e-9)
    assert weight == pytest.approx(mid + (full - mid) * np.cos(np.pi * u) ** 16, rel=1e-9,
                                   abs=1e-9 * full)
    if 1 / 6 <= u <= 5 / 6:
        assert weight - mid <= 0.1 * (full - mid) + 1e-9 * full
    later = min(0.5, u + 0.01)
    if u < 0.5:  # falls from full at lift-off to mid at mid-swing
        assert swing_orientation_weight(later, full, mid) <= weight + 1e-9 * full
    assert swing_orientation_weight(0.0, full, mid) == full
    assert swing_orientation_weight(float("nan"), full, mid) == full
    assert swing_orientation_weight(0.5, full, mid) == pytest.approx(mid, abs=1e-9 * full)
