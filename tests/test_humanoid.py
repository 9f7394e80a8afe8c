"""Humanoid models read from their URDF, checked against Pinocchio."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from wholebody_cwc import (
    FrameNotFoundError,
    Humanoid,
    InvalidInputError,
    RobotFileError,
    RobotNotFoundError,
    load_robot_description,
    robot_names,
    sole_rectangle_from_collision,
)
from wholebody_cwc.robot.description import parse_robot_file


@pytest.mark.parametrize("name", robot_names())
def test_every_registry_entry_loads(name):
    description = load_robot_description(name)
    assert description.urdf_path.is_file()
    assert description.srdf_path is None or description.srdf_path.is_file()
    robot = Humanoid.from_name(name)
    assert robot.nq == robot.nv + 1
    for foot in ("left", "right"):
        robot.frame_id(robot.sole_frame(foot))


def test_registry_lists_talos_and_g1():
    assert {"talos", "g1"} <= set(robot_names())


def test_talos_facts(talos):
    assert talos.mass == pytest.approx(90.27, abs=0.01)
    assert (talos.nq, talos.nv) == (39, 38)
    assert talos.nominal_com_height == pytest.approx(0.877, abs=0.005)


def test_g1_facts(g1):
    assert g1.mass == pytest.approx(33.34, abs=0.01)
    assert (g1.nq, g1.nv) == (36, 35)
    knee = g1.model.joints[g1.model.getJointId("left_knee_joint")].idx_q
    assert g1.q_nominal[knee] == pytest.approx(0.6)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_mass_com_agree_with_pinocchio(name, rng):
    robot = Humanoid.from_name(name)
    data = robot.model.createData()
    assert robot.mass == pytest.approx(pin.computeTotalMass(robot.model))
    for _ in range(3):
        q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
        np.testing.assert_allclose(robot.com(q), pin.centerOfMass(robot.model, data, q), atol=1e-12)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_soles_flat_on_the_ground_at_nominal(name):
    robot = Humanoid.from_name(name)
    for foot in ("left", "right"):
        corners = robot.sole_corners(robot.q_nominal, foot)
        np.testing.assert_allclose(corners[:, 2], 0.0, atol=5e-4)  # 0.5 mm
        pose = robot.sole_pose(robot.q_nominal, foot)
        assert pose.rotation[2, 2] > np.cos(np.radians(0.5))
    left = robot.sole_pose(robot.q_nominal, "left").translation
    right = robot.sole_pose(robot.q_nominal, "right").translation
    assert left[1] > 0.05 and right[1] < -0.05


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_centroidal_momentum_agrees_with_pinocchio_and_finite_differences(name, rng):
    robot = Humanoid.from_name(name)
    q = robot.q_nominal
    v = rng.normal(scale=0.3, size=robot.nv)
    data = robot.model.createData()
    h = robot.centroidal_momentum(q, v)
    np.testing.assert_allclose(
        h, pin.computeCentroidalMomentum(robot.model, data, q, v).vector, atol=1e-12
    )
    # linear momentum = m * dCoM/dt, by central finite differences
    dt = 1e-6
    com_plus = robot.com(pin.integrate(robot.model, q, v * dt))
    com_minus = robot.com(pin.integrate(robot.model, q, -v * dt))
    np.testing.assert_allclose(
        h[:3], robot.mass * (com_plus - com_minus) / (2 * dt), rtol=1e-5, atol=1e-6
    )
    k_o = robot.angular_momentum_about_origin(q, v)
    np.testing.assert_allclose(k_o, h[3:] + np.cross(robot.com(q), h[:3]), atol=1e-12)


def test_sole_rectangles_match_collision_geometry(talos, g1):
    d = talos.description
    length, width, center, plane = sole_rectangle_from_collision(talos, "left")
    assert (length, width) == pytest.approx((d.sole_length, d.sole_width), abs=1e-3)
    np.testing.assert_allclose(center, d.sole_center, atol=1e-3)
    assert abs(plane) < 1e-3  # the sole frame is on the contact plane
    length, width, center, plane = sole_rectangle_from_collision(g1, "right")
    assert length == pytest.approx(g1.description.sole_length, abs=1e-3)
    assert g1.description.sole_width <= width + 1e-9  # inner rectangle of the contact spheres
    assert abs(plane) < 1e-9


def test_from_urdf_constructor(talos):
    d = talos.description
    robot = Humanoid.from_urdf(
        d.urdf_path,
        "left_sole_link",
        "right_sole_link",
        d.sole_length,
        d.sole_width,
        sole_center=d.sole_center,
        package_dirs=d.package_dirs,
        srdf_path=d.srdf_path,
        reference_posture="half_sitting",
    )
    assert robot.mass == pytest.approx(talos.mass)
    np.testing.assert_allclose(robot.q_nominal, talos.q_nominal)


def test_unknown_robot_lists_known():
    with pytest.raises(RobotNotFoundError, match="talos") as info:
        Humanoid.from_name("atlas")
    assert "atlas" in str(info.value) and "g1" in str(info.value)


def test_unknown_frame_lists_frames(talos):
    with pytest.raises(FrameNotFoundError, match="left_sole_link"):
        talos.frame_id("left_foot_typo")
    d = talos.description
    with pytest.raises(FrameNotFoundError, match="nope"):
        Humanoid.from_urdf(
            d.urdf_path,
            "nope",
            "right_sole_link",
            0.2,
            0.1,
            srdf_path=d.srdf_path,
            reference_posture="half_sitting",
        )


def test_bad_configuration_raises(talos):
    with pytest.raises(InvalidInputError, match=r"\(39,\)"):
        talos.com(np.zeros(5))
    q = talos.q_nominal.copy()
    q[10] = np.nan
    with pytest.raises(InvalidInputError):
        talos.com(q)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name = 'x'\nurdf = 3\n", "urdf"),
        ("name = 'x'\nurdf = 'robots/talos_data/robots/missing.urdf'\n", "does not exist"),
        ("this is not toml ===", "TOML"),
        (
            "name = 'x'\nurdf = 'robots/talos_data/robots/talos_reduced.urdf'\n[posture]\n"
            "reference = 'half_sitting'\n",
            "srdf",
        ),
        (
            "name = 'x'\nurdf = 'robots/talos_data/robots/talos_reduced.urdf'\n"
            "[posture.joints]\nknee = 0.3\n[soles]\nleft_frame = 'a'\nright_frame = 'b'\n"
            "length = -0.2\nwidth = 0.1\n",
            "must be > 0",
        ),
        (
            "name = 'x'\nurdf = 'robots/talos_data/robots/talos_reduced.urdf'\n"
            "[posture.joints]\nknee = 0.3\n[posture.walking]\narm = 'up'\n",
            "posture.walking.arm",
        ),
    ],
)
def test_malformed_robot_file(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(RobotFileError, match=message):
        parse_robot_file(path)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_walking_posture_changes_only_upper_body_joints(name):
    robot = Humanoid.from_name(name)
    walking = robot.description.walking_posture
    assert walking, "both robots hold their arms off the body for walking"
    model = robot.model
    changed = {model.names[j] for j in range(2, model.njoints)
               if robot.q_walking[model.joints[j].idx_q] != robot.q_nominal[model.joints[j].idx_q]}
    assert changed == set(walking)
    for foot in ("left", "right"):
        nominal = robot.sole_pose(robot.q_nominal, foot)
        assert robot.sole_pose(robot.q_walking, foot).isApprox(nominal)


def test_walking_posture_that_moves_a_sole_or_leaves_the_limits_is_rejected(talos):
    d = talos.description
    for walking, message in (({"leg_left_4_joint": 0.5}, "moves the left sole"),
                             ({"arm_left_2_joint": -1.0}, "outside its limits"),
                             ({"arm_typo_joint": 0.1}, "not in")):
        with pytest.raises(RobotFileError, match=message):
            Humanoid(replace(d, walking_posture=walking))
