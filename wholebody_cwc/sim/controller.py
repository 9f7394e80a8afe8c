"""Task-space inverse dynamics: one small dense QP a control step, solved by ProxSuite.

The decision variables are the generalized accelerations ``a`` (nv) and the contact forces
``f = m|g| f̂`` at the sole corners (3 per corner, world axes; scaled by the weight m|g| for
conditioning): ``x = [a; f̂]``. The joint torques are implied by the dynamics,
``τ = M_j a + h_j - J_j^T f`` (the actuated rows), and the six unactuated rows are the
constraint (the Newton–Euler equations of the base, whose sum over the robot is the centroidal
dynamics of eq. 4 of the paper)::

    min_x   Σ_tasks w_i |J_i a + J̇_i v - a*_i|²  +  w_f |f̂ - f̂_ff|²  +  w_τ |τ(x) - τ_ff|² / τ_s²
            +  ε |a|²
    s.t.    M_b a + h_b = J_b^T f                                   (floating base, 6 rows)
            -τ_max <= M_j a + h_j - J_j^T f <= τ_max                (URDF effort limits)
            2 (q_min - q - v T) / T² <= a_j <= 2 (q_max - q - v T) / T²   (URDF joint ranges)
            d_k·f_p <= μ cos(π/n) n·f_p,  n·f_p >= 0                 (n-facet friction pyramid
                                                                    inscribed in each corner
                                                                    p's cone, eq. 1)
            n·f_p = 0 (and hence f_p = 0) at the corners of a foot not in contact

Point forces at the corners inside their pyramids keep the CoP inside the sole. The tasks, each
with feedback on the measured state (``*`` desired accelerations of PD form
``a* = a_ff + K_p e + K_d ė``):

* centroidal momentum ``A_G a + Ȧ_G v = ḣ*``: linear part ``m r̈*`` from the plan's CoM
  (r, ṙ, r̈), angular part ``k̇_G* = k̇_G,plan + K_k (k_G,plan - k_G)``;
* each stance sole: its spatial acceleration ``= -K_d,c v_sole + K_p,c (anchor ⊖ pose)``
  (the anchor is the pose where it touched down);
* each swing sole: the motion's sole trajectory (pose, velocity, acceleration);
* the torso's orientation, and the posture (joint angles) of the motion;
* the feed-forward: point forces and joint torques of the motion's dynamics
  (:meth:`~wholebody_cwc.WholeBodyMotion.dynamics`) as regularization targets.

:class:`ControllerQP` builds the problem (a :class:`QPData`), :meth:`ControllerQP.solve` solves it
with ``proxsuite.proxqp.dense.QP``, warm-started from the previous control step's primal and dual
solution (the problem's dimensions never change: inactive corners keep their variables, bounded
to zero). ProxQP 0.8 crashes when the warm-start option is set before the first solve: the first
solve is cold, then the option is switched on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import SimulationError
from ..wholebody.foot_schedule import FEET

#: ProxQP's "infinite" bound.
INFINITY = 1e20
#: ProxQP's primal and dual infeasibility tolerances.
INFEASIBILITY_TOLERANCE = 1e-12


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


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class ControllerQP:
    """The task-space inverse-dynamics controller (module docstring).

    Args:
        humanoid: The :class:`~wholebody_cwc.Humanoid` (its Pinocchio model is the controller's
            model of the robot).
        torso: Name of the torso frame.
        gains: :class:`ControllerGains`.
        effort_limit: Torque limit per joint [N m] (nv - 6,), Pinocchio order (default: the
            URDF's).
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
        self.weight = humanoid.mass * 9.81
        self.effort = (np.asarray(self.model.effortLimit[6:], float) if effort_limit is None
                       else np.asarray(effort_limit, float))
        self.sole_ids = [humanoid.frame_id(humanoid.sole_frame(foot)) for foot in FEET]
        self.torso_id = humanoid.frame_id(torso)
        self.n_eq = 6
        self.n_facets = int(self.gains.friction_facets)
        self.n_in = 2 * self.na + 2 * self.k * (self.n_facets + 1)
        self.q_lower = np.asarray(self.model.lowerPositionLimit[7:], float)
        self.q_upper = np.asarray(self.model.upperPositionLimit[7:], float)
        self._qp = None
        self.solves = 0
        self.cold_restarts = 0
        self.relaxed_limits = 0
        self.last: QPData | None = None
        # ---- structure that never changes: task rows [momentum 6, feet 12, torso 3, posture]
        n_rows = 21 + self.na
        self._task_rows = np.zeros((n_rows, self.nv))
        self._task_rows[21:, 6:] = np.eye(self.na)
        self._task_target = np.zeros(n_rows)
        g = self.gains
        self._weights = np.sqrt(np.concatenate([
            np.full(3, g.w_com), np.full(3, g.w_momentum), np.full(12, g.w_contact),
            np.full(3, g.w_torso), np.full(self.na, g.w_posture)]))
        self._sqrt_contact, self._sqrt_swing = np.sqrt(g.w_contact), np.sqrt(g.w_swing)
        self._hessian_constant = np.zeros((self.n, self.n))
        self._hessian_constant[:self.nv, :self.nv] = g.w_regularization * np.eye(self.nv)
        self._hessian_constant[self.nv:, self.nv:] = g.w_force * np.eye(self.n_forces)
        self._torque_weight = np.sqrt(g.w_torque) / g.torque_scale
        self._torque_rows = np.zeros((self.na, self.n))
        self._point_jacobians = np.zeros((self.n_forces, self.nv))
        self._vertex_skews = np.array([_skew(p) for p in self.vertices])
        self._lower = np.tril_indices(self.nv, -1)
        self._zero = np.zeros(self.nv)
        self._error6 = np.zeros(6)
        self._force_key, self._force_block = None, None
        self._joint_rows = np.zeros((self.na, self.n))
        self._joint_rows[:, 6:self.nv] = np.eye(self.na)

    # ------------------------------------------------------------------ the problem
    def _force_rows(self, contacts: list[FootContact]):
        """The corners' friction-pyramid and normal-force rows and bounds (cached)."""
        key = tuple((c.active, c.mu, c.max_normal_force, *np.round(c.normal, 12))
                    for c in contacts)
        if key == self._force_key:
            return self._force_block
        nv, gains = self.nv, self.gains
        per_point = self.n_facets + 1
        rows = np.zeros((2 * self.k * per_point, self.n))
        lower = np.full(len(rows), -INFINITY)
        upper = np.zeros(len(rows))
        angles = 2.0 * np.pi * np.arange(self.n_facets) / self.n_facets
        inradius = gains.friction_safety * np.cos(np.pi / self.n_facets)
        row = 0
        for i, contact in enumerate(contacts):
            t1, t2 = contact.tangents
            directions = np.cos(angles)[:, None] * t1 + np.sin(angles)[:, None] * t2
            facets = directions - inradius * contact.mu * contact.normal
            for c in range(self.k):
                column = nv + (i * self.k + c) * 3
                rows[row:row + self.n_facets, column:column + 3] = facets
                row += self.n_facets
                rows[row, column:column + 3] = contact.normal
                if contact.active:
                    lower[row] = gains.min_normal_force / self.weight
                    upper[row] = (INFINITY if contact.max_normal_force >= INFINITY
                                  else contact.max_normal_force / self.weight)
                else:
                    lower[row] = upper[row] = 0.0
                row += 1
        self._force_key, self._force_block = key, (rows, lower, upper)
        return self._force_block

    def build(self, q: np.ndarray, v: np.ndarray, ref, contacts: list[FootContact]) -> QPData:
        """The QP at measured state (q, v), reference sample ``ref``, foot contacts."""
        gains, model, data, nv, na = self.gains, self.model, self.data, self.nv, self.na
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, self._zero)
        momentum_drift = data.dhg.vector
        momentum = data.hg.vector
        centroidal = pin.ccrba(model, data, q, v)
        mass_matrix = pin.crba(model, data, q)
        mass_matrix[self._lower] = mass_matrix.T[self._lower]
        pin.computeJointJacobians(model, data, q)
        bias = pin.nonLinearEffects(model, data, q, v).copy()  # data.a: the drift (a = 0)
        pin.updateFramePlacements(model, data)
        com = data.com[0]
        mass = self.humanoid.mass
        local = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        jacobian_a = self._task_rows
        target = self._task_target

        # ---- centroidal momentum (linear from the plan's CoM, angular from its k_G)
        rdd = (ref.com_acceleration + gains.com_kp * (ref.com - com)
               + gains.com_kd * (ref.com_velocity - momentum[:3] / mass))
        kdot = ref.k_g_rate + gains.momentum_kp * (ref.k_g - momentum[3:])
        jacobian_a[:6] = centroidal / mass
        target[:3] = rdd - momentum_drift[:3] / mass
        target[3:6] = (kdot - momentum_drift[3:]) / mass

        # ---- feet
        point_jacobians = self._point_jacobians
        for i, (frame, contact) in enumerate(zip(self.sole_ids, contacts, strict=True)):
            jacobian = pin.getFrameJacobian(model, data, frame, local)
            drift = pin.getFrameClassicalAcceleration(model, data, frame, local).vector
            velocity = pin.getFrameVelocity(model, data, frame, local).vector
            pose = data.oMf[frame]
            rotation = pose.rotation
            error = self._error6
            if contact.active:
                error[:3] = contact.anchor_position - pose.translation
                error[3:] = rotation @ pin.log3(rotation.T @ contact.anchor_rotation)
                desired = gains.contact_kp * error - gains.contact_kd * velocity
                self._weights[6 + 6 * i:12 + 6 * i] = self._sqrt_contact
            else:
                error[:3] = ref.sole_position[i] - pose.translation
                error[3:] = rotation @ pin.log3(rotation.T @ ref.sole_rotation[i])
                desired = (ref.sole_acceleration[i] + gains.foot_kp * error
                           + gains.foot_kd * (ref.sole_velocity[i] - velocity))
                self._weights[6 + 6 * i:12 + 6 * i] = self._sqrt_swing
            jacobian_a[6 + 6 * i:12 + 6 * i] = jacobian
            target[6 + 6 * i:12 + 6 * i] = desired - drift
            # corner c: J_lin - [R v_c]x J_ang, for all corners at once
            skews = rotation @ self._vertex_skews @ rotation.T  # (K, 3, 3)
            block = jacobian[None, :3] - skews @ jacobian[3:]
            point_jacobians[i * self.k * 3:(i + 1) * self.k * 3] = block.reshape(-1, nv)

        # ---- torso orientation
        jacobian = pin.getFrameJacobian(model, data, self.torso_id, local)
        drift = pin.getFrameClassicalAcceleration(model, data, self.torso_id, local).angular
        rotation = data.oMf[self.torso_id].rotation
        omega = pin.getFrameVelocity(model, data, self.torso_id, local).angular
        error = rotation @ pin.log3(rotation.T @ ref.torso_rotation)
        jacobian_a[18:21] = jacobian[3:]
        target[18:21] = (ref.torso_acceleration + gains.torso_kp * error
                         + gains.torso_kd * (ref.torso_velocity - omega) - drift)

        # ---- posture (rows 21:, the identity on the joints)
        target[21:] = (ref.joint_a + gains.posture_kp * (ref.joint_q - q[7:])
                       + gains.posture_kd * (ref.joint_v - v[6:]))

        # ---- assemble the cost in x = [a; f̂]
        w = self._weights
        weighted = jacobian_a * w[:, None]
        hessian = self._hessian_constant.copy()
        gradient = np.zeros(self.n)
        hessian[:nv, :nv] += weighted.T @ weighted
        gradient[:nv] = -weighted.T @ (w * target)
        gradient[nv:] = -gains.w_force * (ref.point_forces.reshape(-1) / self.weight)
        torque_rows = self._torque_rows
        torque_rows[:, :nv] = mass_matrix[6:]
        torque_rows[:, nv:] = -self.weight * point_jacobians[:, 6:].T
        torque_offset = bias[6:]
        scale = self._torque_weight
        weighted_torque = torque_rows * scale
        hessian += weighted_torque.T @ weighted_torque
        gradient += weighted_torque.T @ ((torque_offset - ref.tau) * scale)

        # ---- constraints
        equality = np.empty((6, self.n))
        equality[:, :nv] = mass_matrix[:6]
        equality[:, nv:] = -self.weight * point_jacobians[:, :6].T
        force_rows, force_lower, force_upper = self._force_rows(contacts)
        inequality = np.empty((self.n_in, self.n))
        inequality[:na] = torque_rows
        inequality[na:2 * na] = self._joint_rows
        inequality[2 * na:] = force_rows
        lower = np.empty(self.n_in)
        upper = np.empty(self.n_in)
        lower[:na] = -self.effort - torque_offset
        upper[:na] = self.effort - torque_offset
        # joint ranges: stop within the horizon T, a = 2 (q_limit - q - v T) / T^2
        horizon = gains.limit_horizon
        margin = gains.limit_margin
        drift = q[7:] + v[6:] * horizon
        lower[na:2 * na] = 2.0 * (self.q_lower + margin - drift) / horizon**2
        upper[na:2 * na] = 2.0 * (self.q_upper - margin - drift) / horizon**2
        lower[2 * na:] = force_lower
        upper[2 * na:] = force_upper
        self.last = QPData(hessian, gradient, equality, -bias[:6], inequality, lower, upper)
        self._torque_offset = torque_offset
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

        qp = proxsuite.proxqp.dense.QP(self.n, self.n_eq, self.n_in)
        qp.settings.eps_abs = self.gains.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.verbose = False
        # ProxQP 0.8's infeasibility test (default 1e-4) fires on these feasible problems
        # (force rows 1e3 times the acceleration rows): keep it for true certificates only
        qp.settings.eps_primal_inf = INFEASIBILITY_TOLERANCE
        qp.settings.eps_dual_inf = INFEASIBILITY_TOLERANCE
        qp.init(problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u)
        qp.solve()
        # from the next solve on: start from this step's primal and dual solution (asked for
        # before the first solve, ProxQP 0.8 crashes)
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    @property
    def status(self) -> str:
        """Status of the last ProxQP solve."""
        return str(self._qp.results.info.status).split(".")[-1] if self._qp else "none"

    def step(self, q, v, ref, contacts: list[FootContact]) -> ControlOutput:
        """Build and solve the QP; returns the torques, accelerations and forces."""
        problem = self.build(q, v, ref, contacts)
        x = self.solve(problem)
        tau = self.last.C[:self.na] @ x + self._torque_offset
        return ControlOutput(
            tau=np.clip(tau, -self.effort, self.effort), acceleration=x[:self.nv],
            forces=(x[self.nv:] * self.weight).reshape(2, self.k, 3), status=self.status,
            iterations=int(self._qp.results.info.iter),
        )
