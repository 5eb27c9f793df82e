"""The MJCF kinematics are Franka's published DH table; the TCP is Franka's hand offset."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
from conftest import random_arm_configurations

from cobot_fill import franka
from cobot_fill.paths import panda_model_path


def test_flange_site_matches_franka_dh_table():
    model = mujoco.MjModel.from_xml_path(str(panda_model_path()))
    data = mujoco.MjData(model)
    flange = model.site("flange").id
    rng = np.random.default_rng(4)
    worst_p = worst_r = 0.0
    for q in random_arm_configurations(rng, 200):
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        expected = franka.dh_flange_pose(q)
        worst_p = max(worst_p, np.abs(data.site_xpos[flange] - expected[:3, 3]).max())
        rotation = data.site_xmat[flange].reshape(3, 3)
        worst_r = max(worst_r, np.linalg.norm(pin.log3(expected[:3, :3].T @ rotation)))
    assert worst_p <= 1e-4
    assert worst_r <= 1e-4


def test_zero_configuration_flange_is_at_the_documented_place():
    """At q = 0 the flange of a Panda is at (0.088, 0, 0.926) m, pointing down."""
    pose = franka.dh_flange_pose(np.zeros(7))
    np.testing.assert_allclose(pose[:3, 3], [0.088, 0.0, 0.926], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 2], [0.0, 0.0, -1.0], atol=1e-12)


def test_tcp_is_franka_hand_offset_from_the_flange():
    model = mujoco.MjModel.from_xml_path(str(panda_model_path()))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(5)
    c, s = np.cos(-np.pi / 4), np.sin(-np.pi / 4)
    hand = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, franka.HAND_TCP_OFFSET], [0, 0, 0, 1]])
    for q in random_arm_configurations(rng, 50):
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        expected = franka.dh_flange_pose(q) @ hand
        tcp = model.site("tcp").id
        np.testing.assert_allclose(data.site_xpos[tcp], expected[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.site_xmat[tcp].reshape(3, 3), expected[:3, :3], atol=1e-9)


def test_joint_limits_and_torque_limits_in_the_model():
    model = mujoco.MjModel.from_xml_path(str(panda_model_path()))
    for i, name in enumerate(franka.ARM_JOINT_NAMES):
        joint = model.joint(name)
        np.testing.assert_allclose(joint.range, [franka.Q_MIN[i], franka.Q_MAX[i]])
        np.testing.assert_allclose(model.actuator(name).ctrlrange, [-franka.TAU_MAX[i], franka.TAU_MAX[i]])
