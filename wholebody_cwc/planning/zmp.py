"""ZMP planner baseline: closed-form LQR ZMP tracking on the linear inverted pendulum.

This is the baseline that Dai & Tedrake (Humanoids 2016) compare against, their reference [28]:
R. Tedrake, S. Kuindersma, R. Deits and K. Miura, "A closed-form solution for real-time ZMP gait
generation and feedback stabilization", Humanoids 2015, pp. 936-940. Equation numbers below are
those of that paper, as cross-referenced by Drake's ``ZmpPlanner`` (which is *not* a dependency).

Model (per horizontal axis; x and y decouple and share every matrix), Eq. (1)-(2)::

    x = [c; cdot]          state: CoM position [m] and velocity [m/s]
    u = cddot              input: CoM acceleration [m/s^2]
    xdot = A x + B u,      A = [[0, 1], [0, 0]],  B = [[0], [1]]
    y = C x + D u,         C = [1, 0],  D = -h/g     (y: ZMP of the LIPM [m], h: CoM height [m])

Cost, for a ZMP reference ``y_d(t)`` held at its final value ``y_f`` after the last break ``t_f``::

    J = xbar(t_f)^T S1 xbar(t_f) + integral_{t_0}^{t_f} (y - y_d)^T Q (y - y_d) + u^T R u dt,

with ``xbar = x - [y_f; 0]`` and ``ybar_d = y_d - y_f``. ``S1`` is the infinite-horizon LQR
solution, so ``J`` equals the infinite-horizon cost with ``y_d = y_f`` after ``t_f``: the plan ends
with the CoM at rest over the last ZMP (it converges there exponentially after ``t_f``).

Closed form (Eq. (9)-(14), (20), (23)-(25), (28), (35)-(36); Algorithms 1 and 2 of the paper)::

    Q1 = C^T Q C,  R1 = R + D^T Q D,  N = C^T Q D                              (9)-(11)
    0 = Q1 + S1 A + A^T S1 - (N + S1 B) R1^-1 (N + S1 B)^T   (algebraic Riccati, solved once)
    K = -R1^-1 (N + S1 B)^T,   A_cl = A + B K                                 (closed loop)
    V(x, t) = xbar^T S1 xbar + xbar^T s2(t) + s3(t)                           (value function)
    u*(x, t) = K xbar + k2(t)                                                 (20)
    s2dot = A2 s2 + B2 ybar_d,  s2(t_f) = 0                                   (23)
    A2 = (N + S1 B) R1^-1 B^T - A^T = -A_cl^T,  B2 = 2 (C^T - (N + S1 B) R1^-1 D) Q   (24)
    k2(t) = -1/2 R1^-1 B^T s2(t) + R1^-1 D^T Q ybar_d(t)                      (28)

On segment ``j`` (``tau = t - t_j`` in ``[0, dt_j]``) the reference is a polynomial
``ybar_d = sum_k a_jk tau^k`` and both passes are exponential-plus-polynomial, Eq. (25), (35)-(36)::

    s2(tau)   = e^{A2 (tau - dt_j)} alpha_j + sum_k beta_jk tau^k                   (backward)
    xbar(tau) = e^{A_cl tau} gamma_j + X e^{A2 (tau - dt_j)} alpha_j + sum_k xi_jk tau^k  (forward)

where the polynomial coefficients come from the usual back-substitution
(``beta_jd = -A2^-1 B2 a_jd``, ``beta_jk = A2^-1 ((k+1) beta_j,k+1 - B2 a_jk)``; the same for ``xi``
with ``A_cl`` and the polynomial part of ``B k2``), ``X`` solves the Sylvester equation
``A_cl X - X A2 = 1/2 B R1^-1 B^T``, and ``alpha_j``, ``gamma_j`` are fixed by continuity of ``s2``
at ``t_j+1`` (backward, from ``s2(t_f) = 0``) and of ``xbar`` at ``t_j`` (forward, from the initial
state). The cost is linear in the number of segments. Two implementation choices differ from
Drake but not in the result: the exponential of ``s2`` is anchored at the *end* of each segment
(``alpha_j`` here is Drake's ``e^{A2 dt_j} alpha_j``), so only decaying exponentials
``e^{A_cl s}``, ``s >= 0``, are ever formed (evaluated exactly by Cayley-Hamilton, ``_expm2``), and
the forward pass decouples Drake's 8x8 augmented system with ``X``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..exceptions import InvalidInputError

__all__ = ["ZmpPlannerWeights", "ZmpTrajectory", "plan_zmp_trajectory"]

_POLY_DEGREE = 1  # the public API takes piecewise-linear references; the solver is degree-generic


@dataclass(frozen=True)
class ZmpPlannerWeights:
    """Weights of the ZMP-tracking LQR cost ``(y - y_d)^T Q (y - y_d) + u^T R u`` (per axis).

    The defaults are Drake's ``ZmpPlanner::Plan`` defaults, ``Qy = I`` and ``R = 0.1 I``. Only the
    ratio ``R / Q`` [s^4] changes the optimal trajectory; a smaller ratio tracks the ZMP reference
    more tightly at the price of larger CoM accelerations. These defaults track *loosely*: on a
    walk with h = 0.877 m, 0.8 s single / 0.4 s double support and 0.25 m steps the ZMP strays up
    to ~8 cm from the stance-foot centre in single support (~3.7 cm at R/Q = 1e-2, ~6 mm at 1e-3,
    ~0.7 mm at 1e-4). ``R = 0`` tracks exactly once the start-up transient has decayed (the
    closed loop then has a double pole at ``-sqrt(g/h)``, the mirror of the LIPM's unstable zero).

    Attributes:
        zmp_tracking: ``Q``, weight on the squared ZMP tracking error [1/m^2]. Must be > 0.
        com_acceleration: ``R``, weight on the squared CoM acceleration [s^4/m^2]. Must be >= 0
            (``R = 0`` is well posed because the ZMP output already penalises ``u`` via ``D``).
    """

    zmp_tracking: float = 1.0
    com_acceleration: float = 0.1


@dataclass(frozen=True, eq=False)
class ZmpTrajectory:
    """Optimal LIPM CoM trajectory sampled at the requested times (arrays are read-only).

    Attributes:
        t: (N,) sample times [s], as requested.
        com: (N, 2) horizontal CoM position [m].
        com_velocity: (N, 2) horizontal CoM velocity [m/s].
        com_acceleration: (N, 2) horizontal CoM acceleration [m/s^2].
        zmp: (N, 2) ZMP of the LIPM, ``com - h/g * com_acceleration`` [m].
        zmp_reference: (N, 2) desired ZMP ``y_d(t)`` [m] (piecewise linear, held after the end).
    """

    t: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    com_acceleration: np.ndarray
    zmp: np.ndarray
    zmp_reference: np.ndarray


@dataclass(frozen=True)
class _LipmLqr:
    """Time-invariant part of the closed-form solution (per axis, 2 states, 1 input).

    Attributes:
        s1: (2, 2) quadratic term ``S1`` of the value function (algebraic Riccati solution).
        k: (1, 2) feedback gain ``K`` [1/s^2, 1/s].
        a_cl: (2, 2) closed-loop matrix ``A + B K``.
        b2: (2, 1) ``B2`` of Eq. (24).
        g_s2: (1, 2) ``-1/2 R1^-1 B^T``: the ``s2`` part of ``k2``, Eq. (28).
        g_y: ``R1^-1 D^T Q``: the ``ybar_d`` part of ``k2``, Eq. (28) [1/s^2].
        x_sylv: (2, 2) ``X`` with ``A_cl X - X A2 = -B g_s2``.
    """

    s1: np.ndarray
    k: np.ndarray
    a_cl: np.ndarray
    b2: np.ndarray
    g_s2: np.ndarray
    g_y: float
    x_sylv: np.ndarray


def _lipm_lqr(com_height: float, gravity: float, weights: ZmpPlannerWeights) -> _LipmLqr:
    """Solve the time-invariant part of the LQR, Eq. (9)-(14), (24) and the forward-pass ``X``.

    Args:
        com_height: CoM height ``h`` above the ZMP plane [m], > 0.
        gravity: Gravitational acceleration ``g`` [m/s^2], > 0.
        weights: Cost weights ``Q`` [1/m^2] and ``R`` [s^4/m^2].

    Returns:
        The matrices shared by every segment and both axes.
    """
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[1.0, 0.0]])
    d = np.array([[-com_height / gravity]])
    q = np.array([[float(weights.zmp_tracking)]])
    r = np.array([[float(weights.com_acceleration)]])
    q1 = c.T @ q @ c
    r1 = r + d.T @ q @ d
    n = c.T @ q @ d
    s1 = scipy.linalg.solve_continuous_are(a, b, q1, r1, s=n)
    s1 = 0.5 * (s1 + s1.T)
    r1i = np.linalg.inv(r1)
    nb = n + s1 @ b  # (2, 1)
    k = -r1i @ nb.T
    a_cl = a + b @ k
    a2 = -a_cl.T  # == nb R1^-1 B^T - A^T, Eq. (24)
    b2 = 2.0 * (c.T - nb @ r1i @ d) @ q
    g_s2 = -0.5 * r1i @ b.T
    g_y = float((r1i @ d.T @ q)[0, 0])
    x_sylv = scipy.linalg.solve_sylvester(a_cl, -a2, -b @ g_s2)
    return _LipmLqr(s1=s1, k=k, a_cl=a_cl, b2=b2, g_s2=g_s2, g_y=g_y, x_sylv=x_sylv)


def _expm2(m: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Exact ``e^{m t}`` of a real 2x2 matrix for many times at once (no Pade approximation).

    With ``mu = tr(m)/2``, ``delta = sqrt(mu^2 - det m)`` (complex if needed) and eigenvalues
    ``lambda_1,2 = mu +- delta``, Cayley-Hamilton gives
    ``e^{m t} = c(t) I + s(t) (m - mu I)`` with ``c = (e^{lambda_1 t} + e^{lambda_2 t}) / 2`` and
    ``s = (e^{lambda_1 t} - e^{lambda_2 t}) / (2 delta)``; a Taylor series in ``delta t`` replaces
    the quotient where ``|delta t|`` is small (repeated eigenvalues included).

    Args:
        m: (2, 2) real matrix [1/s].
        t: (N,) times [s]; for a stable ``m`` and ``t >= 0`` nothing can overflow.

    Returns:
        (N, 2, 2) matrix exponentials.
    """
    t = np.asarray(t, dtype=float)
    mu = 0.5 * (m[0, 0] + m[1, 1])
    det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    delta = np.sqrt(complex(mu * mu - det))
    z = delta * t
    small = np.abs(z) < 1e-3
    lam1, lam2 = mu + delta, mu - delta
    with np.errstate(over="ignore", invalid="ignore"):
        e1, e2 = np.exp(lam1 * t), np.exp(lam2 * t)
        c = 0.5 * (e1 + e2)
        s = np.where(small, 0.0, (e1 - e2) / (2.0 * delta if delta != 0 else 1.0))
    e_mu = np.exp(mu * t)
    z2 = z * z
    c = np.where(small, e_mu * (1.0 + z2 / 2.0 + z2 * z2 / 24.0), c).real
    s = np.where(small, e_mu * t * (1.0 + z2 / 6.0 + z2 * z2 / 120.0), s).real
    return c[:, None, None] * np.eye(2) + s[:, None, None] * (m - mu * np.eye(2))


def _polynomial_particular(m: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Polynomial solution ``p(tau) = sum_k p_k tau^k`` of ``p' = m p + sum_k rhs_k tau^k``.

    Args:
        m: (2, 2) invertible system matrix.
        rhs: (deg+1, 2, n_axes) coefficients of the forcing polynomial, ascending powers.

    Returns:
        (deg+1, 2, n_axes) coefficients ``p_k`` (``p_deg = -m^-1 rhs_deg``,
        ``p_k = m^-1 ((k+1) p_k+1 - rhs_k)``).
    """
    m_inv = np.linalg.inv(m)
    p = np.zeros_like(rhs)
    deg = rhs.shape[0] - 1
    p[deg] = -m_inv @ rhs[deg]
    for kk in range(deg - 1, -1, -1):
        p[kk] = m_inv @ ((kk + 1) * p[kk + 1] - rhs[kk])
    return p


def _poly_eval(coeffs: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Evaluate per-sample polynomials.

    Args:
        coeffs: (N, deg+1, ...) ascending coefficients, one polynomial per sample.
        tau: (N,) local times [s].

    Returns:
        (N, ...) values ``sum_k coeffs[:, k] tau^k``.
    """
    powers = tau[:, None] ** np.arange(coeffs.shape[1])[None, :]
    return np.einsum("nk,nk...->n...", powers, coeffs)


def _as_finite_array(name: str, value: object, shape: tuple[int | None, ...], hint: str
                     ) -> np.ndarray:
    """Convert ``value`` to a float array of the given shape (``None`` = any length) or raise.

    Args:
        name: Argument name used in the error message.
        value: User input.
        shape: Expected shape; ``None`` entries match any size.
        hint: How to fix the input, appended to the error message.

    Returns:
        A new float64 array.

    Raises:
        InvalidInputError: Not numeric, wrong shape, or not finite.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name}={value!r} is not numeric; expected a float array of shape "
            f"{_shape_str(shape)}. {hint}") from exc
    if arr.ndim != len(shape) or any(
            s is not None and s != n for s, n in zip(shape, arr.shape, strict=True)):
        raise InvalidInputError(
            f"{name} has shape {arr.shape}; expected {_shape_str(shape)}. {hint}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InvalidInputError(
            f"{name}[{', '.join(map(str, bad))}] = {arr[tuple(bad)]} is not finite; expected "
            f"finite values (no NaN/inf). {hint}")
    return arr


def _shape_str(shape: tuple[int | None, ...]) -> str:
    """Format an expected shape, ``None`` shown as ``K``/``N``.

    Args:
        shape: Expected shape.

    Returns:
        Human-readable shape such as ``(K, 2)``.
    """
    return "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1
                                                                          else "") + ")"


def _positive_scalar(name: str, value: object, unit: str, allow_zero: bool = False) -> float:
    """Validate a finite positive (or non-negative) scalar.

    Args:
        name: Argument name used in the error message.
        value: User input.
        unit: Physical unit, for the message.
        allow_zero: Accept 0.

    Returns:
        The value as float.

    Raises:
        InvalidInputError: Not a finite scalar in range.
    """
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}={value!r} is not a number; expected a float [{unit}].") \
            from exc
    ok = np.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        rel = ">= 0" if allow_zero else "> 0"
        raise InvalidInputError(
            f"{name}={value!r} is out of range; expected a finite value {rel} [{unit}].")
    return v


def plan_zmp_trajectory(t_breaks, zmp_breaks, com_height, t_eval, initial_com,
                        initial_com_velocity=(0.0, 0.0), gravity=9.81,
                        weights=ZmpPlannerWeights()) -> ZmpTrajectory:
    """Plan the LQR-optimal LIPM CoM trajectory tracking a piecewise-linear ZMP reference.

    Closed-form solution of Tedrake et al. 2015 (see the module docstring for the equations):
    one algebraic Riccati solve, then one backward pass for ``s2`` (Algorithm 1) and one forward
    pass for the CoM state (Algorithm 2), segment by segment, each an exponential plus a
    polynomial; the result is exact up to floating point at any ``t_eval`` (no time stepping).

    Args:
        t_breaks: (K,) strictly increasing break times [s], K >= 1. The plan starts at
            ``t_breaks[0]``.
        zmp_breaks: (K, 2) desired ZMP at the breaks [m]; ``y_d`` interpolates them linearly and is
            held at ``zmp_breaks[-1]`` after ``t_breaks[-1]`` (the terminal target: CoM at rest
            over it).
        com_height: CoM height ``h`` above the ground [m], > 0 (constant, LIPM).
        t_eval: (N,) times at which to sample the plan [s], each >= ``t_breaks[0]``; any order,
            non-uniform spacing allowed, times after ``t_breaks[-1]`` show the convergence to rest.
        initial_com: (2,) horizontal CoM position at ``t_breaks[0]`` [m].
        initial_com_velocity: (2,) horizontal CoM velocity at ``t_breaks[0]`` [m/s].
        gravity: Gravitational acceleration ``g`` [m/s^2], > 0.
        weights: LQR weights ``Q`` [1/m^2] and ``R`` [s^4/m^2]; defaults are Drake's.

    Returns:
        The trajectory sampled at ``t_eval``.

    Raises:
        InvalidInputError: Malformed input (shape, NaN/inf, non-increasing breaks, ``h <= 0``,
            ``g <= 0``, bad weights, ``t_eval`` before ``t_breaks[0]``).
    """
    tb = _as_finite_array("t_breaks", t_breaks, (None,),
                          "Pass a 1-D array of break times in seconds.")
    if tb.size == 0:
        raise InvalidInputError("t_breaks is empty; expected at least one break time [s]. "
                                "Pass e.g. t_breaks=[0.0] for a standing plan.")
    zb = _as_finite_array("zmp_breaks", zmp_breaks, (tb.size, 2),
                          f"Pass one (x, y) ZMP point in metres per break time ({tb.size} rows).")
    steps = np.diff(tb)
    if np.any(steps <= 0.0):
        i = int(np.argmax(steps <= 0.0))
        raise InvalidInputError(
            f"t_breaks is not strictly increasing: t_breaks[{i}]={tb[i]} >= "
            f"t_breaks[{i + 1}]={tb[i + 1]}; expected strictly increasing times [s]. Sort the "
            "breaks and merge duplicates (a ZMP jump needs a short ramp, not a repeated time).")
    h = _positive_scalar("com_height", com_height, "m")
    g = _positive_scalar("gravity", gravity, "m/s^2")
    if not isinstance(weights, ZmpPlannerWeights):
        raise InvalidInputError(f"weights={weights!r} is not a ZmpPlannerWeights; construct one, "
                                "e.g. ZmpPlannerWeights(zmp_tracking=1.0, com_acceleration=0.1).")
    _positive_scalar("weights.zmp_tracking", weights.zmp_tracking, "1/m^2")
    _positive_scalar("weights.com_acceleration", weights.com_acceleration, "s^4/m^2",
                     allow_zero=True)
    te = _as_finite_array("t_eval", t_eval if np.ndim(t_eval) else [t_eval], (None,),
                          "Pass a 1-D array of sample times in seconds.")
    if np.any(te < tb[0]):
        i = int(np.argmax(te < tb[0]))
        raise InvalidInputError(
            f"t_eval[{i}]={te[i]} is before the plan start t_breaks[0]={tb[0]}; expected every "
            "sample time in [t_breaks[0], inf) [s]. Drop earlier samples or shift the breaks.")
    c0 = _as_finite_array("initial_com", initial_com, (2,), "Pass the (x, y) CoM in metres.")
    v0 = _as_finite_array("initial_com_velocity", initial_com_velocity, (2,),
                          "Pass the (x, y) CoM velocity in m/s.")

    lqr = _lipm_lqr(h, g, weights)
    n_seg = tb.size - 1  # finite segments; segment index n_seg is the tail [t_f, inf)
    n_ax = 2
    deg = _POLY_DEGREE
    y_f = zb[-1]

    # Reference polynomials in ybar coordinates, (n_seg+1, deg+1, 1, n_ax); the tail is zero.
    dt = np.append(steps, 0.0)
    a_ref = np.zeros((n_seg + 1, deg + 1, 1, n_ax))
    a_ref[:n_seg, 0, 0] = zb[:-1] - y_f
    if n_seg:
        a_ref[:n_seg, 1, 0] = (zb[1:] - zb[:-1]) / steps[:, None]

    a2 = -lqr.a_cl.T
    exp_cl = _expm2(lqr.a_cl, dt)  # e^{A_cl dt_j}

    # Backward pass (Algorithm 1): s2 on segment j = e^{A2 (tau - dt_j)} alpha_j + beta_j(tau).
    alpha = np.zeros((n_seg + 1, 2, n_ax))
    beta = np.zeros((n_seg + 1, deg + 1, 2, n_ax))
    s2_next = np.zeros((2, n_ax))  # s2(t_f) = 0
    for j in range(n_seg - 1, -1, -1):
        beta[j] = _polynomial_particular(a2, lqr.b2[None] @ a_ref[j])
        alpha[j] = s2_next - np.einsum("k,k...->...", dt[j] ** np.arange(deg + 1), beta[j])
        s2_next = exp_cl[j].T @ alpha[j] + beta[j, 0]  # e^{-A2 dt_j} = e^{A_cl^T dt_j}

    # Forward pass (Algorithm 2): xbar on segment j = e^{A_cl tau} gamma_j + X e^{A2(tau-dt_j)}
    # alpha_j + xi_j(tau), with xi_j the polynomial response to the polynomial part of B k2.
    b = np.array([[0.0], [1.0]])
    xi = np.zeros((n_seg + 1, deg + 1, 2, n_ax))
    gamma = np.zeros((n_seg + 1, 2, n_ax))
    x_bar = np.stack([c0 - y_f, v0])  # (2 states, n_ax)
    for j in range(n_seg):
        kappa = lqr.g_s2[None] @ beta[j] + lqr.g_y * a_ref[j]  # (deg+1, 1, n_ax)
        xi[j] = _polynomial_particular(lqr.a_cl, b[None] @ kappa)
        gamma[j] = x_bar - lqr.x_sylv @ (exp_cl[j].T @ alpha[j]) - xi[j, 0]
        x_bar = (exp_cl[j] @ gamma[j] + lqr.x_sylv @ alpha[j]
                 + np.einsum("k,k...->...", dt[j] ** np.arange(deg + 1), xi[j]))
    gamma[n_seg] = x_bar  # tail: xbar = e^{A_cl tau} xbar(t_f), s2 = 0, ybar_d = 0

    # Evaluation at t_eval.
    seg = np.minimum(np.searchsorted(tb, te, side="right") - 1, n_seg)
    tau = te - tb[seg]
    back = np.where(seg < n_seg, np.maximum(dt[seg] - tau, 0.0), 0.0)
    e_fwd = _expm2(lqr.a_cl, tau)
    e_back_t = np.swapaxes(_expm2(lqr.a_cl, back), 1, 2)
    mode = e_back_t @ alpha[seg]  # e^{A2 (tau - dt_j)} alpha_j, (N, 2, n_ax); zero on the tail
    xs = e_fwd @ gamma[seg] + lqr.x_sylv[None] @ mode + _poly_eval(xi[seg], tau)
    s2 = mode + _poly_eval(beta[seg], tau)
    y_bar_d = _poly_eval(a_ref[seg], tau)[:, 0]  # (N, n_ax)
    u = (lqr.k[None] @ xs)[:, 0] + (lqr.g_s2[None] @ s2)[:, 0] + lqr.g_y * y_bar_d

    com = xs[:, 0] + y_f
    zmp = com - (h / g) * u
    out = {"t": te, "com": com, "com_velocity": xs[:, 1], "com_acceleration": u, "zmp": zmp,
           "zmp_reference": y_bar_d + y_f}
    for arr in out.values():
        arr.setflags(write=False)
    return ZmpTrajectory(**out)
