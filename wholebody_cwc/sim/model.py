"""A MuJoCo model of a humanoid built from its own URDF and registry description.

:func:`build_sim_model` reads the robot's URDF (the file Pinocchio loads), strips its visual and
collision elements (no mesh is loaded), compiles it with MuJoCo's URDF importer
(``<compiler discardvisual="true" fusestatic="true" balanceinertia="true"/>``) and edits the
result with :class:`mujoco.MjSpec`:

* a free joint on the root body (the URDF importer fixes the base);
* one torque motor per actuated joint, ``forcerange`` = the URDF effort limit (the limits
  Pinocchio reads, ``model.effortLimit``); URDF velocity limits are not enforced (neither by
  MuJoCo nor by the controller);
* the URDF's joint ``damping`` and ``friction`` are **zeroed** (Talos sets 1 N m s/rad and 1 N m
  on every joint; Pinocchio's dynamics, hence the controller's model, has neither), joint
  ranges are kept (MuJoCo enforces them, like the real robot's stops);
* sole contact geometry only, self-collision off (Talos's collision meshes overlap by up to
  93 mm at every posture): the URDF's collision spheres of the sole's link when it has some
  (G1: 4 spheres of 5 mm per foot), otherwise a box on the registry's sole rectangle (Talos:
  0.2112 x 0.1241 m, 1 cm thick, its bottom face on the sole plane);
* the ground: one box geom per :class:`GroundBox` (the terrain's boxes, the very boxes
  :func:`~wholebody_cwc.viz.scene.terrain_scene_boxes` draws) with the friction coefficient μ of
  the surface it carries, or a plane at z = 0 when there is none. The terrain's geoms have the
  higher contact priority, so a foot contact takes the ground's μ;
* ``implicitfast`` integration, time step ``dt`` [s], pyramidal cones, condim 3, foot
  ``solref = (0.005, 1)`` (the settings the feasibility probe found to work,
  ``docs/physics.md``).

Mass, CoM and joint-space mass matrix equal Pinocchio's (tested at random configurations);
:class:`~wholebody_cwc.sim.state_map.StateMap` converts the states.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InvalidInputError, RobotFileError
from .engine import load_mujoco
from .state_map import StateMap

#: Contact settings of the feet: MuJoCo ``solref`` (time constant [s], damping ratio).
FOOT_SOLREF = (0.005, 1.0)
#: Thickness of a box sole [m] (its bottom face is the sole plane).
SOLE_BOX_THICKNESS = 0.01
#: Default simulation time step [s] (5 ms fell in the probe; 1 ms works).
DEFAULT_DT = 1e-3
#: Torsional and rolling friction of the terrain geoms (MuJoCo's 2nd and 3rd friction values).
TERRAIN_SPIN_ROLL = (0.005, 0.0001)


@dataclass(frozen=True)
class ContactOptions:
    """MuJoCo's contact model of the feet.

    Attributes:
        cone: ``"pyramidal"`` or ``"elliptic"`` friction cones.
        impratio: Ratio of the frictional to the normal constraint impedance (> 1 makes
            friction stiffer: less creep of a loaded foot; MuJoCo advises elliptic cones then).
        noslip_iterations: MuJoCo's no-slip post-processing iterations (0: off).
        solref: Contact ``solref``: time constant [s], damping ratio.
    """

    cone: str = "elliptic"
    impratio: float = 10.0
    noslip_iterations: int = 0
    solref: tuple = FOOT_SOLREF

    def __post_init__(self) -> None:
        """Validate."""
        if self.cone not in ("pyramidal", "elliptic"):
            raise InvalidInputError(
                f"ContactOptions.cone = {self.cone!r}; expected 'pyramidal' or 'elliptic'.")
        if not (np.isfinite(self.impratio) and self.impratio >= 1):
            raise InvalidInputError(f"ContactOptions.impratio = {self.impratio!r}; expected >= 1.")


@dataclass(frozen=True, eq=False)
class GroundBox:
    """A solid box of the terrain that the robot can touch.

    Attributes:
        center: Box centre in world [m] (3,).
        rotation: Box-to-world rotation (3, 3).
        size: Full edge lengths [m] (3,).
        mu: Coulomb friction coefficient of its faces (> 0).
        name: Label (the terrain surface it carries, if any).
    """

    center: np.ndarray
    rotation: np.ndarray
    size: np.ndarray
    mu: float
    name: str = "box"

    def __post_init__(self) -> None:
        """Validate (finite shapes, positive sizes, a rotation, 0 < μ <= 2)."""
        values = {}
        for key, shape in (("center", (3,)), ("rotation", (3, 3)), ("size", (3,))):
            array = np.array(getattr(self, key), dtype=float)
            if array.shape != shape or not np.all(np.isfinite(array)):
                raise InvalidInputError(
                    f"GroundBox.{key} has shape {array.shape}; expected {shape} finite values."
                )
            array.setflags(write=False)
            values[key] = array
        if np.any(values["size"] <= 0):
            raise InvalidInputError(
                f"GroundBox.size = {values['size'].tolist()} m; expected three lengths > 0."
            )
        r = values["rotation"]
        if not np.allclose(r.T @ r, np.eye(3), atol=1e-6) or np.linalg.det(r) <= 0:
            raise InvalidInputError(f"GroundBox.rotation = {r.tolist()} is not a rotation.")
        if not (np.isfinite(self.mu) and 0 < self.mu <= 2):
            raise InvalidInputError(f"GroundBox.mu = {self.mu!r}; expected 0 < mu <= 2.")
        for key, value in values.items():
            object.__setattr__(self, key, value)
        object.__setattr__(self, "mu", float(self.mu))

    def to_dict(self) -> dict:
        """JSON-ready form (``terrain.json`` of a walk's folder)."""
        return {"name": self.name, "center": self.center.tolist(),
                "rotation": self.rotation.tolist(), "size": self.size.tolist(), "mu": self.mu}

    @classmethod
    def from_dict(cls, data: dict) -> GroundBox:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(data["center"], data["rotation"], data["size"], data["mu"],
                       str(data.get("name", "box")))
        except (KeyError, TypeError) as error:
            raise InvalidInputError(
                f"a ground box lacks {error}; expected center, rotation, size and mu."
            ) from error


def ground_boxes(terrain, default_mu: float = 1.0) -> list[GroundBox]:
    """The boxes of a :class:`~wholebody_cwc.Terrain` with the μ of the surface each carries.

    Args:
        terrain: The terrain (its ``boxes`` and ``surfaces``).
        default_mu: μ of a box that carries no surface (a pedestal).
    """
    boxes = []
    for index, box in enumerate(terrain.boxes):
        mu = terrain.surface(box.surface).mu if box.surface is not None else default_mu
        boxes.append(GroundBox(box.center, box.rotation, box.size, mu,
                               box.surface or f"box_{index}"))
    return boxes


@dataclass
class SimModel:
    """A compiled MuJoCo model of a humanoid with its Pinocchio state map.

    Attributes:
        humanoid: The :class:`~wholebody_cwc.Humanoid` it was built from.
        model: The compiled ``mujoco.MjModel``.
        state_map: Pinocchio ↔ MuJoCo state conversion.
        foot_geoms: Per foot, the MuJoCo geom ids that may touch the ground.
        ground_geoms: Geom ids of the terrain.
        actuator_joints: Pinocchio velocity index of the joint each actuator drives (nu,).
        effort_limit: Torque limit of each actuator [N m] (nu,).
        xml: The model as MJCF text (``MjSpec.to_xml``), for inspection.
    """

    humanoid: object
    model: object
    state_map: StateMap
    foot_geoms: dict
    ground_geoms: tuple
    actuator_joints: np.ndarray
    effort_limit: np.ndarray
    root_body: int
    xml: str = field(default="", repr=False)

    @property
    def dt(self) -> float:
        """Simulation time step [s]."""
        return float(self.model.opt.timestep)

    def make_data(self, q=None, v=None):
        """A ``mujoco.MjData`` at Pinocchio state (q, v) (default: nominal, at rest)."""
        mujoco = load_mujoco()

        data = mujoco.MjData(self.model)
        q = self.humanoid.q_nominal if q is None else q
        v = np.zeros(self.humanoid.nv) if v is None else v
        data.qpos[:], data.qvel[:] = self.state_map.to_mujoco(q, v)
        mujoco.mj_forward(self.model, data)
        return data


def _stripped_urdf(path) -> ET.Element:
    """The URDF's XML without visual and collision elements, plus MuJoCo's compiler tag."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as error:
        raise RobotFileError(f"cannot read URDF {path}: {error}") from error
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", discardvisual="true", fusestatic="true",
                  balanceinertia="true", strippath="false")
    return root


def _collision_spheres(path, link: str) -> list[tuple[np.ndarray, float]]:
    """``(position in the link frame [m], radius [m])`` of the link's URDF collision spheres."""
    root = ET.parse(path).getroot()
    spheres = []
    for element in root.findall("link"):
        if element.get("name") != link:
            continue
        for collision in element.findall("collision"):
            sphere = collision.find("geometry/sphere")
            if sphere is None:
                continue
            origin = collision.find("origin")
            xyz = [0.0, 0.0, 0.0] if origin is None else [
                float(x) for x in origin.get("xyz", "0 0 0").split()]
            spheres.append((np.array(xyz), float(sphere.get("radius"))))
    return spheres


def _quat_wxyz(rotation: np.ndarray) -> list[float]:
    import pinocchio as pin

    x, y, z, w = pin.Quaternion(np.asarray(rotation, float)).coeffs()
    return [float(w), float(x), float(y), float(z)]


def build_sim_model(humanoid, boxes=None, dt: float = DEFAULT_DT,
                    friction_scale: float = 1.0, contact: ContactOptions | None = None
                    ) -> SimModel:
    """Build the MuJoCo model of ``humanoid`` on ``boxes`` (see the module docstring).

    Args:
        humanoid: A :class:`~wholebody_cwc.Humanoid` (registry robot or ``from_urdf``).
        boxes: :class:`GroundBox` list (the terrain); None or empty: a plane at z = 0 with
            μ = 1.
        dt: Time step [s] (> 0, at most 5 ms).
        friction_scale: Factor on every ground μ (< 1 simulates a floor more slippery than the
            plan assumed).
        contact: MuJoCo's contact options (:class:`ContactOptions`).

    Returns:
        The :class:`SimModel`.

    Raises:
        InvalidInputError: a bad ``dt`` or ``friction_scale``.
        RobotFileError: MuJoCo cannot compile the URDF.
    """
    mujoco = load_mujoco()
    import pinocchio as pin

    if not (np.isfinite(dt) and 0 < dt <= 5e-3):
        raise InvalidInputError(f"dt = {dt!r} s; expected 0 < dt <= 0.005 s (1 ms works).")
    if not (np.isfinite(friction_scale) and friction_scale > 0):
        raise InvalidInputError(f"friction_scale = {friction_scale!r}; expected a factor > 0.")
    urdf = humanoid.description.urdf_path
    text = ET.tostring(_stripped_urdf(urdf), encoding="unicode")
    try:
        spec = mujoco.MjSpec.from_string(text)
    except Exception as error:  # mujoco raises ValueError on a bad model
        raise RobotFileError(f"MuJoCo cannot read URDF {urdf}: {error}") from error
    contact = contact or ContactOptions()
    spec.option.timestep = float(dt)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = (mujoco.mjtCone.mjCONE_ELLIPTIC if contact.cone == "elliptic"
                        else mujoco.mjtCone.mjCONE_PYRAMIDAL)
    spec.option.impratio = float(contact.impratio)
    spec.option.noslip_iterations = int(contact.noslip_iterations)

    root = spec.worldbody.first_body()
    root.add_freejoint(name="root_free")
    pmodel = humanoid.model
    effort = {}
    for name in list(pmodel.names)[2:]:
        joint_id = pmodel.getJointId(name)
        effort[name] = float(pmodel.effortLimit[pmodel.joints[joint_id].idx_v])
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_FREE:
            continue
        joint.damping = np.zeros_like(np.atleast_1d(joint.damping))
        joint.frictionloss = 0.0
        joint.armature = 0.0
        limit = effort.get(joint.name)
        if limit is None:
            raise RobotFileError(f"MuJoCo joint {joint.name!r} is not in the Pinocchio model.")
        actuator = spec.add_actuator(name=joint.name, target=joint.name)
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.gainprm[0] = 1.0
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-limit, limit]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE

    # ---- sole geometry on the body of the sole frame's parent joint
    foot_names = {}
    for foot in ("left", "right"):
        frame = pmodel.frames[humanoid.frame_id(humanoid.sole_frame(foot))]
        joint_name = pmodel.names[frame.parentJoint]
        body_name = None
        for joint in spec.joints:
            if joint.name == joint_name:
                body_name = joint.parent.name
        if body_name is None:
            raise RobotFileError(f"the {foot} sole's joint {joint_name!r} is not in MuJoCo.")
        body = spec.body(body_name)
        joint_to_sole = frame.placement  # joint (= its child link) frame <- sole frame
        spheres = _collision_spheres(urdf, body_name)
        names = []
        if spheres:
            for k, (position, radius) in enumerate(spheres):
                geom = body.add_geom(name=f"{foot}_foot_{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                                     size=[radius, 0, 0], pos=position.tolist())
                names.append(geom.name)
        else:
            d = humanoid.description
            center = joint_to_sole.act(np.array([*d.sole_center, 0.5 * SOLE_BOX_THICKNESS]))
            geom = body.add_geom(
                name=f"{foot}_foot_0", type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.5 * d.sole_length, 0.5 * d.sole_width, 0.5 * SOLE_BOX_THICKNESS],
                pos=center.tolist(), quat=_quat_wxyz(joint_to_sole.rotation))
            names.append(geom.name)
        foot_names[foot] = names
    feet = {name for names in foot_names.values() for name in names}
    for geom in spec.geoms:
        if geom.name in feet:
            geom.contype, geom.conaffinity = 1, 0
            geom.condim = 3
            geom.solref = list(contact.solref)
            geom.friction = [0.0, 0.0, 0.0]
        else:
            geom.contype, geom.conaffinity = 0, 0

    # ---- terrain
    ground_names = []
    if not boxes:
        geom = spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                       size=[0, 0, 1])
        geom.friction = [1.0 * friction_scale, *TERRAIN_SPIN_ROLL]
        ground_names.append(geom.name)
    for index, box in enumerate(boxes or ()):
        geom = spec.worldbody.add_geom(
            name=f"terrain_{index}", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=(0.5 * box.size).tolist(), pos=box.center.tolist(),
            quat=_quat_wxyz(box.rotation))
        geom.friction = [box.mu * friction_scale, *TERRAIN_SPIN_ROLL]
        ground_names.append(geom.name)
    for name in ground_names:
        geom = spec.geom(name)
        geom.contype, geom.conaffinity = 0, 1
        geom.condim = 3
        geom.priority = 1
        geom.solref = list(contact.solref)

    try:
        model = spec.compile()
    except Exception as error:
        raise RobotFileError(f"MuJoCo cannot compile the model of {humanoid.name!r}: {error}"
                             ) from error
    state_map = StateMap.from_models(pmodel, model)
    actuator_joints = np.array([
        pmodel.joints[pmodel.getJointId(
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[i, 0])
        )].idx_v for i in range(model.nu)])
    geom_id = {foot: tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
                           for name in names) for foot, names in foot_names.items()}
    ground = tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ground_names)
    _ = pin  # the quaternion helper imports pinocchio
    return SimModel(
        humanoid=humanoid, model=model, state_map=state_map, foot_geoms=geom_id,
        ground_geoms=ground, actuator_joints=actuator_joints,
        effort_limit=np.abs(model.actuator_forcerange[:, 1]).copy(),
        root_body=int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root.name)),
        xml=spec.to_xml(),
    )
