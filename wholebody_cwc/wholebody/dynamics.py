"""The dynamics a whole-body motion needs, and its own CWC margin (Pinocchio only).

:func:`motion_dynamics` (also :meth:`WholeBodyMotion.dynamics`) recomputes, from the motion's
``q`` and ``v`` and their time derivative alone, what the robot needs to move that way:

* the CoM r and the centroidal momentum ``h_G = [m ṙ; k_G]``
  (``pinocchio.computeCentroidalMomentum``) and its rate ``ḣ_G``
  (``pinocchio.computeCentroidalMomentumTimeVariation`` with the sampled acceleration
  ``a = dv/dt``, a second-order finite difference of ``v`` on the sample grid);
* the total contact wrench about the world origin, the plan's convention (eq. 4)::

      w = [f; τ_O] = [ṗ_G - m g;  k̇_G + r × (ṗ_G - m g)]       ([N; N m], world axes)

* the motion's own **CWC margin** (eq. 8) of that wrench, with the plan's cones (rebuilt from the
  plan's phase records by :class:`~wholebody_cwc.contact.wrench_cone.WrenchConeCache`, the plan's
  friction pyramid), the plan's disturbance point p_w and norm Q_w: a sample at time t in
  ``(t[k-1], t[k]]`` belongs to knot k (the plan's time convention, :meth:`CentroidalPlan.at`),
  and takes that knot's phase, cone and p_w. Where the motion's wrench equals the plan's (at a
  knot of a motion that realizes the plan exactly) the margins are equal (tested);
* its split into point forces at the stance contact points (the sole corners of the phase's
  contacts), each inside its friction pyramid: ``f_j = Σ_e λ_je e_je``, ``λ >= 0`` with the cone's
  edges e (the CWC generators of eq. 1, ``w(λ) = G λ``), from one small QP a sample solved by
  ProxSuite's dense ProxQP, warm-started from the previous sample's solution while the contact set
  stays the same::

      min_λ  ½ |S (G λ - w)|² / (m|g|)²  +  ½ ρ |λ|² / (m|g|)²     s.t.  λ >= 0

  S weighs torques by 1/(1 m); ρ = :data:`FORCE_REGULARIZATION`. When no pyramid forces produce w
  (the margin is negative) the least-squares residual ``G λ - w`` is reported;
* the joint torques ``τ = RNEA(q, v, a) - Σ_j J_j(q)^T f_j`` [N m] (J_j the world translational
  Jacobian of the sole point j) against the URDF effort limits (``model.effortLimit``), and the
  joint velocities against ``model.velocityLimit``. The six floating-base rows of
  ``RNEA - Σ J^T f`` are the wrench the contacts fail to produce (zero when the forces reproduce
  w; the base residual).

Units: lengths [m], times [s], forces [N], torques [N m], momenta [kg m/s, kg m^2/s].
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..contact.surface import ContactSurface
from ..contact.wrench_cone import WrenchConeCache, _inverse_spd
from ..exceptions import InvalidInputError, SolverError
from .foot_schedule import contact_switch_times, piecewise_between

#: Regularization ρ of the force split (relative to the torque-weighted wrench residual) [-].
FORCE_REGULARIZATION = 1e-9
#: ProxQP absolute tolerance of the force split (in units of m|g|) [-].
FORCE_QP_TOLERANCE = 1e-10


# --------------------------------------------------------------------------- cones of a plan
def plan_contacts(plan) -> list[tuple[ContactSurface, ...]]:
    """The contact surfaces of every phase of ``plan``, rebuilt from its phase records."""
    phases = []
    for index, phase in enumerate(plan.phases):
        contacts = []
        for j, data in enumerate(phase["contacts"]):
            try:
                contacts.append(ContactSurface(
                    data.get("name", f"phase{index}_contact{j}"),
                    np.asarray(data["position"], float),
                    np.asarray(data["rotation"], float),
                    np.asarray(data["vertices"], float),
                    float(data["mu"]),
                ))
            except KeyError as error:
                raise InvalidInputError(
                    f"plan phase {index}, contact {j} lacks {error}; expected position, "
                    "rotation, vertices and mu (plans written by CwcPlanner have them)."
                ) from error
        phases.append(tuple(contacts))
    return phases


def plan_pyramid(plan) -> tuple[int, str]:
    """``(n_edges, kind)`` of the plan's friction pyramid (default 4-edge inner)."""
    info = plan.extra.get("friction_pyramid", {}) if isinstance(plan.extra, dict) else {}
    return int(info.get("n_edges", 4)), str(info.get("kind", "inner"))


def knot_of_time(plan, times) -> np.ndarray:
    """The knot each time belongs to: k with t in ``(t[k-1], t[k]]`` (0 at t[0]) (M,) int."""
    times = np.asarray(times, float)
    return np.clip(np.searchsorted(plan.t, times - 1e-9, side="left"), 0, plan.n_knots - 1)


def cwc_margins(plan, times, wrenches, cache: WrenchConeCache | None = None) -> np.ndarray:
    """CWC margin ε (eq. 8) of ``wrenches`` at ``times`` with the plan's cones and p_w, Q_w.

    Args:
        plan: The :class:`~wholebody_cwc.CentroidalPlan` whose cones judge the wrenches.
        times: Times [s] (M,) within the plan; a time in ``(t[k-1], t[k]]`` uses knot k's phase
            and disturbance point.
        wrenches: Contact wrenches ``[f; τ_O]`` [N, N m] (M, 6), about the world origin.
        cache: A cone cache to reuse (matching the plan's pyramid).

    Returns:
        ε (M,) in the Q_w-norm of a wrench; negative outside the cone. On the plan's own wrench
        at its knots this is :func:`~wholebody_cwc.evaluate_plan`'s margin.
    """
    wrenches = np.asarray(wrenches, float)
    knots = knot_of_time(plan, times)
    n_edges, kind = plan_pyramid(plan)
    cache = cache or WrenchConeCache(n_edges, kind)
    contacts = plan_contacts(plan)
    q_inverse = _inverse_spd(plan.disturbance_norm)
    margin = np.empty(len(knots))
    phase_of_sample = np.asarray(plan.phase)[knots]
    for index in np.unique(phase_of_sample):
        rows = np.flatnonzero(phase_of_sample == index)
        facets = cache.get(list(contacts[index])).facets
        p = np.asarray(plan.disturbance_points)[knots[rows]]
        # T(p)^T a = [a_f + a_τ × p; a_τ] (eq. 6), per sample and facet
        a_f = facets[None, :, :3] + np.cross(facets[None, :, 3:], p[:, None, :])
        transformed = np.concatenate([a_f, np.broadcast_to(facets[None, :, 3:], a_f.shape)], -1)
        scale = np.sqrt(np.einsum("kfi,ij,kfj->kf", transformed, q_inverse, transformed))
        margin[rows] = np.min(-(wrenches[rows] @ facets.T) / scale, axis=1)
    return margin


# --------------------------------------------------------------------------- result
@dataclass(eq=False)
class MotionDynamics:
    """What a whole-body motion needs from its contacts and motors, per sample (Pinocchio).

    Attributes:
        robot: Robot name.
        t: Sample times [s] (M,).
        knot: Plan knot of every sample (its interval ``(t[k-1], t[k]]``) (M,).
        phase: Plan phase of every sample (M,).
        com: CoM [m] (M, 3).
        momentum: Centroidal momentum ``[m ṙ; k_G]`` [kg m/s, kg m^2/s] (M, 6) (Pinocchio's
            ``hg``: about the CoM, world axes).
        momentum_rate: Its rate ``[m r̈; k̇_G]`` [N, N m] (M, 6).
        acceleration: Sampled generalized acceleration ``a = dv/dt`` (M, nv).
        wrench: Total contact wrench about the world origin ``[f; τ_O]`` [N, N m] (M, 6), eq. 4.
        margin: The motion's own CWC margin ε (eq. 8) with the plan's cones (M,).
        plan_margin: The plan's margin of its own wrench at the same times, ``plan.at`` (M,).
        contact_names: Names of the contacts of every sample's phase (list of M tuples).
        point_positions: Contact points [m] (M, P, 3), NaN-padded (P the most points).
        point_forces: Forces at them [N] (M, P, 3), each inside its friction pyramid.
        point_contact: Contact index (in the phase) of every point (M, P), -1 padding.
        force_residual: ``|Σ f_j - f|`` [N] (M,).
        torque_residual: ``|Σ p_j × f_j - τ_O|`` [N m] (M,).
        base_residual: ``|(RNEA - Σ J^T f)[:6]|`` [N, N m mixed, Pinocchio base frame] (M,):
            what the contacts fail to give the floating base.
        tau: Joint torques ``(RNEA - Σ J^T f)[6:]`` [N m] (M, n_joints).
        effort_limit: URDF effort limits [N m] (n_joints,).
        torque_ratio: ``|τ| / effort limit`` (M, n_joints) (0 where no limit).
        velocity_limit: URDF velocity limits [rad/s] (n_joints,).
        velocity_ratio: ``|v| / velocity limit`` (M, n_joints) (0 where no limit).
        joint_names: Actuated joint names.
        solver: ``{name, warm_starts, iterations, status_counts}``.
        compute_time_s: Wall time [s].
    """

    robot: str
    t: np.ndarray
    knot: np.ndarray
    phase: np.ndarray
    com: np.ndarray
    momentum: np.ndarray
    momentum_rate: np.ndarray
    acceleration: np.ndarray
    wrench: np.ndarray
    margin: np.ndarray
    plan_margin: np.ndarray
    contact_names: list
    point_positions: np.ndarray
    point_forces: np.ndarray
    point_contact: np.ndarray
    force_residual: np.ndarray
    torque_residual: np.ndarray
    base_residual: np.ndarray
    tau: np.ndarray
    effort_limit: np.ndarray
    torque_ratio: np.ndarray
    velocity_limit: np.ndarray
    velocity_ratio: np.ndarray
    joint_names: list
    solver: dict = field(default_factory=dict)
    compute_time_s: float = 0.0

    # ------------------------------------------------------------------ summary values
    @property
    def n_samples(self) -> int:
        """Number of samples M."""
        return len(self.t)

    @property
    def margin_min(self) -> float:
        """Smallest whole-body margin."""
        return float(self.margin.min())

    @property
    def margin_min_time(self) -> float:
        """Time of the smallest whole-body margin [s]."""
        return float(self.t[int(np.argmin(self.margin))])

    @property
    def n_negative_margin(self) -> int:
        """Samples with a negative whole-body margin (the wrench leaves the cone)."""
        return int(np.count_nonzero(self.margin < 0.0))

    @property
    def plan_margin_min(self) -> float:
        """Smallest plan margin at the motion's times."""
        return float(self.plan_margin.min())

    def _worst(self, ratio: np.ndarray) -> dict:
        j, i = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        return {"ratio": float(ratio[j, i]), "joint": self.joint_names[i], "t": float(self.t[j]),
                "sample": int(j), "n_over": int(np.count_nonzero(ratio > 1.0))}

    @property
    def worst_torque(self) -> dict:
        """``{ratio, joint, t, sample, n_over}``: the largest |τ| / limit (n_over: pairs > 1)."""
        out = self._worst(self.torque_ratio)
        i = self.joint_names.index(out["joint"])
        out.update(tau=float(self.tau[out["sample"], i]), limit=float(self.effort_limit[i]))
        return out

    @property
    def worst_velocity(self) -> dict:
        """``{ratio, joint, t, sample, n_over}``: the largest |v| / limit."""
        return self._worst(self.velocity_ratio)

    @property
    def wrench_residual_max(self) -> tuple[float, float]:
        """Largest force [N] and torque [N m] residual of the force split."""
        return float(self.force_residual.max()), float(self.torque_residual.max())

    def summary_line(self) -> str:
        """One line: whole-body margin next to the plan's, worst torque and velocity ratios."""
        torque, velocity = self.worst_torque, self.worst_velocity
        force, moment = self.wrench_residual_max
        return (
            f"margin min {self.margin_min:.2f} at {self.margin_min_time:.2f} s (plan at the "
            f"same times {self.plan_margin_min:.2f}), {self.n_negative_margin} samples < 0; torque "
            f"{torque['ratio']:.2f}x limit ({torque['joint']}, {torque['t']:.2f} s); velocity "
            f"{velocity['ratio']:.2f}x ({velocity['joint']}); wrench residual {force:.1f} N / "
            f"{moment:.1f} N m"
        )

    def as_dict(self) -> dict:
        """Summary values as a JSON-ready dictionary."""
        force, moment = self.wrench_residual_max
        return {
            "robot": self.robot, "n_samples": self.n_samples,
            "margin_min": self.margin_min, "margin_min_time": self.margin_min_time,
            "plan_margin_min": self.plan_margin_min,
            "n_negative_margin": self.n_negative_margin,
            "worst_torque": self.worst_torque, "worst_velocity": self.worst_velocity,
            "force_residual_max": force, "torque_residual_max": moment,
            "compute_time_s": self.compute_time_s, "solver": self.solver,
        }


# --------------------------------------------------------------------------- computation
def sampled_acceleration(motion, breaks=()) -> np.ndarray:
    """``a = dv/dt`` (M, nv): second-order finite differences on the (non-uniform) sample grid.

    Pinocchio's acceleration of a free flyer is the time derivative of the components of its
    root-frame velocity, so differencing ``v`` component-wise is consistent.

    Args:
        motion: The :class:`~wholebody_cwc.WholeBodyMotion`.
        breaks: Times [s] where the acceleration jumps (the contact switches, where the contact
            forces jump and the plan's r̈ and k̇_O change their phase). No difference crosses
            them: each piece between breaks is differenced on its own (one-sided second-order
            formulas at its ends), and a sample on a break takes the *left* limit, the
            acceleration of the interval that ends there (the plan's convention, knot k stands
            for ``(t[k-1], t[k]]``). A central difference across a touchdown would average the
            single-support acceleration with the double-support one and judge the average
            with the single-support cone.
    """
    if motion.n_samples < 3:
        raise InvalidInputError(
            f"the motion has {motion.n_samples} samples; its acceleration needs at least 3."
        )
    t, v = motion.t, motion.v

    def difference(first: int, last: int) -> np.ndarray:
        if last - first >= 2:
            piece = slice(first, last + 1)
            return np.gradient(v[piece], t[piece], axis=0, edge_order=2)
        rate = (v[last] - v[first]) / (t[last] - t[first])  # two samples: the one-step rate
        return np.array([rate, rate])

    return piecewise_between(t, breaks, difference)


def motion_dynamics(motion, humanoid, plan, acceleration=None) -> MotionDynamics:
    """Per-sample momentum, wrench, margin, forces and torques of ``motion`` (module docstring).

    Args:
        motion: The :class:`~wholebody_cwc.WholeBodyMotion`.
        humanoid: Its :class:`~wholebody_cwc.Humanoid`.
        plan: The :class:`~wholebody_cwc.CentroidalPlan` it realizes (phases, cones, p_w, Q_w).
        acceleration: Generalized accelerations (M, nv); None: :func:`sampled_acceleration`.

    Returns:
        The :class:`MotionDynamics`.

    Raises:
        InvalidInputError: robot/plan mismatch, times outside the plan, a wrong acceleration.
        SolverError: ProxQP failed on a sample.
    """
    import proxsuite

    start = _time.perf_counter()
    motion.check_robot(humanoid)
    if not np.isclose(plan.mass, humanoid.mass, rtol=1e-6, atol=0.0):
        raise InvalidInputError(
            f"the plan's mass {plan.mass:.4f} kg differs from {humanoid.name!r}'s "
            f"{humanoid.mass:.4f} kg; plan with the same robot."
        )
    if motion.t[0] < plan.t[0] - 1e-9 or motion.t[-1] > plan.t[-1] + 1e-9:
        raise InvalidInputError(
            f"motion times {motion.t[0]:.3f}..{motion.t[-1]:.3f} s are outside the plan "
            f"[{plan.t[0]:.3f}, {plan.t[-1]:.3f}] s."
        )
    m, nv = motion.n_samples, humanoid.nv
    if acceleration is None:
        acceleration = sampled_acceleration(motion, contact_switch_times(plan))
    acceleration = np.asarray(acceleration, float)
    if acceleration.shape != (m, nv) or not np.all(np.isfinite(acceleration)):
        raise InvalidInputError(
            f"acceleration has shape {acceleration.shape}; expected ({m}, {nv}) finite values."
        )
    model = humanoid.model
    data = model.createData()
    gravity = np.asarray(plan.gravity, float)
    mass = float(plan.mass)
    weight = mass * float(np.linalg.norm(gravity))
    times = np.clip(motion.t, plan.t[0], plan.t[-1])
    knots = knot_of_time(plan, times)
    phases = np.asarray(plan.phase)[knots]
    contacts = plan_contacts(plan)
    n_edges, kind = plan_pyramid(plan)
    cache = WrenchConeCache(n_edges, kind)
    sole_ids = {}
    for index, phase in enumerate(plan.phases):
        for c, record in enumerate(phase["contacts"]):
            foot = record.get("foot")
            if foot not in ("left", "right"):
                raise InvalidInputError(
                    f"plan phase {index}, contact {c} names no foot ('left'/'right'); the "
                    "torques need the sole each contact is on."
                )
            sole_ids[foot] = humanoid.frame_id(humanoid.sole_frame(foot))
    n_points = max(sum(len(c.points) for c in phase) for phase in contacts)

    com = np.empty((m, 3))
    momentum = np.empty((m, 6))
    rate = np.empty((m, 6))
    wrench = np.empty((m, 6))
    tau = np.empty((m, nv - 6))
    base_residual = np.empty(m)
    point_positions = np.full((m, n_points, 3), np.nan)
    point_forces = np.full((m, n_points, 3), np.nan)
    point_contact = np.full((m, n_points), -1)
    force_residual = np.empty(m)
    torque_residual = np.empty(m)
    contact_names = []
    per_phase: dict[int, _PhaseSplit] = {}
    qp, qp_phase, warm_starts, iterations, statuses = None, None, 0, 0, {}
    for j in range(m):
        q, v, a = motion.q[j], motion.v[j], acceleration[j]
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
        com[j] = data.com[0]
        momentum[j] = data.hg.vector
        rate[j] = data.dhg.vector
        force = rate[j, :3] - mass * gravity
        wrench[j, :3] = force
        wrench[j, 3:] = rate[j, 3:] + _cross(com[j], force)

        # ---- force split: λ >= 0 on the phase's cone generators (eq. 1)
        index = int(phases[j])
        if index not in per_phase:
            per_phase[index] = _PhaseSplit.build(contacts[index], plan.phases[index], n_edges,
                                                 kind, sole_ids)
        split = per_phase[index]
        n = split.n
        gradient = -split.scaled.T @ (wrench[j] / weight)
        if qp is None or qp_phase != index:
            qp = proxsuite.proxqp.dense.QP(n, 0, 0, True)
            qp.settings.eps_abs = FORCE_QP_TOLERANCE
            qp.settings.eps_rel = 0.0
            qp.settings.verbose = False
            qp.init(split.hessian, gradient, None, None, None, None, None, np.zeros(n),
                    np.full(n, 1e20))
            qp_phase = index
        else:
            qp.update(g=gradient)  # same contacts: same Hessian, warm start
            warm_starts += 1
        qp.solve()
        # warm start from here on (asked for before the first solve, ProxQP 0.8 segfaults)
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        status = str(qp.results.info.status).split(".")[-1]
        statuses[status] = statuses.get(status, 0) + 1
        iterations += int(qp.results.info.iter)
        if not np.all(np.isfinite(qp.results.x)):
            raise SolverError(
                f"ProxQP returned no force split at t = {motion.t[j]:.3f} s ({status})."
            )
        lam = np.maximum(qp.results.x, 0.0) * weight  # [N] on unit edges
        produced = split.generators @ lam
        force_residual[j] = float(np.linalg.norm(produced[:3] - wrench[j, :3]))
        torque_residual[j] = float(np.linalg.norm(produced[3:] - wrench[j, 3:]))

        # ---- point forces and joint torques τ = RNEA - Σ J^T f
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        generalized = pin.rnea(model, data, q, v, a).copy()
        forces = (lam.reshape(-1, split.n_edges)[:, :, None] * split.edges).sum(axis=1)
        k = len(split.points)
        point_positions[j, :k] = split.points
        point_forces[j, :k] = forces
        point_contact[j, :k] = split.point_contact
        for frame, rows in split.frames:
            origin = data.oMf[frame].translation
            jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            f = forces[rows]
            torque = _cross(split.points[rows] - origin, f).sum(axis=0)
            generalized -= jacobian.T @ np.r_[f.sum(axis=0), torque]
        names = split.names
        contact_names.append(tuple(names))
        tau[j] = generalized[6:]
        base_residual[j] = float(np.linalg.norm(generalized[:6]))

    effort = np.asarray(model.effortLimit[6:], float)
    velocity_limit = np.asarray(model.velocityLimit[6:], float)
    with np.errstate(divide="ignore", invalid="ignore"):
        torque_ratio = np.where(effort > 0, np.abs(tau) / effort, 0.0)
        velocity_ratio = np.where(velocity_limit > 0, np.abs(motion.v[:, 6:]) / velocity_limit,
                                  0.0)
    margin = cwc_margins(plan, times, wrench, cache)
    reference = plan.at(times)
    plan_wrench = np.hstack([
        mass * (reference["rdd"] - gravity),
        reference["k_O_dot"] - np.cross(reference["r"], mass * gravity),
    ])
    plan_margin = cwc_margins(plan, times, plan_wrench, cache)
    return MotionDynamics(
        robot=humanoid.name, t=motion.t.copy(), knot=knots, phase=phases, com=com,
        momentum=momentum, momentum_rate=rate, acceleration=acceleration, wrench=wrench,
        margin=margin, plan_margin=plan_margin, contact_names=contact_names,
        point_positions=point_positions, point_forces=point_forces, point_contact=point_contact,
        force_residual=force_residual, torque_residual=torque_residual,
        base_residual=base_residual, tau=tau, effort_limit=effort, torque_ratio=torque_ratio,
        velocity_limit=velocity_limit, velocity_ratio=velocity_ratio,
        joint_names=list(motion.joint_names),
        solver={"name": "proxsuite.proxqp.dense", "warm_starts": warm_starts,
                "iterations": iterations, "status_counts": statuses},
        compute_time_s=_time.perf_counter() - start,
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` along the last axis (np.cross's overhead dominates on 3-vectors)."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


@dataclass(frozen=True)
class _PhaseSplit:
    """The force-split data of one phase: generators, Hessian, points, edges, sole frames."""

    generators: np.ndarray  # (6, G): [e; p × e], points then edges (eq. 1)
    scaled: np.ndarray  # S G
    hessian: np.ndarray  # (S G)^T S G + ρ I
    points: np.ndarray  # (P, 3)
    point_contact: np.ndarray  # (P,)
    edges: np.ndarray  # (P, n_e, 3) unit edges of every point
    n_edges: int
    frames: tuple  # ((sole frame id, point rows), ...)
    names: tuple

    @property
    def n(self) -> int:
        return self.generators.shape[1]

    @classmethod
    def build(cls, contacts, record, n_edges, kind, sole_ids) -> _PhaseSplit:
        columns, points, owner, edges, frames, start = [], [], [], [], [], 0
        for c, (contact, data) in enumerate(zip(contacts, record["contacts"], strict=True)):
            e = np.asarray(data.get("edges") or contact.friction_cone_edges(n_edges, kind))
            p = contact.points
            forces = np.repeat(e[None], len(p), axis=0).reshape(-1, 3)
            positions = np.repeat(p, len(e), axis=0)
            columns.append(np.hstack([forces, np.cross(positions, forces)]))
            points.append(p)
            owner += [c] * len(p)
            edges.append(np.repeat(e[None], len(p), axis=0))
            frames.append((sole_ids[data["foot"]], slice(start, start + len(p))))
            start += len(p)
        generators = np.vstack(columns).T
        scale = np.ones(6)  # S: torques weighed by 1/(1 m)
        scaled = generators * scale[:, None]
        hessian = scaled.T @ scaled + FORCE_REGULARIZATION * np.eye(generators.shape[1])
        return cls(generators, scaled, hessian, np.vstack(points), np.array(owner),
                   np.concatenate(edges), int(edges[0].shape[1]), tuple(frames),
                   tuple(c.name for c in contacts))
