"""The whole-body judges against Pinocchio: momentum, wrench, forces, torques, own margin,
self-collision (WholeBodyMotion.dynamics, wholebody.collision).

Uses the plugin's session fixtures ``talos``, ``flat_walk_plan`` and ``flat_walk_motion``.
"""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from conftest import TIMING

from wholebody_cwc import ContactSchedule, WholeBodyMotion, evaluate_plan
from wholebody_cwc.planning.scenarios import flat_walk_footsteps
from wholebody_cwc.planning.zmp_baseline import plan_zmp
from wholebody_cwc.wholebody.collision import SelfCollisionChecker
from wholebody_cwc.wholebody.dynamics import contact_switch_times, cwc_margins, plan_contacts


@pytest.fixture(scope="module")
def dynamics(talos, flat_walk_plan, flat_walk_motion):
    return flat_walk_motion.dynamics(talos, flat_walk_plan)


SAMPLES = (0, 17, 60, 95, 150, 201, 260, -1)


def test_momentum_and_com_against_pinocchio(talos, flat_walk_motion, dynamics):
    model, data = talos.model, talos.model.createData()
    for j in SAMPLES:
        q, v = flat_walk_motion.q[j], flat_walk_motion.v[j]
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        assert np.allclose(dynamics.momentum[j], hg.vector, atol=1e-10)
        assert np.allclose(dynamics.com[j], pin.centerOfMass(model, data, q), atol=1e-12)


def test_momentum_rate_against_finite_differences(flat_walk_plan, flat_walk_motion, dynamics):
    t = flat_walk_motion.t
    finite = np.gradient(dynamics.momentum, t, axis=0, edge_order=2)
    # the rate jumps at the contact switches (differenced one-sided there): judge the samples
    # whose central difference does not cross one
    switches = contact_switch_times(flat_walk_plan)
    near = np.min(np.abs(t[:, None] - switches[None, :]), axis=1) < 1.5 * np.diff(t).max()
    inner = np.zeros(len(t), bool)
    inner[2:-2] = True
    inner &= ~near
    assert inner.sum() > 0.8 * len(t)
    scale = np.abs(dynamics.momentum_rate[inner]).max(axis=0)
    error = np.abs(finite[inner] - dynamics.momentum_rate[inner]).max(axis=0)
    # second-order differences of a 100 Hz motion: a few percent of the largest rate
    assert np.all(error <= 0.05 * scale + 1e-6), (error, scale)


def test_linear_momentum_is_m_times_the_com_velocity(talos, flat_walk_motion, dynamics):
    com_velocity = np.gradient(dynamics.com, flat_walk_motion.t, axis=0, edge_order=2)
    error = np.abs(dynamics.momentum[2:-2, :3] - talos.mass * com_velocity[2:-2]).max()
    assert error < 0.02 * np.abs(dynamics.momentum[:, :3]).max()


def test_wrench_is_the_momentum_rate_minus_gravity(flat_walk_plan, dynamics):
    m, g = flat_walk_plan.mass, flat_walk_plan.gravity
    force = dynamics.momentum_rate[:, :3] - m * g
    assert np.allclose(dynamics.wrench[:, :3], force)
    assert np.allclose(dynamics.wrench[:, 3:],
                       dynamics.momentum_rate[:, 3:] + np.cross(dynamics.com, force))


def test_torques_against_rnea_with_the_reported_forces(talos, flat_walk_motion, dynamics):
    model, data = talos.model, talos.model.createData()
    weight = talos.mass * 9.81
    assert dynamics.force_residual.max() < 1e-6 * weight  # the margin is positive: reproduced
    for j in SAMPLES:
        q, v, a = flat_walk_motion.q[j], flat_walk_motion.v[j], dynamics.acceleration[j]
        generalized = pin.rnea(model, data, q, v, a).copy()
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        for i, point in enumerate(dynamics.point_positions[j]):
            c = dynamics.point_contact[j, i]
            if c < 0:
                continue
            foot = "left" if "left" in dynamics.contact_names[j][c] else "right"
            frame = talos.frame_id(talos.sole_frame(foot))
            jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            lever = point - data.oMf[frame].translation
            point_jacobian = jac[:3] - pin.skew(lever) @ jac[3:]  # world velocity of the point
            generalized -= point_jacobian.T @ dynamics.point_forces[j, i]
        assert np.abs(generalized[6:] - dynamics.tau[j]).max() <= 1e-8
        assert np.linalg.norm(generalized[:6]) <= 1e-6  # the forces give the base its wrench
        assert np.isclose(np.linalg.norm(generalized[:6]), dynamics.base_residual[j], atol=1e-8)


def test_forces_inside_their_friction_pyramids(flat_walk_plan, dynamics):
    contacts = plan_contacts(flat_walk_plan)
    for j in range(0, dynamics.n_samples, 7):
        phase = contacts[dynamics.phase[j]]
        for i, force in enumerate(dynamics.point_forces[j]):
            c = dynamics.point_contact[j, i]
            if c < 0:
                continue
            normal = phase[c].normal
            f_n = force @ normal
            f_t = np.linalg.norm(force - f_n * normal)
            assert f_n >= -1e-9
            assert f_t <= phase[c].mu * f_n / np.sqrt(2) * (1 + 1e-9) + 1e-9  # inner pyramid
    assert dynamics.solver["warm_starts"] > 0.9 * dynamics.n_samples


def test_margin_function_is_the_plans_on_its_own_wrench(flat_walk_plan):
    plan = flat_walk_plan
    assert np.allclose(cwc_margins(plan, plan.t, plan.wrench), evaluate_plan(plan).margin,
                       atol=1e-9)


def test_margin_of_a_motion_that_realizes_a_plan_exactly(talos):
    """A rigid Talos translated along a ZMP plan (k_G = 0) has the plan's wrench at the knots."""
    schedule = ContactSchedule.from_footsteps(*flat_walk_footsteps(talos, 3, 0.2), TIMING)
    base = plan_zmp(schedule, talos.mass, talos.nominal_com_height, talos.name,
                    initial_com=talos.nominal_com)
    assert np.abs(base.k_G).max() < 1e-9
    times = np.union1d(base.t, 0.5 * (base.t[1:] + base.t[:-1]))
    ref = base.at(times)
    # the plan at its knots as the motion realizes it: r as plan.at interpolates it (eq. 11; the
    # closed-form LIPM knots differ by ~1e-5 m) and k̇_O = m r × r̈ (k_G = 0)
    r = base.at(base.t)["r"]
    plan = dataclasses.replace(base, r=r, k_O_dot=base.mass * np.cross(r, base.rdd))
    q = np.tile(talos.q_nominal, (len(times), 1))
    rotation = pin.Quaternion(talos.q_nominal[3:7]).toRotationMatrix()
    q[:, :3] += ref["r"] - talos.nominal_com
    v = np.zeros((len(times), talos.nv))
    a = np.zeros((len(times), talos.nv))
    v[:, :3] = ref["rd"] @ rotation
    a[:, :3] = ref["rdd"] @ rotation
    motion = WholeBodyMotion(times, q, v, list(talos.model.names)[2:], talos.name)
    dyn = motion.dynamics(talos, plan, acceleration=a)
    assert np.allclose(dyn.com, ref["r"], atol=1e-9)
    assert np.abs(dyn.momentum[:, 3:]).max() < 1e-9  # no angular momentum
    knots = np.isin(times, plan.t)
    assert np.allclose(dyn.wrench[knots], plan.wrench, atol=1e-6)
    assert np.allclose(dyn.margin[knots], evaluate_plan(plan).margin, atol=1e-6)


def test_self_collision_found_when_legs_cross_and_not_at_nominal(talos):
    checker = SelfCollisionChecker(talos)
    assert checker.colliding_pairs(talos.q_nominal) == []
    q = talos.q_nominal.copy()
    q[talos.model.joints[talos.model.getJointId("leg_left_2_joint")].idx_q] -= 0.6  # hip roll
    pairs = checker.colliding_pairs(q)
    assert ("leg_left_4_link", "leg_right_4_link") in pairs  # the knees
    times = np.array([0.0, 0.1, 0.2])
    motion = WholeBodyMotion(times, np.vstack([talos.q_nominal, q, talos.q_nominal]),
                             np.zeros((3, talos.nv)), list(talos.model.names)[2:], talos.name)
    report = motion.self_collisions(talos, checker)
    assert not report.collision_free
    assert {p.times for p in report.pairs} == {(0.1,)}
    assert report.colliding_samples.tolist() == [1]
    assert "colliding pairs" in report.summary_line()


def test_walk_motion_summary(dynamics):
    line = dynamics.summary_line()
    assert "margin min" in line and "torque" in line and "velocity" in line
    assert dynamics.margin_min > 0 and dynamics.n_negative_margin == 0
    assert dynamics.as_dict()["worst_torque"]["joint"] in dynamics.joint_names


def test_differences_do_not_cross_the_contact_switches():
    """A piecewise-quadratic motion whose acceleration jumps at t_b: exact on both sides."""
    from types import SimpleNamespace

    from wholebody_cwc.wholebody.dynamics import sampled_acceleration
    from wholebody_cwc.wholebody.tracker import finite_difference_velocities

    model = pin.buildSampleModelManipulator()
    t = np.linspace(0.0, 0.3, 37)
    t_b = t[18]
    a0, a1 = np.linspace(-1, 1, model.nv), np.linspace(2, -3, model.nv)
    v_b = 0.4 + a0 * t_b
    q = np.where((t <= t_b)[:, None], 0.4 * t[:, None] + 0.5 * a0 * t[:, None] ** 2,
                 0.4 * t_b + 0.5 * a0 * t_b**2 + v_b * (t - t_b)[:, None]
                 + 0.5 * a1 * (t - t_b)[:, None] ** 2)
    exact_v = np.where((t <= t_b)[:, None], 0.4 + a0 * t[:, None], v_b + a1 * (t - t_b)[:, None])
    v = finite_difference_velocities(model, t, q, breaks=[t_b])
    np.testing.assert_allclose(v, exact_v, atol=1e-9)
    assert np.abs(finite_difference_velocities(model, t, q) - exact_v).max() > 1e-3
    acceleration = sampled_acceleration(SimpleNamespace(t=t, v=exact_v, n_samples=len(t)), [t_b])
    expected = np.where((t <= t_b)[:, None], a0, a1)  # the left limit on the switch
    np.testing.assert_allclose(acceleration, expected, atol=1e-9)
