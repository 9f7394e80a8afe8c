"""Visualization: the Meshcat viewer, its offline HTML page, and matplotlib figures.

Meshcat is imported only when a viewer is built.
"""

from .scene import SceneBox, SceneOverlay, terrain_scene_boxes
from .transforms import decompose_scaled_placement, decompose_transform
from .viewer import MotionViewer, load_visual_model

__all__ = [
    "MotionViewer",
    "SceneBox",
    "SceneOverlay",
    "decompose_scaled_placement",
    "decompose_transform",
    "load_visual_model",
    "terrain_scene_boxes",
]
