"""MuJoCo and Pinocchio load the same panda.xml and must agree on M(q), g(q), C dq, the tcp pose and
the tcp Jacobian (one robot description, docs/model.md)."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from conftest import random_arm_configurations

from cobot_fill.control import PandaDynamics
from cobot_fill.paths import panda_model_path
from cobot_fill.sim import World

N_SAMPLES = 120


@pytest.fixture(scope="module")
def mj():
    model = mujoco.MjModel.from_xml_path(str(panda_model_path()))
    return model, mujoco.MjData(model)


def mujoco_terms(model, data, q_full, dq_full):
    data.qpos[:] = q_full
    data.qvel[:] = dq_full
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    site = model.site("tcp").id
    jac_p = np.zeros((3, model.nv))
    jac_r = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac_p, jac_r, site)
    return (mass, data.qfrc_bias.copy(), data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3).copy(),
            np.vstack([jac_p, jac_r]))


def test_full_models_agree_at_random_configurations(mj):
    """All 9 joints (arm and fingers): M, g, tcp pose and Jacobian to 1e-6 (M relative to its norm)."""
    model, data = mj
    pmodel = pin.buildModelFromMJCF(str(panda_model_path()))
    pdata = pmodel.createData()
    tcp = pmodel.getFrameId("tcp")
    rng = np.random.default_rng(1)
    worst = np.zeros(5)
    for q in random_arm_configurations(rng, N_SAMPLES):
        q_full = np.concatenate([q, rng.uniform(0.0, 0.04, 2)])
        mass, bias, position, rotation, jac = mujoco_terms(model, data, q_full, np.zeros(9))
        mass_pin = pin.crba(pmodel, pdata, q_full)
        gravity_pin = pin.computeGeneralizedGravity(pmodel, pdata, q_full)
        pin.framesForwardKinematics(pmodel, pdata, q_full)
        jac_pin = pin.computeFrameJacobian(pmodel, pdata, q_full, tcp, pin.LOCAL_WORLD_ALIGNED)
        worst = np.maximum(worst, [
            np.abs(mass - mass_pin).max() / np.abs(mass).max(),
            np.abs(bias - gravity_pin).max() / max(1.0, np.abs(bias).max()),
            np.abs(position - pdata.oMf[tcp].translation).max(),
            np.abs(rotation - pdata.oMf[tcp].rotation).max(),
            np.abs(jac - jac_pin).max(),
        ])
    assert worst.max() <= 1e-6, f"worst disagreement (M, g, p, R, J): {worst}"


def test_controller_dynamics_match_mujoco_arm_block(mj):
    """PandaDynamics (7 arm joints, fingers locked) equals MuJoCo's arm block, C dq + g included."""
    model, data = mj
    dynamics = PandaDynamics()
    rng = np.random.default_rng(2)
    for q in random_arm_configurations(rng, N_SAMPLES):
        width = rng.uniform(0.0, 0.08)
        dynamics.set_finger_width(width)
        dq = rng.uniform(-1.5, 1.5, 7)
        q_full = np.concatenate([q, [width / 2, width / 2]])
        mass, bias, position, rotation, jac = mujoco_terms(model, data, q_full, np.concatenate([dq, [0, 0]]))
        dynamics.update(q, dq, coriolis_matrix=True)
        scale = np.abs(mass[:7, :7]).max()
        assert np.abs(dynamics.mass_matrix - mass[:7, :7]).max() <= 1e-6 * scale
        assert np.abs(dynamics.nonlinear_effects - bias[:7]).max() <= 1e-6 * max(1.0, np.abs(bias).max())
        assert np.abs(dynamics.tcp_position - position).max() <= 1e-6
        assert np.abs(dynamics.tcp_rotation - rotation).max() <= 1e-6
        assert np.abs(dynamics.tcp_jacobian - jac[:, :7]).max() <= 1e-6
        # dM/dt = C + C^T (checked against a finite difference of M along dq).
        h = 1e-6
        dynamics_plus = PandaDynamics(finger_width_m=width)
        dynamics_plus.update(q + h * dq, dq)
        mass_dot = (dynamics_plus.mass_matrix - dynamics.mass_matrix) / h
        coriolis = dynamics.coriolis_matrix
        assert np.abs(mass_dot - (coriolis + coriolis.T)).max() <= 1e-4 * max(1.0, np.abs(mass_dot).max())


def test_armature_and_damping_reach_both_sides(mj):
    model, _ = mj
    dynamics = PandaDynamics()
    np.testing.assert_allclose(dynamics.model.armature, model.dof_armature, rtol=0, atol=0)
    np.testing.assert_allclose(dynamics.model.damping, model.dof_damping, rtol=0, atol=0)
    assert model.opt.timestep == 0.001
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC


def test_robot_in_the_work_cell_is_the_same_robot(empty_cell_config):
    """The cell built with MjSpec around panda.xml has the same arm dynamics as the file alone."""
    world = World(empty_cell_config)
    model, data = world.model, world.data
    dynamics = PandaDynamics()
    rng = np.random.default_rng(3)
    for q in random_arm_configurations(rng, 20):
        data.qpos[:7] = q
        data.qpos[7:9] = 0.04
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        mass = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, mass)
        dynamics.update(q, np.zeros(7))
        assert np.abs(dynamics.mass_matrix - mass[:7, :7]).max() <= 1e-6 * np.abs(mass[:7, :7]).max()
        assert np.abs(dynamics.gravity - data.qfrc_bias[:7]).max() <= 1e-6 * np.abs(data.qfrc_bias[:7]).max()
        np.testing.assert_allclose(dynamics.tcp_position, world.tcp_pose()[0], atol=1e-9)
