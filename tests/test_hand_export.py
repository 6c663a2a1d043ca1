"""MJCF and URDF export compile, step, and agree with the rig's kinematics."""

import numpy as np
import pytest

from photohoi_bench.hand import (
    JOINT_NAMES, default_rig, euler_to_qpos, forward, hand_pose_to_euler, make_params, mjcf_parts,
    sample_pose_within_limits, to_mjcf, to_urdf,
)

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module", params=["right", "left"])
def rig(request):
    return default_rig(request.param)


def test_mjcf_compiles_steps_without_warnings(rig):
    xml, assets = to_mjcf(rig)
    model = mujoco.MjModel.from_xml_string(xml, assets)
    data = mujoco.MjData(model)
    assert model.nu == 22 and model.njnt == 22
    assert len(assets) == 16
    rng = np.random.default_rng(0)
    hp = sample_pose_within_limits(rig, rng, 1)
    target = euler_to_qpos(rig, hand_pose_to_euler(rig, hp))[0]
    data.ctrl[:] = target
    for _ in range(int(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.isfinite(data.qpos).all()
    assert np.abs(data.qpos - target).max() < np.deg2rad(10)  # servos track the pose under gravity


def test_mjcf_kinematics_match_rig(rig):
    xml, assets = to_mjcf(rig)
    model = mujoco.MjModel.from_xml_string(xml, assets)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    hp = sample_pose_within_limits(rig, rng, 1)
    data.qpos[:] = euler_to_qpos(rig, hand_pose_to_euler(rig, hp))[0]
    mujoco.mj_kinematics(model, data)
    out = forward(rig, make_params(hp))
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"hand_{rig.side}_{n}") for n in JOINT_NAMES]
    assert np.abs(data.xpos[ids] - out.joints[0]).max() < 1e-6
    assert np.abs(data.xmat[ids].reshape(-1, 3, 3) - out.joint_transforms[0, :, :3, :3]).max() < 1e-5


def test_mjcf_parts_embed_with_free_joint():
    rig = default_rig()
    p = mjcf_parts(rig, prefix="rh_", free_joint=True, wrist_pos=(0, 0, 0.3))
    xml = f"""<mujoco><compiler angle="radian" autolimits="true"/><option integrator="implicitfast"/>
    <default>{p.default}</default><asset>{p.asset}</asset>
    <worldbody><geom type="plane" size="1 1 0.1"/>{p.body}</worldbody>
    <contact>{p.contact}</contact><actuator>{p.actuator}</actuator></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml, p.assets)
    data = mujoco.MjData(model)
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert data.qpos[2] < 0.3  # the free hand falls
    assert p.wrist_body == "rh_wrist"


def test_urdf_loads_and_steps_in_pybullet(tmp_path):
    pybullet = pytest.importorskip("pybullet")
    rig = default_rig()
    for mesh_dir in (None, tmp_path / "meshes"):
        path = tmp_path / "hand.urdf"
        path.write_text(to_urdf(rig, mesh_dir=mesh_dir))
        client = pybullet.connect(pybullet.DIRECT)
        try:
            body = pybullet.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
            assert pybullet.getNumJoints(body, physicsClientId=client) == 22
            pybullet.setGravity(0, 0, -9.81, physicsClientId=client)
            for _ in range(240):
                pybullet.stepSimulation(physicsClientId=client)
            states = [pybullet.getJointState(body, j, physicsClientId=client)[0] for j in range(22)]
            assert np.isfinite(states).all()
        finally:
            pybullet.disconnect(client)
