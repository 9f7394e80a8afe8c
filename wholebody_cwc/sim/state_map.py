"""Pinocchio ↔ MuJoCo state conversion, joint by joint name.

The two conventions of a free-floating base differ:

============  ===========================================  ==================================
              Pinocchio (``JointModelFreeFlyer``)          MuJoCo (free joint)
============  ===========================================  ==================================
position      ``q[0:3]`` root origin, world [m]            ``qpos[0:3]``, the same
orientation   ``q[3:7]`` quaternion ``x y z w``            ``qpos[3:7]`` quaternion ``w x y z``
linear vel.   ``v[0:3]`` root origin, **root frame**       ``qvel[0:3]``, **world frame**
angular vel.  ``v[3:6]`` root frame                        ``qvel[3:6]`` root frame
============  ===========================================  ==================================

The hinge joints are matched by name (both take the URDF's joint names); their order may
differ. Units: [m], [rad], [m/s], [rad/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidInputError
from .engine import load_mujoco


def _rotation_xyzw(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion ``x y z w``."""
    x, y, z, w = quaternion
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@dataclass(frozen=True)
class StateMap:
    """Index maps between a Pinocchio model and a MuJoCo model of the same robot.

    Attributes:
        nq: Pinocchio configuration size (= MuJoCo ``nq``).
        nv: Velocity size (= MuJoCo ``nv``).
        qpos_index: MuJoCo ``qpos`` index of every Pinocchio ``q[7:]`` entry (nq - 7,).
        qvel_index: MuJoCo ``qvel`` index of every Pinocchio ``v[6:]`` entry (nv - 6,).
        joint_names: The hinge joints, in Pinocchio order.
    """

    nq: int
    nv: int
    qpos_index: np.ndarray
    qvel_index: np.ndarray
    joint_names: tuple

    @classmethod
    def from_models(cls, pinocchio_model, mujoco_model) -> StateMap:
        """Match the joints of the two models by name.

        Raises:
            InvalidInputError: sizes differ, the MuJoCo model's first joint is not a free joint,
                or a Pinocchio joint is missing from MuJoCo (the message names it).
        """
        mujoco = load_mujoco()

        pm, mm = pinocchio_model, mujoco_model
        if (pm.nq, pm.nv) != (mm.nq, mm.nv):
            raise InvalidInputError(
                f"Pinocchio nq/nv = {pm.nq}/{pm.nv} but MuJoCo {mm.nq}/{mm.nv}; the models "
                "are not of the same robot (or the MuJoCo one lacks its free joint)."
            )
        if mm.njnt == 0 or mm.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or mm.jnt_qposadr[0]:
            raise InvalidInputError("the MuJoCo model's first joint must be the root free joint.")
        names = tuple(pm.names[2:])
        qpos, qvel = [], []
        for name in names:
            joint = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, name)
            if joint < 0:
                raise InvalidInputError(f"joint {name!r} of the Pinocchio model is not in MuJoCo.")
            if pm.joints[pm.getJointId(name)].nq != 1:
                raise InvalidInputError(f"joint {name!r} is not a 1-DoF joint.")
            qpos.append(int(mm.jnt_qposadr[joint]))
            qvel.append(int(mm.jnt_dofadr[joint]))
        return cls(pm.nq, pm.nv, np.array(qpos), np.array(qvel), names)

    def to_mujoco(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos, qvel)`` of the Pinocchio state (q, v)."""
        q, v = np.asarray(q, float), np.asarray(v, float)
        if q.shape != (self.nq,) or v.shape != (self.nv,):
            raise InvalidInputError(
                f"q, v have shapes {q.shape}, {v.shape}; expected ({self.nq},), ({self.nv},)."
            )
        qpos, qvel = np.empty(self.nq), np.empty(self.nv)
        qpos[:3] = q[:3]
        qpos[3] = q[6]
        qpos[4:7] = q[3:6]
        qpos[self.qpos_index] = q[7:]
        qvel[:3] = _rotation_xyzw(q[3:7]) @ v[:3]
        qvel[3:6] = v[3:6]
        qvel[self.qvel_index] = v[6:]
        return qpos, qvel

    def to_pinocchio(self, qpos, qvel) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` of the MuJoCo state (qpos, qvel); the quaternion is normalized.

        (Scalar arithmetic on the root's 7 + 6 numbers: called at every control step.)
        """
        qpos, qvel = np.asarray(qpos, float), np.asarray(qvel, float)
        q, v = np.empty(self.nq), np.empty(self.nv)
        q[:3] = qpos[:3]
        w, x, y, z = qpos[3:7].tolist()
        scale = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        w, x, y, z = w * scale, x * scale, y * scale, z * scale
        q[3:7] = (x, y, z, w)
        q[7:] = qpos[self.qpos_index]
        # v_lin = Rᵀ qvel_lin, R the rotation of (x, y, z, w) (_rotation_xyzw)
        a, b, c = qvel[:3].tolist()
        v[:3] = (
            (1 - 2 * (y * y + z * z)) * a + 2 * (x * y + z * w) * b + 2 * (x * z - y * w) * c,
            2 * (x * y - z * w) * a + (1 - 2 * (x * x + z * z)) * b + 2 * (y * z + x * w) * c,
            2 * (x * z + y * w) * a + 2 * (y * z - x * w) * b + (1 - 2 * (x * x + y * y)) * c,
        )
        v[3:6] = qvel[3:6]
        v[6:] = qvel[self.qvel_index]
        return q, v

    def velocity_matrix(self, q) -> np.ndarray:
        """T (nv, nv) with ``qvel = T v`` at configuration q (so ``M_pin = T^T M_mujoco T``)."""
        q = np.asarray(q, float)
        matrix = np.zeros((self.nv, self.nv))
        matrix[:3, :3] = _rotation_xyzw(q[3:7])
        matrix[3:6, 3:6] = np.eye(3)
        matrix[self.qvel_index, np.arange(6, self.nv)] = 1.0
        return matrix

    def joint_vector_to_mujoco(self, values) -> np.ndarray:
        """A Pinocchio joint-space vector (nv - 6,) in MuJoCo dof order (nv - 6,)."""
        out = np.empty(self.nv - 6)
        out[self.qvel_index - 6] = values
        return out
