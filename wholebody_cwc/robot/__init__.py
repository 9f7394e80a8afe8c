"""The robot: description registry (``robots/*.toml``) and the Pinocchio humanoid (mass, soles)."""

from .description import RobotDescription, load_robot_description, robot_names
from .humanoid import Humanoid, sole_rectangle_from_collision

__all__ = [
    "Humanoid",
    "RobotDescription",
    "load_robot_description",
    "robot_names",
    "sole_rectangle_from_collision",
]
