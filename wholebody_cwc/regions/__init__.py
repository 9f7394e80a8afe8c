"""CoM admissible regions per phase (eqs. 14 and 19): boxes, ellipsoids, kinematic regions."""

from .cache import load_foot_regions, regenerate_regions
from .derived import derived_regions
from .ellipsoid import ComEllipsoid
from .exploration import generate_foot_regions
from .foot_region import FootCoMRegion
from .paper_box import paper_box_regions
from .polytope import ComPolytope
from .soundness import PhaseSoundness, soundness_check

__all__ = [
    "ComEllipsoid",
    "ComPolytope",
    "FootCoMRegion",
    "PhaseSoundness",
    "derived_regions",
    "generate_foot_regions",
    "load_foot_regions",
    "paper_box_regions",
    "regenerate_regions",
    "soundness_check",
]
