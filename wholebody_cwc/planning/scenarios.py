"""Named planning scenarios, such as the paper's flat-ground experiment (Sec. IV-A)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..contact.schedule import ContactSchedule, Footstep, GaitTiming
from ..contact.surface import ContactSurface
from ..exceptions import InvalidInputError
from ..robot.humanoid import Humanoid


@dataclass
class Scenario:
    """A robot with a contact schedule.

    Attributes:
        name: Scenario name.
        robot: The humanoid.
        schedule: Its contact schedule.
        initial_com: Initial CoM [m] (the nominal CoM placed over the initial stance).
        description: One line.
        region: CoM region the scenario is planned with by default (the paper's scenarios use
            the paper's box, as in the paper; see ``cwc_planner.REGION_NAMES``).
        margin_lower_bound: Default ε_min of the CWC planner (0 enforces eq. 4).
        terrain: The terrain to draw, when there is one.
    """

    name: str
    robot: Humanoid
    schedule: ContactSchedule
    initial_com: np.ndarray
    description: str
    region: str = "derived"
    margin_lower_bound: float = 0.0
    terrain: object | None = None


def flat_walk_footsteps(
    robot: Humanoid,
    n_steps: int,
    step_length: float = 0.2,
    mu: float = 1.0,
    first_foot: str = "left",
):
    """Initial soles (nominal stance) and a straight walk of ``n_steps`` on flat ground.

    Footstep k (1-based) moves the stepping foot to ``x = k * step_length`` [m]; the last footstep
    brings the feet side by side. Feet alternate, starting with ``first_foot``.

    Returns:
        ``(initial_left, initial_right, footsteps)``.
    """
    if int(n_steps) != n_steps or n_steps < 1:
        raise InvalidInputError(f"n_steps = {n_steps}; expected an integer >= 1.")
    q = robot.q_nominal
    left = robot.sole_contact(q, "left", mu)
    right = robot.sole_contact(q, "right", mu)
    start = {"left": left, "right": right}
    feet = ("left", "right") if first_foot == "left" else ("right", "left")
    steps = []
    for k in range(1, n_steps + 1):
        foot = feet[(k - 1) % 2]
        x = min(k, n_steps - 1) * step_length if n_steps > 1 else 0.0
        base = start[foot]
        surface = ContactSurface(
            f"{foot}_sole_{k}", base.position + [x, 0.0, 0.0], base.rotation, base.vertices, mu
        )
        steps.append(Footstep(foot, surface))
    return left, right, steps


def paper_flat(robot: Humanoid | None = None) -> Scenario:
    """The paper's flat-ground walk (Sec. IV-A): μ = 1, exactly 549 knots.

    Talos by default; 12 footsteps of 0.2 m (the last one closing the stance), knots every 25 ms:
    1.6 s initial and final double support, 0.6 s single support, 0.3 s double support
    (64 + 64 + 12 x 24 + 11 x 12 = 548 intervals → 549 knots, 13.7 s).
    """
    robot = robot or Humanoid.from_name("talos")
    left, right, steps = flat_walk_footsteps(robot, 12, 0.2, mu=1.0)
    schedule = ContactSchedule.from_footsteps(left, right, steps, GaitTiming())
    initial_com = robot.nominal_com
    return Scenario(
        "paper-flat",
        robot,
        schedule,
        initial_com,
        "Talos on flat ground, mu = 1, 12 steps of 0.2 m, 549 knots (paper Sec. IV-A)",
        region="paper-box",
    )


def scaling_walk(n_knots_target: int, robot: Humanoid | None = None) -> Scenario:
    """A flat walk with about ``n_knots_target`` knots (for the scaling benchmark, Fig. 8).

    Uses the paper-flat timing (24 + 12 intervals a step) and picks the number of steps.
    """
    robot = robot or Humanoid.from_name("talos")
    timing = GaitTiming()
    n_steps = max(1, round((n_knots_target - 1 - 128 + 12) / 36))
    left, right, steps = flat_walk_footsteps(robot, n_steps, 0.2, mu=1.0)
    schedule = ContactSchedule.from_footsteps(left, right, steps, timing)
    # top up the final double support to hit the exact knot count
    missing = n_knots_target - schedule.n_knots
    if missing != 0:
        timing = GaitTiming(final_double_support=timing.final_double_support + missing * timing.dt)
        schedule = ContactSchedule.from_footsteps(left, right, steps, timing)
    return Scenario(
        f"scaling-{n_knots_target}",
        robot,
        schedule,
        robot.nominal_com,
        f"flat walk, {n_steps} steps, {schedule.n_knots} knots",
    )


SCENARIOS = {"paper-flat": paper_flat}


def get_scenario(name: str, robot: Humanoid | None = None) -> Scenario:
    """Scenario by name (``"paper-flat"``; more in later versions)."""
    if name not in SCENARIOS:
        raise InvalidInputError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}.")
    return SCENARIOS[name](robot)


def paper_tilted(robot: Humanoid | None = None) -> Scenario:
    """The paper's tilted terrain course (Sec. IV-B): μ = 0.4, exactly 268 knots.

    Talos by default, on :meth:`Terrain.tilted_course` with its defaults (4 rows of two
    0.4 x 0.4 m blocks tilted 15 deg, pitch/roll checkerboard, heights 0.15/0.30/0.30/0.15 m,
    μ = 0.4 everywhere), footsteps from :func:`footsteps_for_terrain`: one per block, row by
    row, left then right (8 footsteps; the feet end side by side on the last row).

    Timing (a slower gait than on flat ground), knots every 50 ms: 1.5 s initial double support
    (30 intervals), 8 single supports of 0.9 s (8 x 18 = 144), 7 intermediate double supports of
    0.45 s (7 x 9 = 63), 1.5 s final double support (30):
    30 + 144 + 63 + 30 = 267 intervals → 268 knots, 13.35 s (the paper: 268 samples,
    4556 = 268 x 17 decision variables).
    """
    from ..contact.footsteps import footsteps_for_terrain
    from ..contact.terrain import Terrain

    robot = robot or Humanoid.from_name("talos")
    terrain = Terrain.tilted_course()
    left, right, steps = footsteps_for_terrain(terrain, robot)
    timing = GaitTiming(
        dt=0.05,
        initial_double_support=1.5,
        single_support=0.9,
        double_support=0.45,
        final_double_support=1.5,
    )
    schedule = ContactSchedule.from_footsteps(left, right, steps, timing)
    initial_com = robot.nominal_com_over(left, right)  # soles put exactly on the ground
    return Scenario(
        "paper-tilted",
        robot,
        schedule,
        initial_com,
        "Talos on the tilted cinder-block course, mu = 0.4, 8 footsteps, 268 knots "
        "(paper Sec. IV-B)",
        region="paper-box",
        margin_lower_bound=5.0,  # the paper's "uniformly positive" margins (docs/experiments.md)
        terrain=terrain,
    )


SCENARIOS["paper-tilted"] = paper_tilted
