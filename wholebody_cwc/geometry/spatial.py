"""Small spatial-algebra helpers shared by every stage (eqs. 6-7 of the paper).

Conventions used everywhere in the package:

* A wrench is ``w = (f, tau)`` in R^6: force [N] first, then torque [N m], both expressed in the
  world frame, the torque taken about the world origin O unless stated otherwise.
* Rotations are 3x3 matrices ``rotation_local_to_world`` whose columns are the local axes in world.
"""

from __future__ import annotations

import numpy as np

#: Gravitational acceleration of the paper [m/s^2] (Sec. II-B, below eq. 4).
GRAVITY = np.array([0.0, 0.0, -9.81])


def skew(x: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix of a 3-vector (eq. 7): ``skew(x) @ y == np.cross(x, y)``.

    Args:
        x: Vector (3,), any unit.

    Returns:
        (3, 3) matrix.
    """
    x = np.asarray(x, dtype=float)
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def wrench_transform(point: np.ndarray) -> np.ndarray:
    """Matrix T(p) of eq. 6 mapping a wrench applied at ``point`` to the same wrench at the origin.

    Args:
        point: Application point p_w (3,) [m], world frame.

    Returns:
        (6, 6) matrix ``[[I, 0], [skew(p), I]]``.
    """
    transform = np.eye(6)
    transform[3:, :3] = skew(point)
    return transform


def rotation_about_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about a (not necessarily unit) ``axis`` (Rodrigues)."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    k = skew(axis)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def rpy_to_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` from roll, pitch, yaw [rad]."""
    return (
        rotation_about_axis([0, 0, 1], yaw)
        @ rotation_about_axis([0, 1, 0], pitch)
        @ rotation_about_axis([1, 0, 0], roll)
    )
