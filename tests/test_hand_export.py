"""MJCF and URDF export compile, step, and agree with the rig's kinematics."""

import numpy as np
import pytest

from photohoi_bench.hand import (
    JOINT_NAMES, attach_rig, default_rig, euler_to_qpos, forward, hand_pose_to_euler, make_params, rig_body_name, rig_model,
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
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, rig_body_name(j, f"hand_{rig.side}")) for j in range(len(JOINT_NAMES))]
    assert min(ids) > 0
    assert np.abs(data.xpos[ids] - out.joints[0]).max() < 1e-6
    assert np.abs(data.xmat[ids].reshape(-1, 3, 3) - out.joint_transforms[0, :, :3, :3]).max() < 1e-5


def test_rig_model_attaches_with_free_joint():
    from dm_control import mjcf

    rig = default_rig()
    root = mjcf.RootElement()
    root.compiler.angle, root.compiler.autolimits, root.option.integrator = "radian", True, "implicitfast"
    root.worldbody.add("geom", type="plane", size=[1, 1, 0.1])
    wrist = attach_rig(root, rig, rig_model(rig, name="rh"), free_joint=True, wrist_pos=(0, 0, 0.3))
    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
    data = mujoco.MjData(model)
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert data.qpos[2] < 0.3  # the free hand falls
    assert wrist.full_identifier == "rh/" == rig_body_name(0, "rh")
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "rh/index1_bend_servo") >= 0
    # every capsule is a collision geom of the model, every skin piece a visual one
    names = {model.geom(i).name for i in range(model.ngeom)}
    assert {f"rh/{c.name}_col" for c in rig.capsules} <= names
    assert sum(n.endswith("_vis") for n in names) == 16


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
