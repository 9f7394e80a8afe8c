"""MuJoCo's friction against Coulomb's closed form: a block sliding to rest on the floor.

A box given a horizontal speed ``v0`` on a floor of friction ``μ`` decelerates at ``μ g`` and
stops after ``v0² / (2 μ g)`` [m]. :func:`sliding_block` simulates it with the same contact
options as the walks (:class:`~.model.ContactOptions`) and returns both distances: a check of
the simulator's friction model, and the tiny real simulation the sweep's tests run on Dask
(docs/physics_experiments.md).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInputError
from .engine import load_mujoco
from .model import DEFAULT_DT, ContactOptions

GRAVITY = 9.81


def sliding_block(mu: float, speed: float, duration: float = 2.0, dt: float = DEFAULT_DT,
                  mass: float = 10.0) -> dict:
    """Slide a 0.2 m box of ``mass`` [kg] at ``speed`` [m/s] on a floor of friction ``mu``.

    Args:
        mu: Coulomb friction coefficient of floor and box (> 0).
        speed: Initial horizontal speed along x [m/s] (>= 0).
        duration: Simulated time [s] (the block must come to rest within it).
        dt: Time step [s].
        mass: Box mass [kg].

    Returns:
        ``{mu, speed_mps, slide_m, closed_form_m, stop_time_s, closed_form_stop_s}``: the
        simulated distance and time to rest, and Coulomb's ``v0²/(2 μ g)``, ``v0 / (μ g)``.

    Raises:
        InvalidInputError: ``mu <= 0``, ``speed < 0`` or a non-positive duration or time step.
    """
    for name, value, low in (("mu", mu, 0.0), ("duration", duration, 0.0), ("dt", dt, 0.0),
                             ("mass", mass, 0.0)):
        if not (np.isfinite(value) and value > low):
            raise InvalidInputError(f"sliding_block: {name} = {value!r}; expected a number > 0.")
    if not (np.isfinite(speed) and speed >= 0):
        raise InvalidInputError(f"sliding_block: speed = {speed!r} m/s; expected >= 0.")
    mujoco = load_mujoco()
    options = ContactOptions()
    half = 0.1
    inertia = mass * (2 * half) ** 2 / 6
    xml = f"""
    <mujoco>
      <option timestep="{dt}" cone="{options.cone}" impratio="{options.impratio}"/>
      <worldbody>
        <geom name="floor" type="plane" size="0 0 1" friction="{mu} 0 0"
              condim="3" solref="{options.solref[0]} {options.solref[1]}"/>
        <body name="block" pos="0 0 {half}">
          <freejoint/>
          <inertial pos="0 0 0" mass="{mass}" diaginertia="{inertia} {inertia} {inertia}"/>
          <geom type="box" size="{half} {half} {half}" friction="{mu} 0 0" condim="3"
                solref="{options.solref[0]} {options.solref[1]}"/>
        </body>
      </worldbody>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for _ in range(int(round(0.2 / dt))):  # settle on the floor
        mujoco.mj_step(model, data)
    x0 = float(data.qpos[0])
    data.qvel[:] = 0.0
    data.qvel[0] = speed
    stop_time = None
    for step in range(int(round(duration / dt))):
        mujoco.mj_step(model, data)
        if stop_time is None and data.qvel[0] <= 1e-3:
            stop_time = (step + 1) * dt
    g_mu = mu * GRAVITY
    return {
        "mu": float(mu),
        "speed_mps": float(speed),
        "slide_m": float(data.qpos[0] - x0),
        "closed_form_m": float(speed**2 / (2 * g_mu)),
        "stop_time_s": stop_time,
        "closed_form_stop_s": float(speed / g_mu),
    }
