"""Task-space inverse dynamics: one small dense QP a control step, solved by ProxSuite.

The physical unknowns are the generalized accelerations ``a = [a_b; a_j]`` (nv: 6 of the
floating base, nv - 6 of the joints) and the contact forces ``f = m|g| f̂`` at the sole corners
(3 per corner, world axes; scaled by the weight m|g| for conditioning). The six unactuated rows
of the dynamics, ``M_b a + h_b = J_b^T f`` (the Newton–Euler equations of the base, whose sum
over the robot is the centroidal dynamics of eq. 4 of the paper), are **solved for the base
acceleration** and eliminated::

    a_b = M_bb^{-1} (J_b^T f - h_b - M_bj a_j),        a = E x + e_0,

so the decision variables are ``x = [a_j; f̂]`` and the QP has no equality row. The joint
torques are implied, ``τ = M_j a + h_j - J_j^T f`` (an affine function of x), and computed
from the solution afterwards::

    min_x   Σ_tasks w_i |J_i a + J̇_i v - a*_i|²  +  w_c |ḣ_G(f) - ḣ_G*|² / m²
            +  w_f |f̂ - f̂_ff|²  +  w_τ |τ(x) - τ_ff|² / τ_s²  +  ε |a|²
    s.t.    -τ_max <= M_j a + h_j - J_j^T f <= τ_max                (URDF effort limits)
            2 (q_min - q - v T) / T² <= a_j <= 2 (q_max - q - v T) / T²   (URDF joint ranges)
            d_k·f_p <= μ cos(π/n) n·f_p,  n·f_p >= 0                 (n-facet friction pyramid
                                                                    inscribed in each corner
                                                                    p's cone, eq. 1)
            n·f_p = 0 (and hence f_p = 0) at the corners of a foot not in contact

Point forces at the corners inside their pyramids keep the CoP inside the sole. The tasks, each
with feedback on the measured state (``*`` desired accelerations of PD form
``a* = a_ff + K_p e + K_d ė``):

* centroidal momentum: with the base rows satisfied, ``A_G a + Ȧ_G v = ḣ_G`` equals the
  contact wrench about the CoM plus gravity, ``Σ_p [f_p; (p - r) × f_p] + [m g; 0]`` (eq. 4),
  so the task is written on the forces alone: linear part ``m r̈*`` from the plan's CoM
  (r, ṙ, r̈), angular part ``k̇_G* = k̇_G,plan + K_k (k_G,plan - k_G)``;
* each stance sole: its spatial acceleration ``= -K_d,c v_sole + K_p,c (anchor ⊖ pose)``
  (the anchor is the pose where it touched down);
* each swing sole: the motion's sole trajectory (pose, velocity, acceleration);
* the torso's orientation, and the posture (joint angles) of the motion;
* the feed-forward: point forces and joint torques of the motion's dynamics
  (:meth:`~wholebody_cwc.WholeBodyMotion.dynamics`) as regularization targets.

The measured CoM and centroidal momentum come from the joint-space mass matrix: its first six
rows are the whole robot's composite inertia at the root, ``h_root = M_b v``.

:class:`ControllerQP` builds the problem (a :class:`QPData`, assembled with one stacked
least-squares matrix, no per-row Python loop) from one Pinocchio pass a step (kinematics with
the drift ``a = 0``, joint Jacobians, CRBA, non-linear effects), and :meth:`ControllerQP.solve`
solves it with ``proxsuite.proxqp.dense.QP``, created once and **updated** every step (same
dimensions and sparsity: inactive corners keep their variables, bounded to zero),
warm-started from the previous control step's primal and dual solution. ProxQP 0.8 crashes when
the warm-start option is set before the first solve: the first solve is cold, then the option
is switched on.
"""

from __future__ import annotations

import copy
import logging
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError, SimulationError
from ..wholebody.foot_schedule import FEET
from .controller_kernels import GAIN_NAMES, assemble, kernel_cached

#: ProxQP's "infinite" bound.
INFINITY = 1e20
#: ProxQP's primal and dual infeasibility tolerances.
INFEASIBILITY_TOLERANCE = 1e-12


def check_number(owner: str, name: str, value, unit: str = "", minimum: float = 0.0,
                 strict: bool = False, maximum: float | None = None, fix: str = "") -> float:
    """``value`` as a float, or an :class:`InvalidInputError` naming it.

    Args:
        owner: The class whose field it is (for the message).
        name: The field.
        value: The value given.
        unit: Its unit (for the message), e.g. ``"[s]"``.
        minimum: Its smallest allowed value (``strict``: excluded).
        strict: Whether ``minimum`` itself is refused.
        maximum: Its largest allowed value (None: no bound).
        fix: How to fix it (default: "pass a finite number in that range").

    Raises:
        InvalidInputError: not a real number, NaN, infinite, or out of range.
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if isinstance(value, bool):
        number = float("nan")
    low_ok = number > minimum if strict else number >= minimum
    high_ok = maximum is None or number <= maximum
    if not (np.isfinite(number) and low_ok and high_ok):
        expected = f"{'>' if strict else '>='} {minimum:g}"
        if maximum is not None:
            expected += f" and <= {maximum:g}"
        raise InvalidInputError(
            f"{owner}.{name} = {value!r}; expected a finite number {expected}"
            f"{' ' + unit if unit else ''}. {fix or 'Pass a finite number in that range.'}"
        )
    return number


@dataclass(frozen=True)
class ControllerGains:
    """Gains [1/s^2, 1/s] and weights [-] of the inverse-dynamics tasks.

    Attributes:
        com_kp: CoM stiffness K_p [1/s^2].
        com_kd: CoM damping K_d [1/s].
        momentum_kp: Angular momentum gain K_k [1/s].
        foot_kp: Swing sole stiffness [1/s^2].
        foot_kd: Swing sole damping [1/s].
        contact_kp: Stance sole stiffness towards its touchdown pose [1/s^2].
        contact_kd: Stance sole damping [1/s].
        torso_kp: Torso orientation stiffness [1/s^2].
        torso_kd: Torso orientation damping [1/s].
        posture_kp: Joint posture stiffness [1/s^2].
        posture_kd: Joint posture damping [1/s].
        w_com: Weight of the linear momentum rows (in CoM acceleration, m/s^2).
        w_momentum: Weight of the angular momentum rows (k̇_G / m, m^2/s^2).
        w_contact: Weight of a stance sole's acceleration.
        w_swing: Weight of a swing sole's acceleration.
        w_torso: Weight of the torso's angular acceleration.
        w_posture: Weight of the joint accelerations.
        w_force: Weight of the point forces' distance to the feed-forward (in units of m|g|).
        w_torque: Weight of the torques' distance to the feed-forward (over ``torque_scale``).
        torque_scale: τ_s [N m].
        w_regularization: ε on |a|^2.
        friction_safety: Factor (<= 1) on the friction pyramid's inscribed coefficient.
        friction_facets: Facets of each corner's friction pyramid (inscribed in the cone: its
            inscribed circle has radius μ cos(π / n), 0.92 μ for 8; the plan's 4-edge inner
            pyramid has μ/√2, 0.71 μ, too little for a stance on a 15 deg block with μ = 0.4).
        limit_horizon: Horizon T of the joint-range bounds on the accelerations [s].
        limit_margin: Margin kept from the URDF joint ranges [rad].
        min_normal_force: Lower bound on a contact corner's normal force [N].
        eps_abs: ProxQP absolute tolerance.
        max_iterations: ProxQP's iteration cap per solve (its default, 10 000, let a
            struggling controller spend seconds a step: a warm start takes ~2, a cold one ~300).
        max_inner_iterations: ProxQP's cap on the inner (semi-smooth Newton) iterations of
            each of those (``max_iter_in``; its default, 1500, let one cold solve of a pushed
            robot past recovery take 10 s: up to 1000 x 1500 iterations).
    """

    com_kp: float = 40.0
    com_kd: float = 13.0
    momentum_kp: float = 10.0
    foot_kp: float = 600.0
    foot_kd: float = 50.0
    contact_kp: float = 0.0
    contact_kd: float = 30.0
    torso_kp: float = 200.0
    torso_kd: float = 28.0
    posture_kp: float = 100.0
    posture_kd: float = 20.0
    w_com: float = 100.0
    w_momentum: float = 0.05
    w_contact: float = 100.0
    w_swing: float = 10.0
    w_torso: float = 1.0
    w_posture: float = 0.001
    w_force: float = 1e-3
    w_torque: float = 1e-4
    torque_scale: float = 100.0
    w_regularization: float = 1e-6
    friction_safety: float = 0.95
    friction_facets: int = 8
    limit_horizon: float = 0.05
    limit_margin: float = 0.005
    min_normal_force: float = 0.0
    eps_abs: float = 1e-6
    max_iterations: int = 1000
    max_inner_iterations: int = 1500

    #: Fields that must be > 0 (the others must be >= 0): the Hessian's regularization, the
    #: torque scale, the joint-range horizon and the solver tolerance.
    POSITIVE = ("w_force", "w_regularization", "torque_scale", "limit_horizon", "eps_abs",
                "friction_safety")

    def __post_init__(self) -> None:
        """Validate: every gain and weight finite and >= 0 (some > 0), the pyramid sane.

        Raises:
            InvalidInputError: the message names the field, its value and the fix.
        """
        from dataclasses import fields

        for item in fields(self):
            if item.name in ("friction_facets", "max_iterations", "max_inner_iterations"):
                continue
            value = check_number(
                "ControllerGains", item.name, getattr(self, item.name),
                minimum=0.0, strict=item.name in self.POSITIVE,
                maximum=1.0 if item.name == "friction_safety" else None,
                fix=("it keeps the QP's Hessian positive definite / the problem scaled; use "
                     "the default" if item.name in self.POSITIVE else
                     "gains and weights cannot be negative; use 0 to switch a term off"))
            object.__setattr__(self, item.name, value)
        for name, default in (("max_iterations", 1000), ("max_inner_iterations", 1500)):
            cap = getattr(self, name)
            if isinstance(cap, bool) or not isinstance(cap, (int, np.integer)) or cap < 1:
                raise InvalidInputError(
                    f"ControllerGains.{name} = {cap!r}; expected a whole number >= 1 "
                    f"(ProxQP's iterations per solve; default {default})."
                )
        facets = self.friction_facets
        if isinstance(facets, bool) or not isinstance(facets, (int, np.integer)) or facets < 3:
            raise InvalidInputError(
                f"ControllerGains.friction_facets = {facets!r}; expected a whole number >= 3 "
                "(facets of each corner's friction pyramid; 8 inscribes 0.92 of the cone)."
            )


@dataclass
class QPData:
    """One control step's QP ``min ½ xᵀHx + gᵀx  s.t.  A x = b,  l <= C x <= u``.

    Attributes:
        H: Hessian (n, n).
        g: Gradient (n,).
        A: Equality rows (n_eq, n).
        b: Equality right-hand side (n_eq,).
        C: Inequality rows (n_in, n).
        l: Lower bounds (n_in,) (``-1e20``: none).
        u: Upper bounds (n_in,) (``1e20``: none).
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray  # noqa: E741
    u: np.ndarray

    def residuals(self, x: np.ndarray) -> tuple[float, float]:
        """Largest equality residual and largest bound violation of ``x``."""
        eq = float(np.abs(self.A @ x - self.b).max(initial=0.0))
        cx = self.C @ x
        ineq = float(np.maximum(np.maximum(self.l - cx, cx - self.u), 0.0).max(initial=0.0))
        return eq, ineq


@dataclass
class FootContact:
    """What the controller needs to know of one foot at a control step.

    Attributes:
        active: The foot bears weight (its corners may push).
        normal: Surface normal (3,) (world).
        tangents: Two surface tangents (2, 3).
        mu: Friction coefficient of the surface.
        anchor_position: Stance sole pose to hold, position [m] (3,).
        anchor_rotation: ... and rotation (3, 3).
        max_normal_force: Upper bound on each corner's normal force [N].
    """

    active: bool
    normal: np.ndarray
    tangents: np.ndarray
    mu: float
    anchor_position: np.ndarray
    anchor_rotation: np.ndarray
    max_normal_force: float = INFINITY


@dataclass
class ControlOutput:
    """The controller's answer at one step.

    Attributes:
        tau: Joint torques [N m] (nv - 6,), Pinocchio order.
        acceleration: Generalized accelerations (nv,).
        forces: Corner forces [N] (2, K, 3), world axes.
        status: ProxQP status name.
        iterations: ProxQP iterations.
    """

    tau: np.ndarray
    acceleration: np.ndarray
    forces: np.ndarray
    status: str
    iterations: int


class ControllerQP:
    """The task-space inverse-dynamics controller (module docstring).

    Args:
        humanoid: The :class:`~wholebody_cwc.Humanoid` (its Pinocchio model is the controller's
            model of the robot).
        torso: Name of the torso frame.
        gains: :class:`ControllerGains`.
        effort_limit: Torque limit per joint [N m] (nv - 6,), Pinocchio order (default: the
            URDF's).

    Attributes:
        com: The measured CoM [m] (3,) of the last :meth:`build`.
        momentum: The measured centroidal momentum ``[m ṙ; k_G]`` [kg m/s, kg m^2/s] (6,) of
            the last :meth:`build`.
    """

    def __init__(self, humanoid, torso: str, gains: ControllerGains | None = None,
                 effort_limit=None):
        self.humanoid = humanoid
        self.gains = gains or ControllerGains()
        self.model = humanoid.model
        self.data = self.model.createData()
        self.nv = self.model.nv
        self.na = self.nv - 6
        self.vertices = np.hstack([humanoid.sole_vertices,
                                   np.zeros((len(humanoid.sole_vertices), 1))])
        self.k = len(self.vertices)
        self.n_forces = 2 * self.k * 3
        self.n = self.nv + self.n_forces
        self.mass = float(humanoid.mass)
        self.weight = self.mass * 9.81
        self.effort = (np.asarray(self.model.effortLimit[6:], float) if effort_limit is None
                       else np.asarray(effort_limit, float))
        self.sole_ids = [humanoid.frame_id(humanoid.sole_frame(foot)) for foot in FEET]
        self.torso_id = humanoid.frame_id(torso)
        self.n_eq = 6
        self.n_facets = int(self.gains.friction_facets)
        self.n_in = 2 * self.na + 2 * self.k * (self.n_facets + 1)
        self.q_lower = np.asarray(self.model.lowerPositionLimit[7:], float)
        self.q_upper = np.asarray(self.model.upperPositionLimit[7:], float)
        self.gravity = np.asarray(self.model.gravity.linear, float).copy()
        self._qp = None
        self._init_problem = None
        self.solves = 0
        self.cold_restarts = 0
        self.relaxed_limits = 0
        self.last: QPData | None = None
        self.com = np.zeros(3)
        self.momentum = np.zeros(6)
        na, nv, n = self.na, self.nv, self.n
        self._gain_vector = np.array([float(getattr(self.gains, name)) for name in GAIN_NAMES])
        self._jacobians = np.zeros((15, nv))
        self._velocities = np.zeros(15)
        self._drifts = np.zeros(15)
        self._rotations = np.zeros((3, 3, 3))
        self._positions = np.zeros((2, 3))
        self._active = np.zeros(2)
        self._anchor_positions = np.zeros((2, 3))
        self._anchor_rotations = np.zeros((2, 3, 3))
        self._rows = np.zeros((15 + 6 + na, n))
        self._rhs = np.zeros(len(self._rows))
        self._hessian = np.zeros((n, n))
        self._gradient = np.zeros(n)
        self._equality = np.zeros((6, n))
        self._equality_rhs = np.zeros(6)
        self._vectors = np.zeros((2, 6))
        self._zero = np.zeros(nv)
        self._normals = np.zeros((2, 3))
        self._tangents = np.zeros((2, 2, 3))
        self._mu = np.zeros(2)
        self._max_normal = np.zeros(2)
        self._inequality = np.zeros((self.n_in, n))
        self._inequality[na:2 * na, 6:nv] = np.eye(na)
        self._lower_bounds = np.empty(self.n_in)
        self._upper_bounds = np.empty(self.n_in)
        self._torque_offset = np.zeros(na)
        if kernel_cached() is False:
            logging.getLogger(__name__).warning(
                "compiling the simulation controller's kernel once after installation (~20 s "
                "of CPU, cached on disk; later runs load it in well under a second)")

    # ------------------------------------------------------------------ the problem
    def kinematics(self, q: np.ndarray, v: np.ndarray) -> None:
        """One pass of Pinocchio on ``self.data``: kinematics with the drift (a = 0), frames.

        Also the joint Jacobians; the frames' poses ``data.oMf`` are then those of q.
        """
        pin.forwardKinematics(self.model, self.data, q, v, self._zero)
        pin.updateFramePlacements(self.model, self.data)
        pin.computeJointJacobians(self.model, self.data)

    def build(self, q: np.ndarray, v: np.ndarray, ref, contacts: list[FootContact],
              update_kinematics: bool = True) -> QPData:
        """The QP at measured state (q, v), reference sample ``ref``, foot contacts.

        ``update_kinematics=False``: :meth:`kinematics` was called on (q, v) already. The
        returned :class:`QPData` holds the controller's buffers: valid until the next call.
        """
        model, data = self.model, self.data
        if update_kinematics:
            self.kinematics(q, v)
        local = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        jacobians, velocities, drifts = self._jacobians, self._velocities, self._drifts
        rotations, positions = self._rotations, self._positions
        for i, frame in enumerate(self.sole_ids):
            rows = slice(6 * i, 6 * i + 6)
            jacobians[rows] = pin.getFrameJacobian(model, data, frame, local)
            velocities[rows] = pin.getFrameVelocity(model, data, frame, local).vector
            drifts[rows] = pin.getFrameClassicalAcceleration(model, data, frame, local).vector
            pose = data.oMf[frame]
            rotations[i] = pose.rotation
            positions[i] = pose.translation
        torso = self.torso_id
        jacobians[12:15] = pin.getFrameJacobian(model, data, torso, local)[3:]
        velocities[12:15] = pin.getFrameVelocity(model, data, torso, local).angular
        drifts[12:15] = pin.getFrameClassicalAcceleration(model, data, torso, local).angular
        rotations[2] = data.oMf[torso].rotation
        mass_matrix = pin.crba(model, data, q)
        bias = pin.nonLinearEffects(model, data, q, v)
        root = data.oMi[1]
        # ---- the contacts
        for i, contact in enumerate(contacts):
            self._active[i] = 1.0 if contact.active else 0.0
            self._anchor_positions[i] = contact.anchor_position
            self._anchor_rotations[i] = contact.anchor_rotation
            self._normals[i] = contact.normal
            self._tangents[i] = contact.tangents
            self._mu[i] = contact.mu
            self._max_normal[i] = contact.max_normal_force
        inequality, lower, upper = self._inequality, self._lower_bounds, self._upper_bounds
        # ---- the rest, compiled (controller_kernels.assemble)
        assemble(
            self._gain_vector, self.mass, self.weight, self.gravity, jacobians, velocities,
            drifts, rotations, positions, self._active, self._anchor_positions,
            self._anchor_rotations, ref.sole_position, ref.sole_rotation, ref.sole_velocity,
            ref.sole_acceleration, ref.torso_rotation, ref.torso_velocity,
            ref.torso_acceleration, mass_matrix, bias, root.rotation, root.translation, q[7:], v,
            ref.joint_q, ref.joint_v, ref.joint_a, ref.com, ref.com_velocity,
            ref.com_acceleration, ref.k_g, ref.k_g_rate, ref.tau, ref.point_forces.reshape(-1),
            self.vertices, self.effort, self.q_lower, self.q_upper, self._normals,
            self._tangents, self._mu, self._max_normal, self._rows, self._rhs, self._hessian,
            self._gradient, self._equality, self._equality_rhs, inequality, lower, upper,
            self._vectors)
        self._torque_offset = bias[6:].copy()
        self.com = self._vectors[0, :3].copy()
        self.momentum = self._vectors[1].copy()
        self.last = QPData(self._hessian, self._gradient, self._equality, self._equality_rhs,
                           inequality, lower, upper)
        return self.last

    # ------------------------------------------------------------------ the solve
    def solve(self, problem: QPData) -> np.ndarray:
        """Solve ``problem`` with ProxQP's dense backend, warm-started after the first call.

        Raises:
            SimulationError: ProxQP returned non-finite values.
        """
        import proxsuite

        solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        if self._qp is None:
            self._qp = self._cold(problem)
        else:
            self._qp.update(problem.H, problem.g, problem.A, problem.b, problem.C, problem.l,
                            problem.u)
            self._qp.solve()
            if self._qp.results.info.status != solved:
                # ProxQP 0.8 sometimes stops a warm start on a false infeasibility verdict:
                # solve cold
                self.cold_restarts += 1
                self._qp = self._cold(problem)
        if self._qp.results.info.status != solved:
            # the joint-range rows can make the problem infeasible (a joint past its range
            # faster than the torques can stop it); without them it always is feasible
            # (f = 0, τ = 0, a = -M^-1 h): drop them for this step
            self.relaxed_limits += 1
            na = self.na
            problem.l[na:2 * na] = -INFINITY
            problem.u[na:2 * na] = INFINITY
            self._qp = self._cold(problem)
        self.solves += 1
        x = self._qp.results.x
        if not np.all(np.isfinite(x)):
            raise SimulationError(
                f"ProxQP returned no solution of the controller QP "
                f"({self._qp.results.info.status}); the robot state may be far from the plan."
            )
        return x.copy()

    def _cold(self, problem: QPData):
        """A new ProxQP dense solver, initialized and solved cold on ``problem``."""
        import proxsuite

        qp = self._new_solver(problem)
        qp.solve()
        # from the next solve on: start from this step's primal and dual solution (asked for
        # before the first solve, ProxQP 0.8 crashes)
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def _new_solver(self, problem: QPData):
        """A new ProxQP dense solver initialized on ``problem``, not solved.

        Its Ruiz scaling is computed here and kept by every later ``update``: the problem is
        kept for :meth:`__deepcopy__`.
        """
        import proxsuite

        self._init_problem = tuple(np.array(a, copy=True) for a in (
            problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u))
        qp = proxsuite.proxqp.dense.QP(self.n, self.n_eq, self.n_in)
        qp.settings.eps_abs = self.gains.eps_abs
        qp.settings.max_iter = int(self.gains.max_iterations)
        qp.settings.max_iter_in = int(self.gains.max_inner_iterations)
        qp.settings.eps_rel = 0.0
        qp.settings.verbose = False
        # ProxQP 0.8's infeasibility test (default 1e-4) fires on these feasible problems
        # (force rows 1e3 times the acceleration rows): keep it for true certificates only
        qp.settings.eps_primal_inf = INFEASIBILITY_TOLERANCE
        qp.settings.eps_dual_inf = INFEASIBILITY_TOLERANCE
        qp.init(*self._init_problem)
        return qp

    def __deepcopy__(self, memo) -> ControllerQP:
        """A copy that goes on exactly as this controller would (a simulation snapshot).

        The robot, its Pinocchio model and the gains are shared (read-only); the buffers, the
        Pinocchio data and the counters are copied. ProxQP's solver cannot be copied (a
        ``copy.deepcopy`` of a ``proxqp.dense.QP`` has no workspace: its next ``update``
        crashes): the copy's solver is a new one initialized on the problem of the original's
        last initialization (the same Ruiz scaling, which ``update`` keeps) with the original's
        results (primal and dual solution and proximal parameters: the warm start), so
        its next solves take the same path as the original's. (Not always bit for bit: ProxQP
        0.8's solution of one problem differs between solver objects by ~1e-10, it depends on
        where its buffers are allocated; the simulation itself repeats only to that rounding.)
        """
        import pickle

        import proxsuite

        clone = object.__new__(ControllerQP)
        memo[id(self)] = clone
        memo.setdefault(id(self.humanoid), self.humanoid)
        memo.setdefault(id(self.model), self.model)
        memo.setdefault(id(self.gains), self.gains)
        for name, value in self.__dict__.items():
            if name != "_qp":
                setattr(clone, name, copy.deepcopy(value, memo))
        clone._qp = None
        if self._qp is not None:
            qp = clone._new_solver(QPData(*self._init_problem))
            warm = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.settings.initial_guess = warm
            qp.results = pickle.loads(pickle.dumps(self._qp)).results
            clone._qp = qp
        return clone

    @property
    def status(self) -> str:
        """Status of the last ProxQP solve."""
        return str(self._qp.results.info.status).split(".")[-1] if self._qp else "none"

    def acceleration(self, x: np.ndarray) -> np.ndarray:
        """The generalized accelerations ``a`` (nv,) of a solution."""
        return x[:self.nv].copy()

    def torques(self, x: np.ndarray) -> np.ndarray:
        """The joint torques ``τ = M_j a + h_j - J_j^T f`` [N m] (nv - 6,) of a solution."""
        return self.last.C[:self.na] @ x + self._torque_offset

    def step(self, q, v, ref, contacts: list[FootContact],
             update_kinematics: bool = True) -> ControlOutput:
        """Build and solve the QP; returns the torques, accelerations and forces."""
        problem = self.build(q, v, ref, contacts, update_kinematics)
        x = self.solve(problem)
        return ControlOutput(
            tau=np.clip(self.torques(x), -self.effort, self.effort),
            acceleration=self.acceleration(x),
            forces=(x[self.nv:] * self.weight).reshape(2, self.k, 3), status=self.status,
            iterations=int(self._qp.results.info.iter),
        )
