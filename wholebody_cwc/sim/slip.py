"""Slip per foot and step: how far each stance sole slid while it was meant to stick.

A *stance* is a maximal run of samples in which the controller holds a foot in contact
(``foot_active`` of :class:`~.simulation.SimulationResult`). Its slip is the largest distance
of the sole frame's origin from where it was ``impact_time`` after the stance began (the
touchdown's own settling is not slip), over the stance [m]. :func:`stance_slips` measures it on
any sampled trajectory of sole positions; :func:`simulation_slips` on a simulation.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInputError


def stance_slips(t, positions, active, impact_time: float = 0.02) -> list[dict]:
    """The slip of every stance of one foot.

    Args:
        t: Sample times [s] (M,), increasing.
        positions: Sole positions [m] (M, 3).
        active: Whether the foot is in stance at each sample (M,).
        impact_time: Time after a stance's first sample at which its reference position is
            taken [s].

    Returns:
        One ``{start_s, end_s, slip_m}`` a stance, in time order.
    """
    t = np.asarray(t, float)
    positions = np.asarray(positions, float)
    active = np.asarray(active, bool)
    if t.ndim != 1 or positions.shape != (len(t), 3) or active.shape != t.shape:
        raise InvalidInputError(
            f"stance_slips: t {t.shape}, positions {positions.shape}, active {active.shape}; "
            "expected (M,), (M, 3) and (M,)."
        )
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        raise InvalidInputError("stance_slips: sample times must increase.")
    out = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], active.astype(int), [0]])))
    for first, stop in zip(edges[::2], edges[1::2], strict=True):
        times = t[first:stop]
        settled = first + int(np.searchsorted(times, times[0] + impact_time - 1e-12))
        settled = min(settled, stop - 1)
        distance = np.linalg.norm(positions[settled:stop] - positions[settled], axis=1)
        out.append({"start_s": float(times[0]), "end_s": float(times[-1]),
                    "slip_m": float(distance.max())})
    return out


def sole_positions(humanoid, q) -> dict:
    """``{foot: (M, 3) sole-frame positions [m]}`` of the configurations ``q`` (M, nq)."""
    import pinocchio as pin

    model, data = humanoid.model, humanoid.model.createData()
    ids = {foot: humanoid.frame_id(humanoid.sole_frame(foot)) for foot in ("left", "right")}
    out = {foot: np.empty((len(q), 3)) for foot in ids}
    for k, qk in enumerate(np.asarray(q, float)):
        pin.framesForwardKinematics(model, data, qk)
        for foot, frame in ids.items():
            out[foot][k] = data.oMf[frame].translation
    return out


def simulation_slips(humanoid, result, impact_time: float = 0.02) -> list[dict]:
    """Every stance of a :class:`~.simulation.SimulationResult`, both feet, in time order.

    Returns:
        ``{foot, step, start_s, end_s, slip_m}`` rows; ``step`` counts that foot's stances
        from 0.
    """
    positions = sole_positions(humanoid, result.q)
    rows = []
    for index, foot in enumerate(("left", "right")):
        stances = stance_slips(result.t, positions[foot], result.foot_active[:, index],
                               impact_time)
        rows += [{"foot": foot, "step": k, **s} for k, s in enumerate(stances)]
    return sorted(rows, key=lambda row: row["start_s"])
