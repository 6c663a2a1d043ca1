"""The environment's and the backend's per-period reads (issue #21's step cost) against plain
reference implementations, bit for bit, at every control period of a grasp-and-carry episode:
the contact summary, the state, the grip's chain forces and finger flags, the divergence check,
the precomputed interpolation schedule and the grip's cached closing offsets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from photohoi_bench.core.types import TrialConditions
from photohoi_bench.envs import TrialEnv
from photohoi_bench.envs.open_loop import OpenLoopPolicy
from photohoi_bench.envs.trial_env import _control_schedule
from photohoi_bench.sim import SimConfig
from photohoi_bench.sim.controls import CONTROL_TABLE_TOP, control_scene, scripted_grasp_and_carry, write_box_mesh
from photohoi_bench.sim.grip import PALM, _chain_contacts, touching_chains

mujoco = pytest.importorskip("mujoco")

CONFIG = SimConfig(settle_time=0.2)


def _reference_contacts(sim):
    """(hand_object, force, object_support, hand_support, hand_other, object_other) by a loop
    over ``d.contact[i]`` and ``mj_contactForce``, categorising each geom from the model."""
    m, d = sim.model, sim.data
    body = mujoco.mjtObj.mjOBJ_BODY
    root = m.body_rootid[m.geom_bodyid]
    hand_root = m.body_rootid[sim.wrist_body]
    others = [mujoco.mj_name2id(m, body, n) for n in sim.names.others]
    support = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, sim.names.support)

    def kind(g):
        if root[g] == hand_root:
            return "hand"
        if m.geom_bodyid[g] == sim.object_body:
            return "object"
        if g == support:
            return "support"
        if m.geom_bodyid[g] in others:
            return others.index(m.geom_bodyid[g])
        return None

    ho, force, os_, hs = 0, 0.0, 0, 0
    hand_other, object_other = np.zeros(len(others), np.int64), np.zeros(len(others), np.int64)
    buf = np.zeros(6)
    for i in range(d.ncon):
        a, b = kind(d.contact[i].geom[0]), kind(d.contact[i].geom[1])
        pair = {a, b}
        if pair == {"hand", "object"}:
            ho += 1
            mujoco.mj_contactForce(m, d, i, buf)
            force += buf[0]
        elif pair == {"object", "support"}:
            os_ += 1
        elif pair == {"hand", "support"}:
            hs += 1
        for k in range(len(others)):
            if pair == {"hand", k}:
                hand_other[k] += 1
            if pair == {"object", k}:
                object_other[k] += 1
    return ho, force, os_, hs, hand_other, object_other


def _reference_angvel(sim, body: int, dof: int) -> np.ndarray:
    return sim.data.xmat[body].reshape(3, 3) @ sim.data.qvel[dof + 3:dof + 6]


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    """The box carried with the grip engaged, stopped at every control period (a list of checks
    run by the caller on the live environment)."""
    box = "mesh:" + write_box_mesh(tmp_path_factory.mktemp("box"))
    scene = control_scene(box)
    seq = scripted_grasp_and_carry(scene, "obj", np.array([0.3, 0.0, CONTROL_TABLE_TOP + 0.15]),
                                   obstacle_id="obstacle")
    policy = OpenLoopPolicy(seq, CONFIG)
    env = TrialEnv(scene, seq.task, TrialConditions(mass_factor=2.0), policy.hand_start,
                   trajectory=seq.object_trajectory, duration_s=policy.duration_s, phases=seq.phases, config=CONFIG)
    yield env, policy
    env.close()


def test_per_period_reads_equal_their_references(episode):
    env, policy = episode
    ts = env.reset()
    touched, engaged = 0, 0
    while not ts.last():
        sim = env.sim
        c = sim.contacts()
        ho, force, os_, hs, h_other, o_other = _reference_contacts(sim)
        assert (c.hand_object, c.object_support, c.hand_support) == (ho, os_, hs)
        assert c.hand_object_force == force  # the same normal forces, summed in contact order
        assert np.array_equal(c.hand_other, h_other) and np.array_equal(c.object_other, o_other)
        s = sim.state()
        assert np.array_equal(s.object_pos, sim.data.xpos[sim.object_body])
        assert np.array_equal(s.wrist_quat, sim.data.xquat[sim.wrist_body])
        assert np.array_equal(s.finger_qpos, sim.data.qpos[sim.hinge_qpos_adr])
        assert np.array_equal(s.object_angvel, _reference_angvel(sim, sim.object_body, sim._obj_dof))
        assert s.time == sim.time
        fingers = touching_chains(sim.data, env._hand).astype(np.float64)
        assert np.array_equal(ts.observation["finger_object"], fingers)
        grip = env._grip
        slow = _chain_contacts(sim.model, sim.data, grip.reader.hand, True, np.zeros(6), depths=False)[0]
        assert np.array_equal(grip.reader.chain_forces(), slow)
        if grip.dirs is not None:  # the cached closing offsets are extra @ dirs of the current extra
            engaged += 1
            assert np.array_equal(grip._closing(), grip.extra @ grip.dirs)
        assert sim.check_divergence() is None
        touched += c.hand_object > 0
        ts = env.step(policy(ts))
    assert touched > 20 and engaged > 20  # the checks ran on a held object, the grip engaged


def test_divergence_check_catches_what_the_reference_catches(episode):
    env, policy = episode
    env.reset()
    sim = env.sim
    sim.data.qvel[sim._obj_dof] = math.nan
    assert "non-finite" in sim.check_divergence()
    sim.data.qvel[sim._obj_dof] = 0.99 * CONFIG.max_speed
    assert sim.check_divergence() is None  # below the limit
    sim.data.qvel[sim._obj_dof] = 1.01 * CONFIG.max_speed
    assert "moves at" in sim.check_divergence()
    sim.data.qvel[sim._obj_dof] = 0.0
    sim.data.qvel[sim._obj_dof + 3] = 1.01 * CONFIG.max_angular_speed
    assert "spins at" in sim.check_divergence()


def test_the_schedule_is_the_per_period_interpolation():
    hz, dt, n = 30.0, 0.002, 50
    start = 0
    for k, (both, w_prev, w_new) in enumerate(_control_schedule(n, hz, dt)):
        end = int(round((k + 1) / (hz * dt)))
        w = np.minimum(np.maximum(((np.arange(start, end) + 1) * dt - k / hz) * hz, 0.0), 1.0)
        assert np.array_equal(both, np.concatenate((1 - w, w)))
        assert np.array_equal(w_prev[:, 0], 1 - w) and np.array_equal(w_new[:, 0], w)
        start = end
    assert start == int(round(n / (hz * dt)))  # the periods tile the steps


def test_finger_flags_are_zero_without_hand_object_contact(episode):
    env, _ = episode
    ts = env.reset()  # the open hand above the object
    assert ts.observation["hand_object"][0] == 0.0
    assert np.array_equal(ts.observation["finger_object"], np.zeros(PALM + 1))
