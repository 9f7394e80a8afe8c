"""Evaluate any centroidal trajectory against a contact schedule (Sec. IV-B, Figs. 10 and 12).

Given knot times, CoM position and acceleration, the rate of angular momentum about the world
origin, and the contact phases, :func:`evaluate_trajectory` computes at every knot

* the contact wrench the motion needs (eq. 4): ``w = [m (r̈ - g); k̇_O - r × m g]`` [N, N m];
* its CWC margin ε (eq. 8) with the planner's linearized cones and defaults (4-edge inner
  pyramid, Q_w = I, p_w = middle of the stance soles): negative outside the cone;
* contact forces: point forces ``f_j`` at the contact points (the polygon vertices), from one
  small convex program a knot (all knots solved at once, block-diagonal, by Clarabel)::

      min  Σ_a W_a |e_a|  +  c_σ Σ_j σ_j  +  c_u Σ_feet u  +  ρ Σ_j |f_j|² / 2
      s.t. Σ_j f_j - e_f = f,   Σ_j (p_j - c) × f_j - e_τ = τ_c       (the wrench, about c)
           n_j . f_j >= 0                                              (unilateral)
           |f_j,t| <= μ_j n_j . f_j + σ_j,  σ_j >= 0                   (friction, relaxed)
           |F_t|² <= u (F_n + δ)  per foot, F = Σ_{j in the foot} f_j   (friction economy)

  in units of the weight m|g| (and m|g| x 1 m for torques), c the middle of the stance soles.
  Weights: force residual W = 100, friction excess c_σ = 10, tilting torques (τ_x, τ_y) W = 1,
  yaw torque W = 1000, economy c_u = 1e-3, regularization ρ = 1e-5, δ = 1e-3. So the forces
  reproduce the wrench whenever unilateral point forces can (residual ≈ 0), with the least
  friction excess (sliding shows up as excess, not as residual); a wrench that needs pulling or
  a centre of pressure outside the soles (tipping) leaves a torque residual, never absorbed by
  fake friction; among equivalent distributions the feet share the tangential load in
  proportion to their normal load. The friction constraint is the **exact Coulomb cone**
  (``friction="coulomb"``, default; a second-order cone) or the planner's linearized pyramid
  (``friction="pyramid"``: the ``n_edges`` faces of the ``pyramid`` kind);
* friction-cone violations: a knot violates when a point force exceeds its cone by more than
  ``tolerance`` x m|g| (excess ``|f_t| - μ f_n`` [N] for Coulomb), i.e. when no distribution
  inside the cones reproduces the wrench; the sliding measure is each foot's resultant force
  ratio ``|F_t| / F_n`` (in its contact frame; independent of how the force spreads over the
  sole); the worst knot is the one with the largest excess if any knot violates, else the one
  with the largest ``(|F_t| / F_n) / μ``, reported with that ratio and μ (point-level ratios:
  :attr:`TrajectoryEvaluation.point_friction_ratio`);
* on flat stances (every contact normal vertical, all contact points within 1 mm in height)
  the ZMP on the contact plane z0, ``p = ((z0 f_x - τ_y) / f_z, (τ_x + z0 f_y) / f_z, z0)``
  (τ about the origin), against the support polygon (convex hull of the contact points):
  inside or not, and the signed distance to its boundary [m] (positive inside).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..contact.schedule import ContactPhase, ContactSchedule
from ..contact.surface import ContactSurface
from ..contact.wrench_cone import WrenchConeCache, _inverse_spd
from ..exceptions import InvalidInputError
from ..geometry.spatial import GRAVITY
from .contact_forces import flat_zmp, solve_forces

FRICTION_MODELS = ("coulomb", "pyramid")



@dataclass
class TrajectoryEvaluation:
    """Per-knot diagnosis of a centroidal trajectory (SI units, world frame).

    Arrays over knots have length N; over contact points, shape (N, P) with P the largest number
    of contact points of a phase, padded with NaN (forces) / -1 (indices) where a knot has fewer.

    Attributes:
        t: Knot times [s] (N,).
        phase: Phase index of every knot (N,).
        wrench: Needed contact wrench ``[f; τ_O]`` (eq. 4) [N, N m] (N, 6).
        margin: CWC margin ε (eq. 8) [Q_w-norm of a wrench] (N,); negative outside the cone.
        friction_model: ``"coulomb"`` (exact cone) or ``"pyramid"`` (linearized).
        n_edges: Edges of the linearized friction cones (margin; and forces if pyramid).
        pyramid: ``"inner"`` or ``"outer"``.
        contact_names: Names of the contacts of every phase.
        point_contact: Index (in its phase) of the contact of every point (N, P), -1 padding.
        point_positions: Contact points [m] (N, P, 3).
        point_forces: Forces at the points [N] (N, P, 3).
        normal_force: Normal component ``n . f`` [N] (N, P).
        tangential_force: Tangential magnitude ``|f_t|`` [N] (N, P).
        friction_excess: Excess over the friction cone [N] (N, P); > 0 violates. Coulomb:
            ``|f_t| - μ f_n``; pyramid: largest face excess.
        point_mu: Friction coefficient of every point (N, P).
        contact_forces: Resultant force of every contact [N] (N, C, 3), C the most contacts
            (NaN where a knot has fewer contacts).
        contact_friction_ratio: ``|F_t| / F_n`` of every contact's resultant force in its own
            frame (N, C) (inf if F_n <= 0 with F_t > 0).
        contact_mu: Friction coefficient of every contact (N, C).
        friction_ratio: Largest contact ratio of the knot, ``max_c |F_c,t| / F_c,n`` (N,).
        friction_usage: ``max_c (|F_c,t| / F_c,n) / μ_c`` (N,); > 1: a foot's resultant force
            is outside its Coulomb cone (it slides).
        friction_violation: Whether a point force leaves its cone by more than ``tolerance``
            m|g| (N,): no force distribution inside the friction cones reproduces the wrench
            (a resultant outside the cone, or a yaw torque the soles cannot hold).
        force_residual: ``|Σ f_j - f|`` [N] (N,).
        torque_residual: ``|Σ (p_j - c) × f_j - τ_c|`` [N m] (N,).
        wrench_reproduced: Whether both residuals are below ``tolerance`` m|g| (x 1 m) (N,).
        zmp_defined: Whether the stance is flat (ZMP evaluated) (N,).
        zmp: ZMP [m] (N, 3); NaN where not flat or f_z <= 0.
        zmp_distance: Signed distance from the ZMP to the support-polygon boundary [m] (N,),
            positive inside; NaN where not defined.
        zmp_inside: ZMP strictly inside (distance > 0) (N,); False where not defined.
        mass: m [kg].
        gravity: g [m/s^2] (3,).
        tolerance: Relative tolerance (of m|g|) used for the flags.
        solver: ``{name, status, iterations, solve_time_s, n_variables, n_constraints}``.
        evaluation_time_s: Wall time of the whole evaluation [s].
    """

    t: np.ndarray
    phase: np.ndarray
    wrench: np.ndarray
    margin: np.ndarray
    friction_model: str
    n_edges: int
    pyramid: str
    contact_names: list
    point_contact: np.ndarray
    point_positions: np.ndarray
    point_forces: np.ndarray
    normal_force: np.ndarray
    tangential_force: np.ndarray
    friction_excess: np.ndarray
    point_mu: np.ndarray
    contact_forces: np.ndarray
    contact_friction_ratio: np.ndarray
    contact_mu: np.ndarray
    friction_ratio: np.ndarray
    friction_usage: np.ndarray
    friction_violation: np.ndarray
    force_residual: np.ndarray
    torque_residual: np.ndarray
    wrench_reproduced: np.ndarray
    zmp_defined: np.ndarray
    zmp: np.ndarray
    zmp_distance: np.ndarray
    zmp_inside: np.ndarray
    mass: float
    gravity: np.ndarray
    tolerance: float
    solver: dict = field(default_factory=dict)
    evaluation_time_s: float = 0.0

    # ------------------------------------------------------------------ derived
    @property
    def n_knots(self) -> int:
        """Number of knots N."""
        return len(self.t)

    @property
    def margin_violations(self) -> np.ndarray:
        """Knots with a negative CWC margin (below ``-tolerance`` m|g|)."""
        return np.flatnonzero(self.margin < -self.tolerance * self.weight)

    @property
    def weight(self) -> float:
        """Weight m |g| [N]."""
        return float(self.mass * np.linalg.norm(self.gravity))

    @property
    def n_friction_violations(self) -> int:
        """Number of knots whose forces leave the friction cone."""
        return int(np.count_nonzero(self.friction_violation))

    @property
    def friction_violation_knots(self) -> np.ndarray:
        """Indices of the knots that violate friction."""
        return np.flatnonzero(self.friction_violation)

    @property
    def knot_friction_excess(self) -> np.ndarray:
        """Largest point-force excess over its friction cone at every knot [N] (N,)."""
        return np.nanmax(np.where(self.point_contact >= 0, self.friction_excess, 0.0), axis=1)

    @property
    def worst_friction_knot(self) -> int:
        """The worst friction knot.

        The knot with the largest friction excess if any knot violates, else the one with the
        largest foot-resultant usage ``(|F_t| / F_n) / μ``.
        """
        if self.n_friction_violations:
            return int(np.argmax(self.knot_friction_excess))
        return int(np.nanargmax(self.friction_usage))

    @property
    def worst_friction(self) -> dict:
        """Friction at :attr:`worst_friction_knot`.

        ``{knot, t, ratio, mu, usage, contact, point_ratio, excess}``: ``ratio`` is the largest
        foot-resultant ``|F_t| / F_n`` of that knot (``contact`` its foot, ``mu`` its friction
        coefficient, ``usage = ratio / mu``); ``point_ratio`` the largest ``|f_t| / f_n`` of its
        loaded points; ``excess`` [N] the largest point excess.
        """
        i = self.worst_friction_knot
        usage = self.contact_friction_ratio[i] / self.contact_mu[i]
        c = int(np.nanargmax(usage))
        point_ratio = self.point_friction_ratio[i]
        return {
            "knot": i,
            "t": float(self.t[i]),
            "ratio": float(self.contact_friction_ratio[i, c]),
            "mu": float(self.contact_mu[i, c]),
            "usage": float(usage[c]),
            "contact": self.contact_names[self.phase[i]][c],
            "point_ratio": float(np.nanmax(point_ratio, initial=0.0)),
            "excess": float(self.knot_friction_excess[i]),
        }

    @property
    def point_friction_ratio(self) -> np.ndarray:
        """``|f_t| / f_n`` of every point force (N, P); NaN where f_n < 1e-3 m|g| (unloaded)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = self.tangential_force / self.normal_force
        return np.where(self.normal_force >= 1e-3 * self.weight, ratio, np.nan)

    @property
    def n_not_reproduced(self) -> int:
        """Knots whose wrench no unilateral forces reproduce (tipping or pulling)."""
        return int(np.count_nonzero(~self.wrench_reproduced))

    @property
    def n_zmp_outside(self) -> int:
        """Flat-stance knots with the ZMP not strictly inside the support polygon."""
        return int(np.count_nonzero(self.zmp_defined & ~self.zmp_inside))

    def summary(self) -> str:
        """Multi-line text summary."""
        worst_margin = int(np.argmin(self.margin))
        lines = [
            f"trajectory evaluation: {self.n_knots} knots over {self.t[0]:.2f}-{self.t[-1]:.2f} s "
            f"({self.evaluation_time_s:.3f} s; force QP {self.solver.get('solve_time_s', 0):.3f} "
            f"s, {self.solver.get('status')})",
            f"  CWC margin ({self.n_edges}-edge {self.pyramid} pyramid): min "
            f"{self.margin[worst_margin]:.3g} at knot {worst_margin} (t = "
            f"{self.t[worst_margin]:.3f} s), mean {self.margin.mean():.3g}; "
            f"{len(self.margin_violations)} knots negative",
        ]
        model = (
            "exact Coulomb cone"
            if self.friction_model == "coulomb"
            else f"{self.n_edges}-edge {self.pyramid} pyramid"
        )
        worst = self.worst_friction
        lines.append(
            f"  friction ({model}): {self.n_friction_violations} knots violate; worst at knot "
            f"{worst['knot']} (t = {worst['t']:.3f} s): foot |F_t|/F_n = {worst['ratio']:.3f} "
            f"against mu = {worst['mu']:g} (usage {worst['usage']:.2f}, {worst['contact']!r}), "
            f"point |f_t|/f_n up to {worst['point_ratio']:.3f}, excess {worst['excess']:.3g} N"
        )
        lines.append(
            f"  wrench residual: max {self.force_residual.max():.2e} N, "
            f"{self.torque_residual.max():.2e} N m; {self.n_not_reproduced} knots not reproduced "
            "by unilateral forces (tipping or pulling)"
        )
        n_flat = int(np.count_nonzero(self.zmp_defined))
        if n_flat:
            distance = np.where(self.zmp_defined, self.zmp_distance, np.inf)
            k = int(np.nanargmin(distance))
            lines.append(
                f"  ZMP on flat stances ({n_flat} knots): {self.n_zmp_outside} outside the support "
                f"polygon; min distance to its edge {self.zmp_distance[k]:.4f} m at knot {k}"
            )
        else:
            lines.append("  ZMP: no flat stance (all knots have tilted or non-coplanar contacts)")
        return "\n".join(lines)


# ---------------------------------------------------------------------- input handling
@dataclass(frozen=True)
class _Phase:
    contacts: tuple[ContactSurface, ...]
    start: float
    end: float

    @property
    def support_center(self) -> np.ndarray:
        return np.mean([c.center for c in self.contacts], axis=0)


def _contact_from_dict(data: dict, label: str) -> ContactSurface:
    try:
        return ContactSurface(
            data.get("name", label),
            np.asarray(data["position"], float),
            np.asarray(data["rotation"], float),
            np.asarray(data["vertices"], float),
            float(data["mu"]),
        )
    except KeyError as error:
        raise InvalidInputError(
            f"{label}: plan contact lacks key {error}; expected name, position, rotation, "
            "vertices, mu (as CwcPlanner writes them)."
        ) from error


def _normalize_phases(phases) -> tuple[list[_Phase], np.ndarray | None, np.ndarray | None]:
    """→ (phases, schedule knot times or None, schedule phase_of_knot or None)."""
    if isinstance(phases, ContactSchedule):
        out = [_Phase(tuple(p.contacts), p.start, p.end) for p in phases.phases]
        return out, phases.t, phases.phase_of_knot
    if not isinstance(phases, Sequence) or isinstance(phases, str) or not phases:
        raise InvalidInputError(
            f"phases = {phases!r}; expected a ContactSchedule, a list of ContactPhase, or a "
            "CentroidalPlan's phases (list of dicts)."
        )
    out = []
    for k, phase in enumerate(phases):
        if isinstance(phase, ContactPhase):
            out.append(_Phase(tuple(phase.contacts), phase.start, phase.end))
        elif isinstance(phase, dict):
            contacts = phase.get("contacts")
            if not contacts:
                raise InvalidInputError(f"phases[{k}] has no contacts; expected at least one.")
            out.append(
                _Phase(
                    tuple(
                        _contact_from_dict(c, f"phases[{k}].contacts[{j}]")
                        for j, c in enumerate(contacts)
                    ),
                    float(phase.get("start", np.nan)),
                    float(phase.get("end", np.nan)),
                )
            )
        else:
            raise InvalidInputError(
                f"phases[{k}] = {phase!r}; expected a ContactPhase or a plan phase dict."
            )
    return out, None, None


def _array(name: str, value, shape: tuple) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != shape:
        raise InvalidInputError(f"{name} has shape {array.shape}; expected {shape}.")
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise InvalidInputError(
            f"{name} contains NaN or infinite values (first at index {bad.tolist()}); expected "
            "finite numbers."
        )
    return array


def _ratios(normal, tangential, weight) -> np.ndarray:
    """|f_t| / f_n per point; 0 for an unloaded point, inf for friction without normal force."""
    normal = np.asarray(normal, float)
    tangential = np.asarray(tangential, float)
    small = 1e-9 * weight
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(normal > small, tangential / np.maximum(normal, small), 0.0)
    ratio = np.where((normal <= small) & (tangential > 1e-7 * weight), np.inf, ratio)
    return np.where(np.isnan(normal), np.nan, ratio)


# ---------------------------------------------------------------------- the evaluator
def evaluate_trajectory(
    t,
    r,
    rdd,
    k_O_dot,
    phases,
    mass: float,
    gravity=GRAVITY,
    *,
    phase_of_knot=None,
    disturbance_points=None,
    disturbance_norm=None,
    n_edges: int = 4,
    pyramid: str = "inner",
    friction: str = "coulomb",
    tolerance: float = 1e-5,
    cache: WrenchConeCache | None = None,
    coplanar_tolerance: float = 1e-3,
) -> TrajectoryEvaluation:
    """Wrench, CWC margin, contact forces, friction and ZMP of a trajectory at every knot.

    Args:
        t: Knot times [s] (N,).
        r: CoM [m] (N, 3).
        rdd: CoM acceleration [m/s^2] (N, 3).
        k_O_dot: Rate of angular momentum about the world origin [N m] (N, 3).
        phases: A :class:`ContactSchedule`, a list of :class:`ContactPhase`, or the ``phases``
            of a :class:`CentroidalPlan` (dicts with contacts position/rotation/vertices/mu).
        mass: m [kg].
        gravity: g [m/s^2] (3,).
        phase_of_knot: Phase index of every knot (N,); default: the schedule's when ``t`` are
            its knots, else from the phases' start/end times like :class:`ContactSchedule`
            (knot i > 0 belongs to the phase containing (t[i-1], t[i]]).
        disturbance_points: p_w per knot [m] (N, 3); default (as the planner): the middle of
            the stance soles.
        disturbance_norm: Q_w (6, 6); default identity.
        n_edges: Friction-pyramid edges of the CWC (margin) and of ``friction="pyramid"``.
        pyramid: ``"inner"`` or ``"outer"``.
        friction: ``"coulomb"`` (exact cone, default) or ``"pyramid"`` for the force program.
        tolerance: Flags use ``tolerance * m |g|`` [N] (friction excess, residual; the torque
            residual in N m with a 1 m lever).
        cache: A :class:`WrenchConeCache` to reuse (e.g. ``planner.cache``); must match
            ``n_edges`` and ``pyramid``.
        coplanar_tolerance: Height spread [m] below which contact points count as coplanar.

    Returns:
        The :class:`TrajectoryEvaluation`.

    Raises:
        InvalidInputError: wrong shapes, NaN, unknown options, knots outside the phases.
        SolverError: the force program failed.
    """
    start_time = time.perf_counter()
    t = np.asarray(t, float)
    if t.ndim != 1 or len(t) < 1:
        raise InvalidInputError(f"t has shape {t.shape}; expected (N,) knot times with N >= 1.")
    n = len(t)
    t = _array("t", t, (n,))
    r = _array("r", r, (n, 3))
    rdd = _array("rdd", rdd, (n, 3))
    k_O_dot = _array("k_O_dot", k_O_dot, (n, 3))
    gravity = _array("gravity", gravity, (3,))
    mass = float(mass)
    if not np.isfinite(mass) or mass <= 0:
        raise InvalidInputError(f"mass = {mass} kg; expected > 0.")
    if friction not in FRICTION_MODELS:
        raise InvalidInputError(f"friction = {friction!r}; expected one of {FRICTION_MODELS}.")
    if not np.isfinite(tolerance) or tolerance <= 0:
        raise InvalidInputError(f"tolerance = {tolerance}; expected a small number > 0.")
    phase_list, schedule_t, schedule_phase = _normalize_phases(phases)
    phase = _phase_of_knot(t, phase_list, phase_of_knot, schedule_t, schedule_phase)

    weight_vector = mass * gravity
    force = mass * (rdd - gravity)
    torque = k_O_dot - np.cross(r, weight_vector)
    wrench = np.hstack([force, torque])
    weight = float(mass * np.linalg.norm(gravity))
    if weight <= 0:
        raise InvalidInputError("gravity is zero; the evaluator normalizes by the weight m|g|.")

    centres = np.array([p.support_center for p in phase_list])
    if disturbance_points is None:
        points_w = centres[phase]
    else:
        points_w = _array("disturbance_points", disturbance_points, (n, 3))
    q_inverse = np.eye(6) if disturbance_norm is None else _inverse_spd(disturbance_norm)

    cache = cache or WrenchConeCache(n_edges, pyramid)
    if (cache.n_edges, cache.pyramid) != (n_edges, pyramid):
        raise InvalidInputError(
            f"the cone cache was built for n_edges = {cache.n_edges}, pyramid = "
            f"{cache.pyramid!r}; expected {n_edges}, {pyramid!r}."
        )
    margin = np.empty(n)
    for k, ph in enumerate(phase_list):
        knots = np.flatnonzero(phase == k)
        if len(knots) == 0:
            continue
        facets = cache.get(list(ph.contacts)).facets  # (n_f, 6)
        p = points_w[knots]  # (n, 3)
        # T(p)^T a = [a_f + a_τ × p; a_τ] (eq. 6), per knot and facet
        a_f = facets[None, :, :3] + np.cross(facets[None, :, 3:], p[:, None, :])
        transformed = np.concatenate([a_f, np.broadcast_to(facets[None, :, 3:], a_f.shape)], -1)
        scale = np.sqrt(np.einsum("kfi,ij,kfj->kf", transformed, q_inverse, transformed))
        margin[knots] = np.min(-(wrench[knots] @ facets.T) / scale, axis=1)

    forces = solve_forces(wrench, phase, phase_list, centres, weight, friction, n_edges, pyramid)
    flat = flat_zmp(wrench, phase, phase_list, coplanar_tolerance)

    (point_forces, point_positions, point_contact, point_mu, normal, tangential, excess) = forces[
        "points"
    ]
    contact_forces = forces["contact_forces"]
    n_contacts = contact_forces.shape[1]
    contact_ratio = np.full((n, n_contacts), np.nan)
    contact_mu = np.full((n, n_contacts), np.nan)
    for k, ph in enumerate(phase_list):
        knots = np.flatnonzero(phase == k)
        for c, contact in enumerate(ph.contacts):
            resultant = contact_forces[knots, c]
            f_n = resultant @ contact.normal
            f_t = np.linalg.norm(resultant - f_n[:, None] * contact.normal, axis=1)
            contact_ratio[knots, c] = _ratios(f_n, f_t, weight)
            contact_mu[knots, c] = contact.mu
    with np.errstate(invalid="ignore"):
        friction_ratio = np.nanmax(contact_ratio, axis=1)
        usage = np.nanmax(contact_ratio / contact_mu, axis=1)
    valid = point_contact >= 0
    violation = np.max(np.where(valid, excess, 0.0), axis=1) > tolerance * weight
    residual_ok = (forces["force_residual"] <= tolerance * weight) & (
        forces["torque_residual"] <= tolerance * weight
    )
    return TrajectoryEvaluation(
        t=t,
        phase=phase,
        wrench=wrench,
        margin=margin,
        friction_model=friction,
        n_edges=int(n_edges),
        pyramid=pyramid,
        contact_names=[[c.name for c in p.contacts] for p in phase_list],
        point_contact=point_contact,
        point_positions=point_positions,
        point_forces=point_forces,
        normal_force=normal,
        tangential_force=tangential,
        friction_excess=excess,
        point_mu=point_mu,
        contact_forces=contact_forces,
        contact_friction_ratio=contact_ratio,
        contact_mu=contact_mu,
        friction_ratio=friction_ratio,
        friction_usage=usage,
        friction_violation=violation,
        force_residual=forces["force_residual"],
        torque_residual=forces["torque_residual"],
        wrench_reproduced=residual_ok,
        zmp_defined=flat["defined"],
        zmp=flat["zmp"],
        zmp_distance=flat["distance"],
        zmp_inside=flat["inside"],
        mass=mass,
        gravity=gravity,
        tolerance=float(tolerance),
        solver=forces["solver"],
        evaluation_time_s=time.perf_counter() - start_time,
    )


def evaluate_plan(plan, **options) -> TrajectoryEvaluation:
    """:func:`evaluate_trajectory` of a :class:`CentroidalPlan` with its own settings.

    Uses the plan's knots, phases, mass, gravity, disturbance points and Q_w, and its friction
    pyramid (``plan.extra["friction_pyramid"]``, default 4-edge inner); ``options`` override
    (e.g. ``friction="pyramid"``, ``cache=planner.cache``).
    """
    pyramid_info = plan.extra.get("friction_pyramid", {}) if isinstance(plan.extra, dict) else {}
    kwargs = {
        "phase_of_knot": plan.phase,
        "disturbance_points": plan.disturbance_points,
        "disturbance_norm": plan.disturbance_norm,
        "n_edges": int(pyramid_info.get("n_edges", 4)),
        "pyramid": pyramid_info.get("kind", "inner"),
    }
    kwargs.update(options)
    return evaluate_trajectory(
        plan.t, plan.r, plan.rdd, plan.k_O_dot, plan.phases, plan.mass, plan.gravity, **kwargs
    )


def _phase_of_knot(t, phases, given, schedule_t, schedule_phase) -> np.ndarray:
    n = len(t)
    if given is not None:
        phase = np.asarray(given)
        if phase.shape != (n,) or not np.all(np.equal(np.mod(phase, 1), 0)):
            raise InvalidInputError(
                f"phase_of_knot has shape {phase.shape}; expected ({n},) integer phase indices."
            )
        phase = phase.astype(int)
        if phase.min() < 0 or phase.max() >= len(phases):
            raise InvalidInputError(
                f"phase_of_knot has values {phase.min()}..{phase.max()}; expected 0.."
                f"{len(phases) - 1} ({len(phases)} phases)."
            )
        return phase
    if schedule_t is not None and len(schedule_t) == n and np.allclose(schedule_t, t):
        return np.asarray(schedule_phase, int).copy()
    ends = np.array([p.end for p in phases], float)
    starts = np.array([p.start for p in phases], float)
    if not np.all(np.isfinite(ends)) or not np.all(np.isfinite(starts)):
        raise InvalidInputError(
            "the phases have no start/end times; pass phase_of_knot (e.g. plan.phase)."
        )
    if t[0] < starts[0] - 1e-9 or t[-1] > ends[-1] + 1e-9:
        raise InvalidInputError(
            f"knot times {t[0]:.3f}..{t[-1]:.3f} s exceed the phases "
            f"{starts[0]:.3f}..{ends[-1]:.3f} s."
        )
    phase = np.minimum(np.searchsorted(ends, t - 1e-9), len(phases) - 1)
    phase[0] = 0 if abs(t[0] - starts[0]) < 1e-9 else phase[0]
    return phase



