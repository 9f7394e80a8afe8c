"""Rigid and scaled transforms as Meshcat wants them (4 x 4, quaternions x y z w).

Lengths [m].
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError

if TYPE_CHECKING:  # pragma: no cover
    pass


def rotation_y_to(direction: np.ndarray) -> np.ndarray:
    """Rotation matrix taking the +y axis (three.js cylinder/cone axis) to ``direction``."""
    d = direction / np.linalg.norm(direction)
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d).toRotationMatrix()


def homogeneous(rotation: np.ndarray, translation: np.ndarray, scale=None) -> np.ndarray:
    """4x4 matrix ``[R diag(scale), p; 0 1]``."""
    T = np.eye(4)
    T[:3, :3] = rotation if scale is None else rotation @ np.diag(scale)
    T[:3, 3] = translation
    return T


def quat_xyzw(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w), the order three.js uses, of a rotation matrix."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    q.normalize()
    return np.array(q.coeffs(), dtype=float)


def continuous_quaternion(quat: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Flip ``quat`` to the hemisphere of ``previous`` so interpolation takes the short way."""
    if previous is not None and float(np.dot(quat, previous)) < 0.0:
        return -quat
    return quat


def decompose_transform(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split ``M = [R diag(s), p; 0 1]`` into translation, rotation and signed scale.

    This follows three.js's ``Matrix4.decompose`` (what meshcat applies to ``set_transform``):
    ``|s_i|`` are the column norms of the 3x3 block and, when its determinant is negative, the
    x scale is negated. Using the same convention as the viewer keeps the animated and the static
    poses of a node interchangeable property by property.

    A mirrored mesh (Talos's right-side links use ``scale="1 -1 1"``) gives a matrix of negative
    determinant: a quaternion taken from its 3x3 block (what a position + rotation animation
    does) is wrong; the rotation and the signed scale below are right and the scale must be
    animated as well.

    Args:
        matrix: Homogeneous transform with a scaled 3x3 block, shape (4, 4).

    Returns:
        ``(translation (3,) [m], quaternion (4,) as x y z w, scale (3,))``.
    """
    M = np.asarray(matrix, dtype=float)
    block = M[:3, :3]
    scale = np.linalg.norm(block, axis=0)
    if np.any(scale < 1e-12):
        raise InvalidInputError(f"transform has a zero scale: column norms {scale.tolist()}")
    if np.linalg.det(block) < 0:
        scale[0] = -scale[0]
    return M[:3, 3].copy(), quat_xyzw(block / scale), scale


def decompose_scaled_placement(placement: pin.SE3, mesh_scale: np.ndarray):
    """Translation, rotation and signed scale of a geometry placement times its mesh scale.

    Args:
        placement: World placement of the geometry (``oMg``).
        mesh_scale: Signed mesh scale from the URDF, shape (3,).

    Returns:
        ``(translation (3,) [m], quaternion (4,) as x y z w, scale (3,))``, see
        :func:`decompose_transform`.
    """
    return decompose_transform(homogeneous(placement.rotation, placement.translation, mesh_scale))



