"""The result of a centroidal planner, and its JSON plan file.

A plan holds the knot trajectories and everything needed to re-check them; the file format is
``wholebody_cwc.plan``, version 1 (see ``docs/plan_format.md``).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import InvalidInputError, PlanFileError

PLAN_FORMAT = "wholebody_cwc.plan"
PLAN_VERSION = 1
_TRAJECTORY_KEYS = ("r", "rd", "rdd", "k_O", "k_O_dot")


def _number_array(source: str, field: str, value, shape: tuple) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (-1: any length), else PlanFileError."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise PlanFileError(
            f"{source}: {field} is not an array of numbers ({error}); expected shape "
            f"{shape}. The file is corrupt: write it again with CentroidalPlan.save."
        ) from error
    if array.ndim != len(shape) or any(
        s not in (-1, a) for s, a in zip(shape, array.shape, strict=True)
    ):
        raise PlanFileError(
            f"{source}: {field} has shape {array.shape}; expected {shape}. The file is corrupt "
            "or from another program: write it again with CentroidalPlan.save."
        )
    if not np.all(np.isfinite(array)):
        first = np.argwhere(~np.isfinite(array))[0].tolist()
        raise PlanFileError(
            f"{source}: {field} contains NaN or infinite values (first at index {first}); a "
            "plan holds finite numbers only. Re-plan, or fix the file."
        )
    return array


def check_plan_dict(data, source: str = "plan") -> None:
    """Check a plan-file dictionary against the format (the writer obeys the same checker).

    Checks the format and version, the keys, every array's shape and finiteness, the mass
    (finite, > 0), strictly increasing knot times, phase indices within the phase list (and
    every phase used, in order), phase times in order, and per-phase lists (CoM regions) of the
    phase list's length.

    Raises:
        PlanFileError: naming the field, the bad value and the fix.
    """
    if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
        raise PlanFileError(
            f"{source}: format = {data.get('format') if isinstance(data, dict) else data!r}; "
            f"expected {PLAN_FORMAT!r} (a file written by CentroidalPlan.save)."
        )
    if data.get("version") != PLAN_VERSION:
        raise PlanFileError(
            f"{source}: version = {data.get('version')!r}; this wholebody_cwc reads version "
            f"{PLAN_VERSION}. Re-plan with this version or upgrade."
        )
    required = ("planner", "robot", "mass", "gravity", "knots", "phases", "com_region",
                "weights", "disturbance", "boundary", "trajectory", "solver")
    missing = [key for key in required if key not in data]
    if missing:
        raise PlanFileError(f"{source}: missing key(s) {missing} in the plan file.")
    for key in ("planner", "robot"):
        if not isinstance(data[key], str) or not data[key]:
            raise PlanFileError(f"{source}: {key} = {data[key]!r}; expected a non-empty name.")
    mass = data["mass"]
    if isinstance(mass, bool) or not isinstance(mass, numbers.Real) or not (
        np.isfinite(mass) and mass > 0
    ):
        raise PlanFileError(f"{source}: mass = {mass!r}; expected a finite mass > 0 [kg].")
    _number_array(source, "gravity", data["gravity"], (3,))
    for key, kind in (("knots", dict), ("trajectory", dict), ("disturbance", dict),
                      ("phases", list), ("solver", dict), ("weights", dict)):
        if not isinstance(data[key], kind):
            raise PlanFileError(
                f"{source}: {key} is a {type(data[key]).__name__}; expected a {kind.__name__}."
            )
    knots = data["knots"]
    if "t" not in knots or "phase" not in knots:
        raise PlanFileError(f"{source}: knots needs 't' and 'phase'.")
    t = _number_array(source, "knots.t", knots["t"], (-1,))
    n = len(t)
    if n < 2:
        raise PlanFileError(f"{source}: knots.t has {n} knot(s); a plan has at least 2.")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise PlanFileError(
            f"{source}: knots.t is not strictly increasing (t[{k}] = {t[k]} s, t[{k + 1}] = "
            f"{t[k + 1]} s); knot times must increase."
        )
    phase = _number_array(source, "knots.phase", knots["phase"], (n,))
    phases = data["phases"]
    if np.any(phase != np.round(phase)):
        raise PlanFileError(f"{source}: knots.phase must hold whole phase indices.")
    if phase.min() < 0 or phase.max() >= len(phases):
        k = int(np.flatnonzero((phase < 0) | (phase >= len(phases)))[0])
        raise PlanFileError(
            f"{source}: knots.phase[{k}] = {int(phase[k])} is out of range: the plan has "
            f"{len(phases)} phases (indices 0..{len(phases) - 1})."
        )
    if np.any(np.diff(phase) < 0) or phase[0] != 0 or phase[-1] != len(phases) - 1:
        raise PlanFileError(
            f"{source}: the phase list has {len(phases)} entries but the knots use phases "
            f"{int(phase.min())}..{int(phase.max())} (in order from 0 to the last one); the "
            "phase list and knots.phase disagree."
        )
    previous_end = -np.inf
    for index, record in enumerate(phases):
        if not isinstance(record, dict) or not isinstance(record.get("contacts"), list):
            raise PlanFileError(f"{source}: phases[{index}] needs a 'contacts' list.")
        if "start" in record or "end" in record:
            start, end = record.get("start"), record.get("end")
            if not all(isinstance(v, numbers.Real) and np.isfinite(v) for v in (start, end)):
                raise PlanFileError(
                    f"{source}: phases[{index}] start/end = {start!r}/{end!r}; expected "
                    "finite times [s]."
                )
            if end < start or start < previous_end - 1e-9:
                raise PlanFileError(
                    f"{source}: phases[{index}] runs from {start} to {end} s (the previous "
                    f"phase ends at {previous_end} s); phase times must be in order."
                )
            previous_end = end
        for c, contact in enumerate(record["contacts"]):
            where = f"phases[{index}].contacts[{c}]"
            if not isinstance(contact, dict):
                raise PlanFileError(f"{source}: {where} is not a contact record.")
            if "points" in contact:
                _number_array(source, f"{where}.points", contact["points"], (-1, 3))
            if "normal" in contact:
                _number_array(source, f"{where}.normal", contact["normal"], (3,))
            mu = contact.get("mu", 1.0)
            if isinstance(mu, bool) or not isinstance(mu, numbers.Real) or not (
                np.isfinite(mu) and mu > 0
            ):
                raise PlanFileError(f"{source}: {where}.mu = {mu!r}; expected a finite mu > 0.")
    region = data["com_region"]
    if isinstance(region, dict) and isinstance(region.get("per_phase"), list):
        if len(region["per_phase"]) != len(phases):
            raise PlanFileError(
                f"{source}: com_region.per_phase has {len(region['per_phase'])} entries for "
                f"{len(phases)} phases; expected one per phase."
            )
    trajectory = data["trajectory"]
    for key in (*_TRAJECTORY_KEYS, "margin", "s"):
        if key not in trajectory:
            raise PlanFileError(f"{source}: missing key trajectory.{key} in the plan file.")
    for key in _TRAJECTORY_KEYS:
        _number_array(source, f"trajectory.{key}", trajectory[key], (n, 3))
    for key in ("margin", "s"):
        _number_array(source, f"trajectory.{key}", trajectory[key], (n,))
    disturbance = data["disturbance"]
    if "point" not in disturbance or "Q_w" not in disturbance:
        raise PlanFileError(f"{source}: disturbance needs 'point' and 'Q_w'.")
    _number_array(source, "disturbance.point", disturbance["point"], (n, 3))
    _number_array(source, "disturbance.Q_w", disturbance["Q_w"], (6, 6))
    if data.get("momentum_reference") is not None:
        _number_array(source, "momentum_reference", data["momentum_reference"], (n, 3))
    linearization = data.get("momentum_linearization")
    if linearization is not None:
        if not isinstance(linearization, dict) or set(linearization) != {"r", "rd"}:
            raise PlanFileError(
                f"{source}: momentum_linearization must be {{'r': [...], 'rd': [...]}}."
            )
        for key in ("r", "rd"):
            _number_array(source, f"momentum_linearization.{key}", linearization[key], (n, 3))


def phase_records(schedule, n_edges: int = 4, pyramid: str = "inner") -> list[dict]:
    """The plan-file form of a schedule's phases (world frame, SI units).

    Each phase: ``{"contacts": [{name, foot, points, normal, mu, edges, position, rotation,
    vertices}], "start", "end", "kind"}``; ``edges`` are the friction-cone edges used at every
    point of that contact (``n_edges``, ``pyramid``), so a checker can rebuild the cones.
    """
    records = []
    for phase in schedule.phases:
        contacts = [{
            "name": c.name, "foot": foot, "points": c.points.tolist(),
            "normal": c.normal.tolist(), "mu": c.mu,
            "edges": c.friction_cone_edges(n_edges, pyramid).tolist(),
            "position": c.position.tolist(), "rotation": c.rotation.tolist(),
            "vertices": c.vertices.tolist(),
        } for foot, c in zip(phase.feet, phase.contacts, strict=True)]
        records.append({"contacts": contacts, "start": phase.start, "end": phase.end,
                        "kind": phase.kind})
    return records


@dataclass
class CentroidalPlan:
    """CoM and angular-momentum trajectory at the knots, with the problem that produced it.

    Between knots the trajectory is the one eq. 11 implies: r̈ and k̇_O constant on
    ``(t[i], t[i+1]]`` (equal to their values at knot i+1), ṙ and k_O linear, r quadratic.

    Attributes:
        planner: ``"cwc"`` or ``"zmp"``.
        robot: Robot name.
        mass: m [kg].
        gravity: g [m/s^2] (3,).
        t: Knot times [s] (N,).
        phase: Phase index of every knot (N,).
        phases: Per phase, ``{"contacts": [{name, points, normal, mu, edges}]}`` (world frame).
        r: CoM [m] (N, 3).
        rd: CoM velocity [m/s] (N, 3).
        rdd: CoM acceleration [m/s^2] (N, 3).
        k_O: Angular momentum about the world origin [kg m^2/s] (N, 3).
        k_O_dot: Its rate [N m] (N, 3).
        margin: CWC margin ε [Q_w-norm of a wrench] (N,).
        s: Bound on |k_G|_1 [kg m^2/s] (N,) (for the ZMP planner: |k_G|_1 itself).
        com_region: ``{"kind": "polytope", "per_phase": [...]}`` (plan-file form).
        weights: ``{margin, momentum, com_acceleration}``.
        disturbance_points: p_w [m] (N, 3).
        disturbance_norm: Q_w (6, 6).
        boundary: Boundary conditions (plan-file form; None = free).
        solver: ``{name, status, iterations, build_time_s, solve_time_s, n_variables,
            n_constraints, ...}``.
        extra: Other recorded settings (margin lower bound, momentum-bound form, pyramid, ...).
    """

    planner: str
    robot: str
    mass: float
    gravity: np.ndarray
    t: np.ndarray
    phase: np.ndarray
    phases: list
    r: np.ndarray
    rd: np.ndarray
    rdd: np.ndarray
    k_O: np.ndarray
    k_O_dot: np.ndarray
    margin: np.ndarray
    s: np.ndarray
    com_region: dict
    weights: dict
    disturbance_points: np.ndarray
    disturbance_norm: np.ndarray
    boundary: dict
    solver: dict
    extra: dict = field(default_factory=dict)

    # --------------------------------------------------------------- derived quantities
    @property
    def n_knots(self) -> int:
        """Number of knots N."""
        return len(self.t)

    @property
    def k_G(self) -> np.ndarray:
        """Centroidal angular momentum ``k_G = k_O - m r × ṙ`` [kg m^2/s] (N, 3), eq. 12."""
        return self.k_O - self.mass * np.cross(self.r, self.rd)

    @property
    def k_G_l1(self) -> np.ndarray:
        """|k_G|_1 [kg m^2/s] (N,), eq. 13."""
        return np.abs(self.k_G).sum(axis=1)

    @property
    def momentum_reference(self) -> np.ndarray:
        """k_ref [kg m^2/s] (N, 3) that the bound s was taken about (zeros: the paper's)."""
        value = self.extra.get("momentum_reference")
        if value is None:
            return np.zeros((self.n_knots, 3))
        return np.asarray(value, dtype=float).reshape(self.n_knots, 3)

    @property
    def momentum_linearization(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(r̄, ṙ̄)`` [m, m/s] (N, 3) at which s bounds a linearized k_G, or None (eq. 18)."""
        value = self.extra.get("momentum_linearization")
        if value is None:
            return None
        return (np.asarray(value["r"], dtype=float).reshape(self.n_knots, 3),
                np.asarray(value["rd"], dtype=float).reshape(self.n_knots, 3))

    @property
    def bounded_momentum_l1(self) -> np.ndarray:
        """What s bounds [kg m^2/s] (N,): ``|k_G - k_ref|_1`` (eq. 18 / 22 about k_ref).

        With a momentum linearization ``(r̄, ṙ̄)`` k_G is the linearized
        ``k_O - m (r̄ × ṙ + r × ṙ̄ - r̄ × ṙ̄)`` (CwcProblem._momentum_rows_linearized).
        """
        k_g = self.k_G
        if self.momentum_linearization is not None:
            r_bar, rd_bar = self.momentum_linearization
            k_g = self.k_O - self.mass * (np.cross(r_bar, self.rd) + np.cross(self.r, rd_bar)
                                          - np.cross(r_bar, rd_bar))
        return np.abs(k_g - self.momentum_reference).sum(axis=1)

    @property
    def wrench(self) -> np.ndarray:
        """Contact wrench at every knot ``[m r̈ - m g; k̇_O - r × m g]`` [N, N m] (N, 6), eq. 4."""
        force = self.mass * (self.rdd - self.gravity)
        torque = self.k_O_dot - np.cross(self.r, self.mass * self.gravity)
        return np.hstack([force, torque])

    @property
    def duration(self) -> float:
        """Plan duration [s]."""
        return float(self.t[-1] - self.t[0])

    def integration_residuals(self) -> np.ndarray:
        """Max |residual| of the three lines of eq. 11 over all intervals (3,)."""
        dt = np.diff(self.t)[:, None]
        velocity = self.rd[1:] - self.rd[:-1] - self.rdd[1:] * dt
        position = self.r[1:] - self.r[:-1] - 0.5 * (self.rd[:-1] + self.rd[1:]) * dt
        momentum = self.k_O[1:] - self.k_O[:-1] - self.k_O_dot[1:] * dt
        return np.array([np.abs(x).max(initial=0.0) for x in (velocity, position, momentum)])

    def at(self, time) -> dict[str, np.ndarray]:
        """Trajectory at any time(s) [s], consistent with eq. 11.

        One time convention everywhere (this method, :func:`~wholebody_cwc.evaluate_trajectory`,
        the tracker and the plan file): knot k > 0 stands for the interval ``(t[k-1], t[k]]``,
        over which r̈[k] and k̇_O[k] act (backward Euler). At a knot time ``t[k]`` this returns
        knot k's values exactly (``at(plan.t)`` reproduces the knots, so evaluating a plan at
        its own knot times recovers its margins); r, ṙ and k_O are continuous.

        Args:
            time: Scalar or array of times within ``[t[0], t[-1]]`` [s].

        Returns:
            ``{"r", "rd", "rdd", "k_O", "k_O_dot", "k_G"}``, each (3,) or (M, 3).
        """
        scalar = np.ndim(time) == 0
        times = np.atleast_1d(np.asarray(time, float))
        if (
            np.any(~np.isfinite(times))
            or times.min() < self.t[0] - 1e-9
            or times.max() > self.t[-1] + 1e-9
        ):
            raise InvalidInputError(
                f"time {times.min()}..{times.max()} s is outside the plan "
                f"[{self.t[0]}, {self.t[-1]}] s."
            )
        # knot k stands for the interval (t[k-1], t[k]] (eq. 11, backward Euler): a time in it,
        # its end included, takes r̈[k] and k̇_O[k]; a time within 1e-9 s of a knot is that knot
        i = np.clip(np.searchsorted(self.t, times - 1e-9, side="right") - 1, 0, self.n_knots - 2)
        tau = (times - self.t[i])[:, None]
        acceleration = self.rdd[i + 1]
        k_dot = self.k_O_dot[i + 1]
        at_knot = np.isclose(times, self.t[0])[:, None]
        out = {
            "r": self.r[i] + self.rd[i] * tau + 0.5 * acceleration * tau**2,
            "rd": self.rd[i] + acceleration * tau,
            "rdd": np.where(at_knot, self.rdd[0], acceleration),
            "k_O": self.k_O[i] + k_dot * tau,
            "k_O_dot": np.where(at_knot, self.k_O_dot[0], k_dot),
        }
        out["k_G"] = out["k_O"] - self.mass * np.cross(out["r"], out["rd"])
        return {key: value[0] if scalar else value for key, value in out.items()}

    def summary(self) -> str:
        """One-paragraph text summary."""
        info = self.solver
        return (
            f"{self.planner} plan for {self.robot}: {self.n_knots} knots over "
            f"{self.duration:.2f} s, "
            f"{len(self.phases)} phases; {info.get('name')} {info.get('status')} in "
            f"{info.get('solve_time_s', float('nan')):.3f} s ({info.get('iterations')} it, "
            f"build {info.get('build_time_s', float('nan')):.3f} s, "
            f"{info.get('n_variables')} variables, {info.get('n_constraints')} constraints); "
            f"margin min {self.margin.min():.2f} / mean {self.margin.mean():.2f}; "
            f"max |k_G|_1 {self.k_G_l1.max():.3f} kg m^2/s"
        )

    # --------------------------------------------------------------- file format
    def to_dict(self) -> dict:
        """The plan-file dictionary (JSON-ready)."""
        return {
            "format": PLAN_FORMAT,
            "version": PLAN_VERSION,
            "planner": self.planner,
            "robot": self.robot,
            "mass": self.mass,
            "gravity": self.gravity.tolist(),
            "knots": {"t": self.t.tolist(), "phase": self.phase.astype(int).tolist()},
            "phases": self.phases,
            "com_region": self.com_region,
            "weights": self.weights,
            "disturbance": {
                "point": self.disturbance_points.tolist(),
                "Q_w": self.disturbance_norm.tolist(),
            },
            "boundary": self.boundary,
            "trajectory": {
                **{key: getattr(self, key).tolist() for key in _TRAJECTORY_KEYS},
                "margin": self.margin.tolist(),
                "s": self.s.tolist(),
            },
            "solver": self.solver,
            **self.extra,
        }

    def save(self, path: str | Path) -> Path:
        """Write the plan file (strict JSON, SI units) atomically. Returns the path.

        The content is checked first by :func:`check_plan_dict` (the checker :meth:`load`
        uses); non-finite settings (e.g. a NaN ``margin_lower_bound``) are written as ``null``.
        The file records its ``provenance`` (command, package version, git commit, dependency
        versions, time). The file is replaced only once it is complete: a full disk or a Ctrl-C
        leaves the earlier file intact.

        Raises:
            PlanFileError: the plan is not valid (NaN trajectories, ...): nothing is written.
            OSError: the file cannot be written.
        """
        from ..fileio import atomic_write, dumps_json, provenance

        path = Path(path)
        data = self.to_dict()
        check_plan_dict(data, f"{path} (plan to write)")
        data["provenance"] = provenance()
        return atomic_write(path, dumps_json(data))

    @classmethod
    def from_dict(cls, data: dict, source: str = "plan") -> CentroidalPlan:
        """Build from a plan-file dictionary, validating format, version and shapes.

        Raises:
            PlanFileError: wrong format or version, missing keys, inconsistent shapes,
                non-finite values, out-of-range phase indices, reversed times
                (:func:`check_plan_dict`).
        """
        check_plan_dict(data, source)
        try:
            trajectory = data["trajectory"]
            t = np.array(data["knots"]["t"], float)
            n = len(t)
            arrays = {key: np.array(trajectory[key], float) for key in _TRAJECTORY_KEYS}
            for key, value in arrays.items():
                if value.shape != (n, 3):
                    raise PlanFileError(
                        f"{source}: trajectory.{key} has shape {value.shape}; expected ({n}, 3)."
                    )
            margin = np.array(trajectory["margin"], float)
            s = np.array(trajectory["s"], float)
            if margin.shape != (n,) or s.shape != (n,):
                raise PlanFileError(f"{source}: trajectory.margin / s must have {n} entries.")
            known = {
                "format",
                "version",
                "planner",
                "robot",
                "mass",
                "gravity",
                "knots",
                "phases",
                "com_region",
                "weights",
                "disturbance",
                "boundary",
                "trajectory",
                "solver",
            }
            return cls(
                planner=data["planner"],
                robot=data["robot"],
                mass=float(data["mass"]),
                gravity=np.array(data["gravity"], float),
                t=t,
                phase=np.array(data["knots"]["phase"], int),
                phases=data["phases"],
                margin=margin,
                s=s,
                com_region=data["com_region"],
                weights=data["weights"],
                disturbance_points=np.array(data["disturbance"]["point"], float),
                disturbance_norm=np.array(data["disturbance"]["Q_w"], float),
                boundary=data["boundary"],
                solver=data["solver"],
                extra={k: v for k, v in data.items() if k not in known},
                **arrays,
            )
        except KeyError as error:
            raise PlanFileError(f"{source}: missing key {error} in the plan file.") from error
        except (TypeError, ValueError) as error:
            if isinstance(error, PlanFileError):
                raise
            raise PlanFileError(f"{source}: malformed plan file ({error}).") from error

    @classmethod
    def load(cls, path: str | Path) -> CentroidalPlan:
        """Read a plan file written by :meth:`save`.

        Raises:
            PlanFileError: not JSON, wrong format or version, or malformed content.
        """
        from ..fileio import loads_json

        path = Path(path)
        try:
            data = loads_json(Path(path).read_text())
        except (OSError, ValueError, UnicodeDecodeError) as error:
            raise PlanFileError(
                f"{path}: cannot read a JSON plan file ({error}); give a file written by "
                "CentroidalPlan.save (strict JSON)."
            ) from error
        return cls.from_dict(data, str(path))
