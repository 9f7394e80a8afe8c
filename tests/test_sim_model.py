"""The MuJoCo model against Pinocchio, and the state map between them."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wholebody_cwc import InvalidInputError, Terrain
from wholebody_cwc.sim import GroundBox, build_sim_model, ground_boxes


@pytest.fixture(scope="module", params=["talos", "g1"])
def robot_and_model(request):
    robot = request.getfixturevalue(request.param)
    return robot, build_sim_model(robot)


def random_state(robot, rng):
    model = robot.model
    q = pin.randomConfiguration(model, np.maximum(model.lowerPositionLimit, -2.0),
                                np.minimum(model.upperPositionLimit, 2.0))
    return q, rng.normal(size=robot.nv)


def test_mass_com_and_mass_matrix_match_pinocchio(robot_and_model, rng):
    robot, sim = robot_and_model
    assert sim.model.body_subtreemass[0] == pytest.approx(robot.mass, rel=1e-12)
    data = pin.Data(robot.model)
    for _ in range(3):
        q, v = random_state(robot, rng)
        mj = sim.make_data(q, v)
        np.testing.assert_allclose(mj.subtree_com[0], pin.centerOfMass(robot.model, data, q),
                                   atol=1e-12)
        full = np.zeros((robot.nv, robot.nv))
        mujoco.mj_fullM(sim.model, mj, full)
        expected = pin.crba(robot.model, data, q)
        expected = np.triu(expected) + np.triu(expected, 1).T
        transform = sim.state_map.velocity_matrix(q)  # qvel = T v
        np.testing.assert_allclose(transform.T @ full @ transform, expected,
                                   atol=1e-10 * np.abs(expected).max())
        # the kinetic energy is the same in both velocity conventions
        mujoco.mj_energyPos(sim.model, mj)
        assert 0.5 * v @ expected @ v == pytest.approx(
            0.5 * mj.qvel @ full @ mj.qvel, rel=1e-10)


def test_joint_names_ranges_and_torque_limits_match_the_urdf(robot_and_model):
    robot, sim = robot_and_model
    model, pmodel = sim.model, robot.model
    names = list(pmodel.names)[2:]
    assert sorted(sim.state_map.joint_names) == sorted(names)
    for name in names:
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        index = pmodel.joints[pmodel.getJointId(name)].idx_q
        np.testing.assert_allclose(model.jnt_range[joint], [pmodel.lowerPositionLimit[index],
                                                            pmodel.upperPositionLimit[index]])
        actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        limit = pmodel.effortLimit[pmodel.joints[pmodel.getJointId(name)].idx_v]
        np.testing.assert_allclose(model.actuator_forcerange[actuator], [-limit, limit])
        assert model.dof_damping[model.jnt_dofadr[joint]] == 0.0  # URDF damping zeroed
        assert model.dof_frictionloss[model.jnt_dofadr[joint]] == 0.0
    assert model.nu == len(names)


def test_only_the_soles_touch_the_ground(robot_and_model):
    robot, sim = robot_and_model
    model = sim.model
    feet = {g for ids in sim.foot_geoms.values() for g in ids}
    colliding = {g for g in range(model.ngeom)
                 if model.geom_contype[g] or model.geom_conaffinity[g]}
    assert colliding == feet | set(sim.ground_geoms)
    expected = 4 if robot.name == "g1" else 1  # G1: its 4 URDF spheres; Talos: the sole box
    assert all(len(ids) == expected for ids in sim.foot_geoms.values())
    # at the nominal posture the soles rest on z = 0
    data = sim.make_data()
    for ids in sim.foot_geoms.values():
        bottoms = [data.geom_xpos[g][2] - model.geom_size[g][0 if len(ids) > 1 else 2]
                   for g in ids]
        np.testing.assert_allclose(bottoms, 0.0, atol=2e-3)


def test_state_map_round_trip_and_free_joint_conventions(robot_and_model, rng):
    robot, sim = robot_and_model
    q, v = random_state(robot, rng)
    qpos, qvel = sim.state_map.to_mujoco(q, v)
    np.testing.assert_allclose(qpos[3:7], [q[6], q[3], q[4], q[5]])  # w x y z
    rotation = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    np.testing.assert_allclose(qvel[:3], rotation @ v[:3])  # world-frame linear velocity
    np.testing.assert_allclose(qvel[3:6], v[3:6])  # body-frame angular velocity
    back_q, back_v = sim.state_map.to_pinocchio(qpos, qvel)
    np.testing.assert_allclose(back_q, q, atol=1e-12)
    np.testing.assert_allclose(back_v, v, atol=1e-12)
    # a hinge's rate lands on the MuJoCo dof of the same name
    name = sim.state_map.joint_names[3]
    joint = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert qvel[sim.model.jnt_dofadr[joint]] == v[6 + 3]


def test_terrain_boxes_carry_their_surfaces_friction(talos):
    terrain = Terrain.stairs(mu=0.7)
    boxes = ground_boxes(terrain)
    assert [b.mu for b in boxes] == [0.7] * len(terrain.boxes)
    sim = build_sim_model(talos, boxes, friction_scale=0.5)
    np.testing.assert_allclose(sim.model.geom_friction[list(sim.ground_geoms), 0], 0.35)
    with pytest.raises(InvalidInputError, match="mu"):
        GroundBox([0, 0, 0], np.eye(3), [1, 1, 1], 0.0)
    with pytest.raises(InvalidInputError, match="dt"):
        build_sim_model(talos, dt=0.01)
