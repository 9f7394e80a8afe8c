"""Physics: execute a tracked walk in MuJoCo with a task-space inverse-dynamics controller.

The layer above :mod:`~wholebody_cwc.wholebody` (it runs the whole-body motion) and below the
visualization and the application:

* :mod:`.model`: the MuJoCo model from the robot's URDF and registry description
  (:func:`build_sim_model`, :class:`GroundBox`);
* :mod:`.state_map`: Pinocchio ↔ MuJoCo states (:class:`StateMap`);
* :mod:`.reference`: what the controller tracks (:class:`WalkReference`);
* :mod:`.controller`: the inverse-dynamics QP solved by ProxSuite (:class:`ControllerQP`);
* :mod:`.simulation`: the loop, the contact switches and the judgement (:func:`simulate`,
  :class:`SimulationResult`);
* :mod:`.replanning`: the CWC plan re-planned in the loop (``Replanning``;
  ``wholebody_cwc.walk.walk_replanner`` builds the re-planner of a built-in walk).
"""

from .controller import ControllerGains, ControllerQP, FootContact, QPData
from .model import GroundBox, SimModel, build_sim_model, ground_boxes
from .reference import WalkReference, torso_frame
from .simulation import Push, SimulationResult, SimulationSettings, simulate
from .state_map import StateMap

__all__ = [
    "ControllerGains", "ControllerQP", "FootContact", "GroundBox", "Push", "QPData",
    "SimModel", "SimulationResult", "SimulationSettings", "StateMap", "WalkReference",
    "build_sim_model", "ground_boxes", "simulate", "torso_frame",
]
