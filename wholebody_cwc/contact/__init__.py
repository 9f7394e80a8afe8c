"""Contacts: surfaces, their wrench cones (eqs. 5-8), the schedule, terrain and footsteps."""

from .footsteps import FootstepFileError, footsteps_for_terrain, load_footsteps, save_footsteps
from .schedule import ContactPhase, ContactSchedule, Footstep, GaitTiming
from .surface import ContactSurface
from .terrain import Terrain, TerrainBox, TerrainSurface
from .wrench_cone import ContactWrenchCone, WrenchConeCache, cone_generators, facets_from_generators

__all__ = [
    "ContactPhase",
    "ContactSchedule",
    "ContactSurface",
    "ContactWrenchCone",
    "Footstep",
    "FootstepFileError",
    "GaitTiming",
    "Terrain",
    "TerrainBox",
    "TerrainSurface",
    "WrenchConeCache",
    "cone_generators",
    "facets_from_generators",
    "footsteps_for_terrain",
    "load_footsteps",
    "save_footsteps",
]
