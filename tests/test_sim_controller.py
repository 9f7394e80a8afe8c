"""The inverse-dynamics QP: ProxSuite's solution against an independent solve, and its physics."""

import numpy as np
import pinocchio as pin
import pytest
import scipy.sparse as sp

from wholebody_cwc.sim import ControllerGains, ControllerQP, FootContact, WalkReference


@pytest.fixture(scope="module")
def reference(talos, flat_walk_plan, flat_walk_motion):
    return WalkReference(talos, flat_walk_plan, flat_walk_motion)


def contacts_at(controller, reference, q, time):
    """Both feet's FootContact at ``time``: the planned stance, anchored where the sole is."""
    pin.framesForwardKinematics(controller.model, controller.data, q)
    out = []
    for i, foot in enumerate(("left", "right")):
        hold = reference.schedule.foothold_at(foot, time)
        pose = controller.data.oMf[controller.sole_ids[i]]
        rotation = (hold or reference.schedule.footholds[foot][0]).rotation
        out.append(FootContact(hold is not None, rotation[:, 2], rotation[:, :2].T, 1.0,
                               pose.translation.copy(), pose.rotation.copy()))
    return out


def clarabel_solve(problem):
    """The same QP with Clarabel: rows with equal bounds as equalities, the others one-sided.

    Returns:
        ``(x, rows, rhs)``: Clarabel's solution and the rows ``rows x = rhs`` active at it
        (equalities, and the inequalities whose multiplier exceeds their slack).
    """
    import clarabel

    equal = np.isclose(problem.l, problem.u)
    upper = ~equal & (problem.u < 1e19)
    lower = ~equal & (problem.l > -1e19)
    equalities = np.vstack([problem.A, problem.C[equal]])
    equality_rhs = np.concatenate([problem.b, problem.u[equal]])
    inequalities = np.vstack([problem.C[upper], -problem.C[lower]])
    inequality_rhs = np.concatenate([problem.u[upper], -problem.l[lower]])
    a = sp.csc_matrix(np.vstack([equalities, inequalities]))
    cones = [clarabel.ZeroConeT(len(equality_rhs)),
             clarabel.NonnegativeConeT(len(inequality_rhs))]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    solution = clarabel.DefaultSolver(sp.triu(sp.csc_matrix(problem.H)).tocsc(), problem.g, a,
                                      np.concatenate([equality_rhs, inequality_rhs]), cones,
                                      settings).solve()
    assert str(solution.status) in ("Solved", "AlmostSolved"), solution.status
    m = len(equality_rhs)
    z, s = np.array(solution.z)[m:], np.array(solution.s)[m:]
    active = z > s
    rows = np.vstack([equalities, inequalities[active]])
    rhs = np.concatenate([equality_rhs, inequality_rhs[active]])
    return np.array(solution.x), rows, rhs


def kkt_solve(problem, rows, rhs):
    """The exact optimum with ``rows x = rhs`` as equalities: one KKT solve (numpy).

    An interior point's active set can miss a row that is barely active; any row of ``C`` the
    exact solution then violates is added at its violated bound and the KKT system solved
    again (a few rounds of a primal active-set method).
    """
    n = problem.H.shape[0]
    for _ in range(10):
        _, r = np.linalg.qr(rows.T)  # drop dependent rows (f = 0 rows duplicate each other)
        keep = np.abs(np.diag(r)) > 1e-9 * np.abs(np.diag(r)).max()
        rows, rhs = rows[keep], rhs[keep]
        m = len(rows)
        kkt = np.block([[problem.H, rows.T], [rows, np.zeros((m, m))]])
        x = np.linalg.solve(kkt, np.concatenate([-problem.g, rhs]))[:n]
        value = problem.C @ x
        above, below = value > problem.u + 1e-9, value < problem.l - 1e-9
        if not (above.any() or below.any()):
            return x
        rows = np.vstack([rows, problem.C[above], problem.C[below]])
        rhs = np.concatenate([rhs, problem.u[above], problem.l[below]])
    return x


@pytest.mark.parametrize("time", [0.3, 0.9])  # double, then single support
def test_proxqp_solution_matches_clarabel(talos, reference, rng, time):
    controller = ControllerQP(talos, reference.torso, ControllerGains(eps_abs=1e-11))
    j = int(np.searchsorted(reference.t, time))
    q = reference.motion.q[j].copy()
    v = reference.motion.v[j].copy()
    q[7:] += 0.02 * rng.standard_normal(talos.nv - 6)  # away from the reference: feedback acts
    v += 0.1 * rng.standard_normal(talos.nv)
    contacts = contacts_at(controller, reference, q, time)
    assert [c.active for c in contacts].count(True) == (2 if time < 0.6 else 1)
    problem = controller.build(q, v, reference.at(time), contacts)
    x = controller.solve(problem)
    assert controller.status == "PROXQP_SOLVED"
    # Clarabel's interior point is off by ~1e-2 in flat force directions: its active set,
    # solved exactly, is the independent optimum
    independent, rows, rhs = clarabel_solve(problem)
    exact = kkt_solve(problem, rows, rhs)
    assert max(problem.residuals(exact)) < 1e-8

    def objective(y):
        return 0.5 * y @ problem.H @ y + problem.g @ y

    assert objective(independent) == pytest.approx(objective(x), rel=1e-9)
    assert objective(exact) == pytest.approx(objective(x), rel=1e-12)
    np.testing.assert_allclose(x, exact, atol=1e-6)
    equality, inequality = problem.residuals(x)
    assert equality < 1e-8 and inequality < 1e-8


def test_the_solution_obeys_the_dynamics_friction_and_limits(talos, reference):
    controller = ControllerQP(talos, reference.torso)
    time = 0.9
    j = int(np.searchsorted(reference.t, time))
    q, v = reference.motion.q[j], reference.motion.v[j]
    contacts = contacts_at(controller, reference, q, time)
    out = controller.step(q, v, reference.at(time), contacts)
    swing = [i for i, c in enumerate(contacts) if not c.active][0]
    # no force off the ground (to ProxQP's tolerance on the forces scaled by m|g|: 1e-8 of it)
    np.testing.assert_allclose(out.forces[swing], 0.0, atol=1e-8 * talos.mass * 9.81)
    stance = 1 - swing
    forces = out.forces[stance]
    normal = contacts[stance].normal
    tangential = forces - np.outer(forces @ normal, normal)
    assert np.all(forces @ normal >= -1e-6)
    assert np.all(np.linalg.norm(tangential, axis=1) <= 1.0 * (forces @ normal) + 1e-6)
    # the torques are RNEA(q, v, a) - J^T f on the joints, within the URDF limits
    data = talos.model.createData()
    generalized = pin.rnea(talos.model, data, q, v, out.acceleration).copy()
    pin.computeJointJacobians(talos.model, data, q)
    pin.framesForwardKinematics(talos.model, data, q)
    frame = controller.sole_ids[stance]
    jacobian = pin.getFrameJacobian(talos.model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    pose = data.oMf[frame]
    for c, corner in enumerate(controller.vertices):
        r = pose.rotation @ corner
        generalized -= jacobian[:3].T @ forces[c] + jacobian[3:].T @ np.cross(r, forces[c])
    np.testing.assert_allclose(generalized[:6], 0.0, atol=1e-4)  # the base is unactuated
    np.testing.assert_allclose(generalized[6:], out.tau, atol=1e-4)
    assert np.all(np.abs(out.tau) <= talos.model.effortLimit[6:] + 1e-9)
    # the CoM feedback pushes towards the plan: total vertical force ~ the weight
    assert forces[:, 2].sum() == pytest.approx(talos.mass * 9.81, rel=0.1)
