"""The MuJoCo module, imported headless (no rendering back-end, no child process).

``import mujoco`` loads its GLFW rendering context unless ``MUJOCO_GL`` says otherwise, and
pyGLFW then runs a child Python process to query the GLFW library's version. The simulation
never renders (the HTML viewer shows the simulated q), so the package imports MuJoCo with
``MUJOCO_GL=disable`` (unless the user set the variable): no GL library is loaded and the walk
spawns no process (``tests/test_reliability.py`` watches for that).
"""

from __future__ import annotations

import os


def load_mujoco():
    """``import mujoco`` with ``MUJOCO_GL=disable`` unless already set; returns the module."""
    os.environ.setdefault("MUJOCO_GL", "disable")
    import mujoco

    return mujoco
