"""Tests of the closed-form ZMP planner (Tedrake et al. 2015) against independent solutions.

The reference solution integrates the Riccati and linear-term ODEs of the same LQR problem
backward with fixed-step RK4 (the infinite-horizon ``S`` itself is obtained by integrating the
Riccati ODE to convergence, not with ``solve_continuous_are``) and simulates the optimal closed
loop forward with RK4. A second, derivation-free check verifies the first-order optimality of the
closed-form trajectory directly on the cost functional.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from wholebody_cwc.exceptions import InvalidInputError
from wholebody_cwc.planning.zmp import (
    ZmpPlannerWeights,
    ZmpTrajectory,
    _expm2,
    _lipm_lqr,
    plan_zmp_trajectory,
)

G = 9.81
H = 0.877


def walking_reference(n_steps: int = 6, step: float = 0.25, half_width: float = 0.085,
                      t_single: float = 0.8, t_double: float = 0.4, t_hold0: float = 0.5,
                      t_hold_end: float = 1.5):
    """Piecewise-linear ZMP reference of a straight walk.

    Standing between the feet, shift to the right foot, then ``n_steps`` footsteps of ``step``
    metres alternating left/right (single support ``t_single`` on each stance foot, double
    support ``t_double`` ramps between feet), and a final shift to the midpoint of the last two
    feet, held for ``t_hold_end``.

    Args:
        n_steps: Number of footsteps.
        step: Step length [m].
        half_width: Lateral foot offset from the walking line [m].
        t_single: Single-support duration [s].
        t_double: Double-support duration [s].
        t_hold0: Initial standing hold [s].
        t_hold_end: Final standing hold [s].

    Returns:
        ``(t_breaks, zmp_breaks, single_support_windows)``, the windows as ``(t_start, t_end,
        foot_xy)`` tuples for the stance feet.
    """
    feet = [np.array([0.0, -half_width])]  # right foot is the first stance foot
    for i in range(1, n_steps + 1):
        feet.append(np.array([step * i, half_width if i % 2 else -half_width]))
    t, pts, windows = [0.0], [np.zeros(2)], []
    t.append(t_hold0)
    pts.append(np.zeros(2))
    for foot in feet[:-1]:
        t.append(t[-1] + t_double)
        pts.append(foot)
        windows.append((t[-1], t[-1] + t_single, foot))
        t.append(t[-1] + t_single)
        pts.append(foot)
    mid = 0.5 * (feet[-1] + feet[-2])
    t.append(t[-1] + t_double)
    pts.append(mid)
    t.append(t[-1] + t_hold_end)
    pts.append(mid)
    return np.array(t), np.array(pts), windows


def _rk4_step(f, t, y, dt):
    """One classical Runge-Kutta step of ``y' = f(t, y)`` for array ``y`` (``dt`` may be < 0)."""
    k1 = f(t, y)
    k2 = f(t + 0.5 * dt, y + 0.5 * dt * k1)
    k3 = f(t + 0.5 * dt, y + 0.5 * dt * k2)
    k4 = f(t + dt, y + dt * k3)
    return y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _rk4_tuple(f, y, dt, *args):
    """One RK4 step of ``y' = f(y, arg)`` on a tuple of floats; ``args = (a_0, a_half, a_1)``."""
    a0, ah, a1 = args
    k1 = f(*y, a0)
    k2 = f(*(yi + 0.5 * dt * ki for yi, ki in zip(y, k1, strict=True)), ah)
    k3 = f(*(yi + 0.5 * dt * ki for yi, ki in zip(y, k2, strict=True)), ah)
    k4 = f(*(yi + dt * ki for yi, ki in zip(y, k3, strict=True)), a1)
    return tuple(yi + dt / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
                 for yi, p1, p2, p3, p4 in zip(y, k1, k2, k3, k4, strict=True))


def reference_solution(t_breaks, zmp_breaks, com_height, initial_com, initial_com_velocity,
                       q=1.0, r=0.1, gravity=G, tail=3.0, dt=2e-3):
    """Independent numerical solution of the same LQR problem by fixed-step RK4.

    Per axis: ``x = [c; cdot]``, ``u = cddot``, ``y = c - h/g u`` (``d = -h/g``); cost
    ``int q (y - y_d)^2 + r u^2`` plus terminal ``(x - x_f)^T S (x - x_f)``,
    ``x_f = [y_d(t_f); 0]``. The value ``V = x^T S x + x^T s + const`` obeys the HJB equations
    ``-S' = Q1 + S A + A^T S - NB R1^-1 NB^T`` (``NB = N + S B``, ``Q1 = q C^T C``,
    ``N = q d C^T``, ``R1 = r + q d^2``) and ``-s' = A^T s - NB R1^-1 (B^T s - 2 d q y_d)
    - 2 q C^T y_d``, with ``s(t_end) = -2 S x_f``; the optimal input is
    ``u = -R1^-1 (NB^T x + B^T s / 2 - d q y_d)``. Written out for ``S = [[s11, s12], [s12, s22]]``
    and ``s = [p, w]`` below. The terminal ``S`` is the limit of the Riccati ODE integrated
    backward until stationary (not ``solve_continuous_are``). The horizon is extended by ``tail``
    seconds with ``y_d`` held (``S`` and ``s`` must stay constant there); every break is a grid
    node, so ``y_d`` is smooth inside every RK4 step. Pure-float code, for speed.

    Returns:
        ``(t, com, com_velocity, com_acceleration)`` on the forward grid (step <= ``dt``),
        arrays (M,) and (M, 2).
    """
    tb = np.asarray(t_breaks, float)
    zb = np.asarray(zmp_breaks, float)
    d = -com_height / gravity
    r1 = r + q * d * d
    qd = q * d

    def riccati(s11, s12, s22, _y):  # dS/dt
        nb1 = qd + s12
        return (-(q - nb1 * nb1 / r1), -(s11 - nb1 * s22 / r1), -(2.0 * s12 - s22 * s22 / r1))

    def backward(s11, s12, s22, p, w, y):  # d(S, s)/dt
        nb1 = qd + s12
        e = (w - 2.0 * qd * y) / r1
        return (-(q - nb1 * nb1 / r1), -(s11 - nb1 * s22 / r1), -(2.0 * s12 - s22 * s22 / r1),
                nb1 * e + 2.0 * q * y, -(p - s22 * e))

    # Infinite-horizon S: integrate the Riccati ODE backward until stationary. Start slightly
    # above 0: when r = 0, S = 0 is itself a (non-stabilising) equilibrium, because y = y_d can be
    # tracked exactly by a diverging CoM; from S > 0 the flow converges to the stabilising one.
    s_inf = (1e-2 * q, 0.0, 1e-2 * q)
    for _ in range(100000):
        s_new = _rk4_tuple(riccati, s_inf, -2e-2, 0.0, 0.0, 0.0)
        change = max(abs(x - y) for x, y in zip(s_new, s_inf, strict=True))
        if change < 1e-15 * max(map(abs, s_new)):
            break
        s_inf = s_new
    else:  # pragma: no cover
        raise AssertionError("Riccati integration did not converge")
    s11, s12, s22 = s_inf

    # Grid: coarse (forward) step h <= dt, fine (backward) step h/2, quarter points for y_d.
    knots = np.append(tb, tb[-1] + tail)
    grid = [np.array([knots[0]])]
    for t0, t1 in zip(knots[:-1], knots[1:], strict=True):
        m = max(1, math.ceil((t1 - t0) / dt))
        grid.append(np.linspace(t0, t1, 4 * m + 1)[1:])
    quarter = np.concatenate(grid)
    fine = quarter[::2]
    n_coarse = (fine.size - 1) // 2
    com = np.empty((n_coarse + 1, 2))
    vel = np.empty((n_coarse + 1, 2))
    acc = np.empty((n_coarse + 1, 2))
    for ax in (0, 1):
        yq = np.interp(quarter, tb, zb[:, ax]).tolist()  # held constant after the last break
        y_f = float(zb[-1, ax])
        state = (s11, s12, s22, -2.0 * (s11 * y_f), -2.0 * (s12 * y_f))  # s = -2 S x_f
        hist = [state] * fine.size
        for i in range(fine.size - 1, 0, -1):
            state = _rk4_tuple(backward, state, fine[i - 1] - fine[i],
                               yq[2 * i], yq[2 * i - 1], yq[2 * i - 2])
            hist[i - 1] = state

        def control(c, cd, i, hist=hist, yq=yq):
            _, h12, h22, _, hw = hist[i]
            return -((qd + h12) * c + h22 * cd + 0.5 * hw - qd * yq[2 * i]) / r1

        def closed_loop(c, cd, i, control=control):
            return cd, control(c, cd, i)

        x = (float(initial_com[ax]), float(initial_com_velocity[ax]))
        for k in range(n_coarse):
            com[k, ax], vel[k, ax], acc[k, ax] = x[0], x[1], control(*x, 2 * k)
            x = _rk4_tuple(closed_loop, x, fine[2 * k + 2] - fine[2 * k], 2 * k, 2 * k + 1,
                           2 * k + 2)
        com[-1, ax], vel[-1, ax], acc[-1, ax] = x[0], x[1], control(*x, fine.size - 1)
    return fine[::2], com, vel, acc


@pytest.fixture(scope="module")
def walking():
    """Walking reference, its closed-form plan and the RK4 reference solution on one grid."""
    tb, zb, windows = walking_reference()
    x0 = np.array([0.0, 0.0])
    t_ref, com_ref, vel_ref, acc_ref = reference_solution(tb, zb, H, x0, (0.0, 0.0), tail=3.0,
                                                          dt=1e-3)
    plan = plan_zmp_trajectory(tb, zb, H, t_ref, x0)
    return tb, zb, windows, plan, (t_ref, com_ref, vel_ref, acc_ref)


def test_default_weights_are_drakes():
    """Defaults are Drake's ZmpPlanner::Plan defaults Qy = I, R = 0.1 I."""
    w = ZmpPlannerWeights()
    assert (w.zmp_tracking, w.com_acceleration) == (1.0, 0.1)


def test_riccati_matches_long_horizon_integration():
    """The ARE solution equals the limit of the Riccati ODE integrated backward from S = 0."""
    lqr = _lipm_lqr(H, G, ZmpPlannerWeights())
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[1.0, 0.0]])
    d = -H / G
    r1 = 0.1 + d * d
    s_mat = np.zeros((2, 2))

    def minus_riccati(_t, s):  # dS/d(time-to-go)
        nb = d * c.T + s @ b
        return c.T @ c + s @ a + a.T @ s - nb @ nb.T / r1

    for _ in range(8000):  # 40 s of time-to-go
        s_mat = _rk4_step(minus_riccati, 0.0, s_mat, 5e-3)
    np.testing.assert_allclose(lqr.s1, s_mat, atol=1e-12)
    nb = d * c.T + s_mat @ b
    np.testing.assert_allclose(lqr.k, -nb.T / r1, atol=1e-12)
    assert np.all(np.linalg.eigvals(lqr.a_cl).real < 0)


@pytest.mark.parametrize("r_over_q", [0.0, 1e-4, 1e-3, 0.1, 1.0])
def test_exact_2x2_exponential(r_over_q):
    """The Cayley-Hamilton e^{A_cl t} equals scipy's expm, incl. the double pole at R = 0."""
    a_cl = _lipm_lqr(H, G, ZmpPlannerWeights(1.0, r_over_q)).a_cl
    t = np.concatenate([[0.0, 1e-9, 1e-4], np.linspace(0.0, 5.0, 101), [20.0, 100.0]])
    ref = scipy.linalg.expm(a_cl[None] * t[:, None, None])
    np.testing.assert_allclose(_expm2(a_cl, t), ref, rtol=1e-12, atol=1e-14)
    for m in (np.array([[-1.0, 1.0], [0.0, -1.0]]), np.array([[-2.0, 0.0], [0.0, -2.0]]),
              np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[-1.0, 2.0], [-3.0, -0.5]])):
        ref = scipy.linalg.expm(m[None] * t[:5, None, None])
        np.testing.assert_allclose(_expm2(m, t[:5]), ref, rtol=1e-12, atol=1e-14)


def test_far_future_samples_are_finite():
    """Samples long after the end are at rest (no overflow of the exponentials)."""
    tb, zb, _ = walking_reference(n_steps=2)
    plan = plan_zmp_trajectory(tb, zb, H, [tb[-1] + 1e3, tb[-1] + 1e6], (0.0, 0.0))
    np.testing.assert_allclose(plan.com, np.tile(zb[-1], (2, 1)), atol=1e-12)
    np.testing.assert_allclose(plan.com_velocity, 0.0, atol=1e-12)


def test_walking_matches_independent_solution(walking):
    """Closed form vs RK4 Riccati/linear-term/closed-loop integration, 6-step walk, h = 0.877 m."""
    _, _, _, plan, (t_ref, com_ref, vel_ref, acc_ref) = walking
    err_com = np.max(np.abs(plan.com - com_ref))
    err_vel = np.max(np.abs(plan.com_velocity - vel_ref))
    err_acc = np.max(np.abs(plan.com_acceleration - acc_ref))
    print(f"closed form vs RK4 (dt=1 ms): com {err_com:.2e} m, vel {err_vel:.2e} m/s, "
          f"acc {err_acc:.2e} m/s^2 over {t_ref[-1]:.1f} s")
    assert err_com < 1e-3  # the requirement
    assert err_com < 1e-10  # what is actually achieved (measured 6e-14 m), with margin
    assert err_vel < 1e-10
    assert err_acc < 1e-10


def test_lipm_dynamics_hold(walking):
    """zmp = com - h/g comdd, and com, velocity, acceleration are mutually consistent."""
    _, _, _, plan, _ = walking
    np.testing.assert_allclose(plan.zmp, plan.com - H / G * plan.com_acceleration, atol=1e-15)
    t = plan.t
    # The grid is piecewise uniform (2 ms at most); use the nonuniform central difference.
    dv = np.gradient(plan.com_velocity, t, axis=0, edge_order=2)
    dc = np.gradient(plan.com, t, axis=0, edge_order=2)
    assert np.max(np.abs(dv - plan.com_acceleration)) < 5e-4  # O(dt) at the kinks of u'
    assert np.max(np.abs(dc - plan.com_velocity)) < 1e-5


# (R/Q [s^4], bound [m]) on max |zmp - zmp_ref| during steady single support of the walk above.
# Measured: 7.8 cm (x) / 6.4 cm (y) at Drake's default R/Q = 0.1, 3.7 cm at 1e-2, 6.1 mm at 1e-3,
# 0.66 mm at 1e-4 and ~3e-7 m at R = 0 (exact tracking once the start-up transient has decayed).
TRACKING_BOUNDS = [(0.1, 0.09), (1e-2, 0.045), (1e-3, 0.0075), (1e-4, 0.001), (0.0, 1e-5)]


@pytest.mark.parametrize(("r_over_q", "bound"), TRACKING_BOUNDS)
def test_zmp_tracks_reference_in_single_support(walking, r_over_q, bound):
    """The ZMP follows the stance-foot centre in steady single support, tighter for smaller R/Q.

    Drake's default weights (R/Q = 0.1 s^4) smooth the ZMP heavily (deviation ~8 cm, i.e. the ZMP
    leaves a typical foot); use R/Q <= 1e-3 for a ZMP within a few millimetres of the reference.
    """
    tb, zb, windows, plan, _ = walking
    if r_over_q != 0.1:
        plan = plan_zmp_trajectory(tb, zb, H, plan.t, (0.0, 0.0),
                                   weights=ZmpPlannerWeights(2.0, 2.0 * r_over_q))
    devs = []
    for t0, t1, _foot in windows[2:-1]:  # steady steps (not the first two, not the last)
        sel = (plan.t >= t0) & (plan.t <= t1)
        devs.append(np.max(np.abs(plan.zmp[sel] - plan.zmp_reference[sel]), axis=0))
    dev = np.max(devs, axis=0)
    print(f"R/Q={r_over_q:g}: max |zmp - zmp_ref| in steady single support: x {dev[0]:.2e} m, "
          f"y {dev[1]:.2e} m")
    assert np.all(dev < bound)


def test_zmp_reference_is_linear_interpolation(walking):
    """The reported reference is the piecewise-linear interpolation of the breaks, then held."""
    tb, zb, _, plan, _ = walking
    for ax in (0, 1):
        np.testing.assert_allclose(plan.zmp_reference[:, ax], np.interp(plan.t, tb, zb[:, ax]),
                                   atol=1e-14)


def test_ends_at_rest_over_last_zmp(walking):
    """After the last break the CoM converges to rest over the final ZMP point."""
    tb, zb, _, _, _ = walking
    t = np.array([tb[-1], tb[-1] + 10.0, tb[-1] + 30.0])
    plan = plan_zmp_trajectory(tb, zb, H, t, (0.0, 0.0))
    # A 1.5 s final hold already brings it within a few mm; 10 s later it is at rest.
    assert np.max(np.abs(plan.com[0] - zb[-1])) < 0.01
    for k in (1, 2):
        np.testing.assert_allclose(plan.com[k], zb[-1], atol=1e-6)
        np.testing.assert_allclose(plan.com_velocity[k], 0.0, atol=1e-6)
        np.testing.assert_allclose(plan.com_acceleration[k], 0.0, atol=1e-6)
        np.testing.assert_allclose(plan.zmp[k], zb[-1], atol=1e-6)
    np.testing.assert_allclose(plan.zmp_reference, np.tile(zb[-1], (3, 1)), atol=0)


def test_initial_state_and_continuity_at_breaks(walking):
    """The plan starts at the given state and is C^2-continuous (com, velocity, acceleration)."""
    tb, zb, _, _, _ = walking
    x0, v0 = np.array([0.02, -0.01]), np.array([0.1, 0.05])
    eps = 1e-9
    start = plan_zmp_trajectory(tb, zb, H, tb[0], x0, v0)
    np.testing.assert_allclose(start.com[0], x0, atol=1e-14)
    np.testing.assert_allclose(start.com_velocity[0], v0, atol=1e-14)
    at = plan_zmp_trajectory(tb, zb, H, tb[1:], x0, v0)
    for t_side in (tb[1:] - eps, tb[1:] + eps):
        side = plan_zmp_trajectory(tb, zb, H, t_side, x0, v0)
        for name in ("com", "com_velocity", "com_acceleration", "zmp"):
            # |jump| <= 1e-9 s * (rate of change) + round-off
            assert np.max(np.abs(getattr(side, name) - getattr(at, name))) < 1e-8, name


def test_sample_order_and_scalar_t_eval_do_not_matter(walking):
    """Each sample is evaluated independently of the others."""
    tb, zb, _, _, _ = walking
    t = np.array([3.3, 0.0, 12.0, 1.234567])
    plan = plan_zmp_trajectory(tb, zb, H, t, (0.0, 0.0))
    for k, tk in enumerate(t):
        one = plan_zmp_trajectory(tb, zb, H, tk, (0.0, 0.0))
        np.testing.assert_allclose(one.com[0], plan.com[k], atol=1e-14)
    assert isinstance(plan, ZmpTrajectory)
    with pytest.raises(ValueError):
        plan.com[0, 0] = 1.0  # read-only


def test_first_order_optimality():
    """The directional derivative of the cost vanishes for admissible perturbations.

    With ``delta c = phi`` (smooth bump, so ``delta u = phi''`` and the end state is unchanged),
    ``dJ = 2 int q (y - y_d)(phi - h/g phi'') + r u phi'' dt`` must be 0 at the optimum. This checks
    the whole closed form against the cost functional, without the Riccati derivation. The test
    is shown to have power by evaluating the same quantity on a plan optimal for another ``R``.
    """
    tb, zb, _ = walking_reference()
    q, r = 1.0, 0.1
    t = np.linspace(0.0, tb[-1] + 4.0, 160001)

    def ratio(plan, a_t, b_t):
        sel = (t >= a_t) & (t <= b_t)
        tt = t[sel]
        s = (tt - a_t) / (b_t - a_t)
        w = math.pi / (b_t - a_t)
        phi = np.sin(math.pi * s) ** 4
        phi_dd = w * w * (12.0 * np.sin(math.pi * s) ** 2 * np.cos(math.pi * s) ** 2
                          - 4.0 * np.sin(math.pi * s) ** 4)
        dy = phi - H / G * phi_dd
        e = plan.zmp[sel] - plan.zmp_reference[sel]
        u = plan.com_acceleration[sel]
        dj = 2.0 * np.trapezoid(q * e * dy[:, None] + r * u * phi_dd[:, None], tt, axis=0)
        scale = 2.0 * np.sqrt(np.trapezoid(q * e**2 + r * u**2, tt, axis=0)
                              * np.trapezoid(q * dy**2 + r * phi_dd**2, tt))
        return np.max(np.abs(dj) / scale)

    plan = plan_zmp_trajectory(tb, zb, H, t, (0.0, 0.0), weights=ZmpPlannerWeights(q, r))
    other = plan_zmp_trajectory(tb, zb, H, t, (0.0, 0.0), weights=ZmpPlannerWeights(q, 2 * r))
    windows = [(0.2, 1.4), (2.0, 3.1), (4.55, 5.05), (6.0, 9.0), (tb[-1] - 0.7, tb[-1] + 1.3)]
    for a_t, b_t in windows:
        assert ratio(plan, a_t, b_t) < 1e-6
        assert ratio(other, a_t, b_t) > 1e-3


def test_translation_equivariance():
    """Shifting the reference and the initial CoM shifts the plan (axes are independent)."""
    tb, zb, _ = walking_reference(n_steps=2)
    t = np.linspace(0.0, tb[-1] + 1.0, 57)
    base = plan_zmp_trajectory(tb, zb, H, t, (0.01, 0.02), (0.1, 0.0))
    shift = np.array([3.0, -1.5])
    moved = plan_zmp_trajectory(tb, zb + shift, H, t, np.array([0.01, 0.02]) + shift, (0.1, 0.0))
    np.testing.assert_allclose(moved.com, base.com + shift, atol=1e-12)
    np.testing.assert_allclose(moved.com_acceleration, base.com_acceleration, atol=1e-12)
    swapped = plan_zmp_trajectory(tb, zb[:, ::-1], H, t, (0.02, 0.01), (0.0, 0.1))
    np.testing.assert_allclose(swapped.com, base.com[:, ::-1], atol=1e-14)


@st.composite
def random_problem(draw):
    """Random piecewise-linear reference, initial state, height and weights."""
    k = draw(st.integers(1, 6))
    durations = draw(st.lists(st.floats(0.05, 1.0), min_size=k - 1, max_size=k - 1))
    t0 = draw(st.floats(-2.0, 2.0))
    tb = t0 + np.concatenate([[0.0], np.cumsum(durations)])
    zb = np.array(draw(st.lists(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)),
                                min_size=k, max_size=k)))
    x0 = draw(st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)))
    v0 = draw(st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)))
    h = draw(st.floats(0.5, 1.2))
    q = draw(st.floats(0.1, 10.0))
    r = draw(st.sampled_from([0.0, 1e-3, 1e-2, 0.1, 1.0])) * q  # R = 0: double closed-loop pole
    return tb, zb, x0, v0, h, q, r


@settings(max_examples=20, deadline=None)
@given(random_problem())
def test_property_matches_independent_solution(problem):
    """Closed form == RK4 reference on random piecewise-linear references (any weights)."""
    tb, zb, x0, v0, h, q, r = problem
    t_ref, com_ref, vel_ref, acc_ref = reference_solution(tb, zb, h, x0, v0, q=q, r=r,
                                                          tail=1.5, dt=5e-3)
    plan = plan_zmp_trajectory(tb, zb, h, t_ref, x0, v0, weights=ZmpPlannerWeights(q, r))
    assert np.max(np.abs(plan.com - com_ref)) < 1e-8  # RK4 at 5 ms: ~1e-11 m
    assert np.max(np.abs(plan.com_velocity - vel_ref)) < 1e-7
    assert np.max(np.abs(plan.com_acceleration - acc_ref)) < 1e-6


TB = [0.0, 1.0, 2.0]
ZB = [[0.0, 0.0], [0.1, 0.05], [0.2, 0.0]]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"t_breaks": [0.0, 1.0, 1.0]}, "strictly increasing"),
        ({"t_breaks": [0.0, 2.0, 1.0]}, "strictly increasing"),
        ({"t_breaks": [0.0, np.nan, 2.0]}, "not finite"),
        ({"t_breaks": []}, "empty"),
        ({"t_breaks": [[0.0, 1.0, 2.0]]}, "shape"),
        ({"zmp_breaks": [[0.0, 0.0], [0.1, 0.05]]}, "shape"),
        ({"zmp_breaks": [[0.0, 0.0, 0.0]] * 3}, "shape"),
        ({"zmp_breaks": [[0.0, 0.0], [np.nan, 0.05], [0.2, 0.0]]}, "not finite"),
        ({"zmp_breaks": "abc"}, "not numeric"),
        ({"com_height": 0.0}, "com_height"),
        ({"com_height": -0.8}, "com_height"),
        ({"com_height": np.nan}, "com_height"),
        ({"gravity": 0.0}, "gravity"),
        ({"t_eval": [-0.1, 0.5]}, "before the plan start"),
        ({"t_eval": [0.5, np.inf]}, "not finite"),
        ({"t_eval": [[0.5]]}, "shape"),
        ({"initial_com": [0.0, 0.0, 0.0]}, "initial_com"),
        ({"initial_com": [np.nan, 0.0]}, "not finite"),
        ({"initial_com_velocity": [0.0]}, "initial_com_velocity"),
        ({"weights": ZmpPlannerWeights(0.0, 0.1)}, "zmp_tracking"),
        ({"weights": ZmpPlannerWeights(1.0, -0.1)}, "com_acceleration"),
        ({"weights": (1.0, 0.1)}, "ZmpPlannerWeights"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    """Malformed inputs raise InvalidInputError naming the problem."""
    args = {"t_breaks": TB, "zmp_breaks": ZB, "com_height": H, "t_eval": [0.0, 0.5, 3.0],
            "initial_com": [0.0, 0.0]}
    args.update(kwargs)
    with pytest.raises(InvalidInputError, match=match):
        plan_zmp_trajectory(**args)
