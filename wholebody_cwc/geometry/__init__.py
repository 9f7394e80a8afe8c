"""Geometry shared by every stage: spatial algebra (eq. 4's wrench transform) and polytopes."""

from .polytope import halfspaces_from_vertices, prune_vertices, vertices_from_halfspaces
from .spatial import GRAVITY, rotation_about_axis, rpy_to_rotation, skew, wrench_transform

__all__ = [
    "GRAVITY",
    "halfspaces_from_vertices",
    "prune_vertices",
    "rotation_about_axis",
    "rpy_to_rotation",
    "skew",
    "vertices_from_halfspaces",
    "wrench_transform",
]
