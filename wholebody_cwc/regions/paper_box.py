"""The paper's CoM box (Sec. IV-A), per phase (eq. 14).

0.3 x 0.3 x 0.1 m centred 0.8 m above the middle of the feet, scaled to the robot's nominal CoM
height. Lengths [m], volumes [m^3].
"""

from __future__ import annotations

import numpy as np

from ..contact.schedule import ContactSchedule
from ..exceptions import InvalidInputError
from .polytope import ComPolytope


def paper_box_volume(nominal_com_height: float | None = None) -> float:
    """Volume of the paper's box (Sec. IV-A) [m^3], scaled like :func:`paper_box_regions`."""
    scale = 1.0 if nominal_com_height is None else nominal_com_height / PAPER_BOX_HEIGHT
    return float(np.prod(PAPER_BOX_SIZE * scale))


#: The paper's box (Sec. IV-A): 0.3 x 0.3 x 0.1 m, centred 0.8 m above the middle of the feet.
PAPER_BOX_SIZE = np.array([0.3, 0.3, 0.1])
PAPER_BOX_HEIGHT = 0.8



def paper_box_regions(
    schedule: ContactSchedule,
    nominal_com_height: float | None = None,
    size=None,
    height: float | None = None,
) -> list[ComPolytope]:
    """The paper's CoM box per phase (Sec. IV-A), scaled to the robot.

    The paper (Atlas) centres a 0.3 x 0.3 x 0.1 m box 0.8 m above the middle of the stance soles.
    For another robot we scale the whole box by ``s = nominal_com_height / 0.8``: it is centred at
    the robot's nominal CoM height above the middle of the stance soles (the mean of their
    centres) and measures ``s * (0.3, 0.3, 0.1)`` m (Talos, h = 0.877 m: 0.329 x 0.329 x 0.110 m).

    Args:
        schedule: The contact schedule.
        nominal_com_height: Robot CoM height above its soles in the nominal posture [m]; None keeps
            the paper's numbers unscaled.
        size: Override the full box size (3,) [m].
        height: Override the centre height above the soles [m].

    Returns:
        One :class:`ComPolytope` per phase.
    """
    scale = 1.0 if nominal_com_height is None else nominal_com_height / PAPER_BOX_HEIGHT
    if not np.isfinite(scale) or scale <= 0:
        raise InvalidInputError(f"nominal_com_height = {nominal_com_height} m; expected > 0.")
    size = PAPER_BOX_SIZE * scale if size is None else np.asarray(size, float)
    height = PAPER_BOX_HEIGHT * scale if height is None else float(height)
    return [
        ComPolytope.box(phase.support_center + [0.0, 0.0, height], size)
        for phase in schedule.phases
    ]



