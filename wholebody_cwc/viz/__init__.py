"""Visualization: the Meshcat viewer, its offline HTML page, and matplotlib figures.

Meshcat is imported only when a viewer is built.
"""

from .recorder import SceneRecorder, offline_visualizer, start_local_server
from .scene import SceneBox, SceneOverlay, terrain_scene_boxes
from .transforms import decompose_scaled_placement, decompose_transform
from .viewer import MotionViewer, load_visual_model

__all__ = [
    "MotionViewer",
    "SceneBox",
    "SceneOverlay",
    "SceneRecorder",
    "decompose_scaled_placement",
    "decompose_transform",
    "load_visual_model",
    "offline_visualizer",
    "start_local_server",
    "terrain_scene_boxes",
]
