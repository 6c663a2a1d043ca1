"""Trials as dm_env environments (issue #21): a kinematic sequence fed as an open-loop policy is
judged as its replay is; reset is deterministic; the specs describe what step returns."""

from __future__ import annotations

import dm_env
import numpy as np
import pytest

from photohoi_bench.core.types import TrialConditions
from photohoi_bench.envs import TrialEnv, run_episode
from photohoi_bench.envs.open_loop import OpenLoopPolicy
from photohoi_bench.objects import build_object
from photohoi_bench.protocol.trial import judge_sequence
from photohoi_bench.sim import SimConfig, replay
from photohoi_bench.sim.controls import (
    CONTROL_TABLE_TOP, control_goal_xy, control_place_task, control_scene, scripted_grasp_and_carry, write_box_mesh,
)

pytest.importorskip("mujoco")

TARGET = np.array([0.30, 0.0, CONTROL_TABLE_TOP])
CARRY_MASS_KG = 0.5
BOX_MASS_KG = 0.25
CONFIG = SimConfig(settle_time=0.4)  # a shorter settle than the protocol's keeps the test fast; both sides use it
# The environment interpolates the targets between control ticks, the replay between frames (and
# the grip's engagement between ticks rather than per step): the same step times and targets up
# to round-off and a fraction of a tick at the grip ramp's ends. A pushed, tipping object
# amplifies that (measured: up to 3 cm apart mid-push on the cereal box, < 1 mm on grasps), so the
# check is on the verdicts, every condition and where the object ends up.
FINAL_POSITION_TOL_M = 5e-3
OBJECTS = ("box", "block", "cereal_box", "sponge", "remote")


@pytest.fixture(scope="module")
def box_id(tmp_path_factory):
    return "mesh:" + write_box_mesh(tmp_path_factory.mktemp("box"))


def _trial(object_id: str, **conditions):
    scene = control_scene(object_id, goal_xy=control_goal_xy(TARGET))
    seq = scripted_grasp_and_carry(scene, "obj", TARGET, obstacle_id="obstacle", task=control_place_task())
    base = BOX_MASS_KG if object_id.startswith("mesh:") else build_object(object_id).mass_kg
    return scene, seq, TrialConditions(mass_factor=CARRY_MASS_KG / base, **conditions)


def _env(scene, seq, cond) -> tuple[TrialEnv, OpenLoopPolicy]:
    policy = OpenLoopPolicy(seq, CONFIG)
    env = TrialEnv(scene, seq.task, cond, policy.hand_start, trajectory=seq.object_trajectory,
                   duration_s=policy.duration_s, phases=seq.phases, config=CONFIG)
    return env, policy


@pytest.mark.parametrize("name", OBJECTS)
def test_open_loop_policy_is_judged_as_the_replay(name, box_id):
    object_id = box_id if name == "box" else name
    scene, seq, cond = _trial(object_id, friction=0.8)
    rep = replay(scene, seq, conditions=cond, config=CONFIG)
    ev_replay, measures_replay = judge_sequence(scene, seq, rep)
    env, policy = _env(scene, seq, cond)
    last = run_episode(env, policy)
    assert last.last() and last.step_type == dm_env.StepType.LAST
    rec, kin = env.recording(), env.commanded_sequence()
    env.close()
    ev_env, measures_env = judge_sequence(scene, kin, rec)
    assert (ev_env.tsr, ev_env.scr, ev_env.failure_category) == (ev_replay.tsr, ev_replay.scr, ev_replay.failure_category)
    assert [c.passed for c in ev_env.conditions] == [c.passed for c in ev_replay.conditions]
    # the same samples, the same event kinds, the same commanded hand
    np.testing.assert_allclose(rec.times, rep.times)
    assert np.linalg.norm(rec.object_positions[-1] - rep.object_positions[-1]) < FINAL_POSITION_TOL_M
    assert sorted({e.kind for e in rec.events}) == sorted({e.kind for e in rep.events})
    np.testing.assert_allclose(kin.hand.transl, seq.hand.transl, atol=1e-12)
    np.testing.assert_allclose(kin.hand.hand_pose, seq.hand.hand_pose, atol=1e-9)
    for key in ("iv_cm3", "id_mm", "cr_percent"):
        assert measures_env[key] == pytest.approx(measures_replay[key], rel=1e-6, abs=1e-9), key


def test_reset_is_deterministic_and_matches_the_specs():
    scene, seq, cond = _trial("block", object_position_jitter=(0.003, 0.0, 0.0), object_yaw_jitter=0.3,
                              scale_factor=1.1, friction=0.5)
    env, policy = _env(scene, seq, cond)
    runs = []
    for _ in range(2):
        ts = env.reset()
        assert ts.first()
        obs = [ts.observation]
        for _ in range(40):
            ts = env.step(policy(ts))
            obs.append(ts.observation)
        runs.append(obs)
    for a, b in zip(*runs):
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    spec = env.observation_spec()
    assert set(spec) == set(runs[0][-1])
    for k, s in spec.items():
        s.validate(runs[0][-1][k])
    env.action_spec().validate(np.clip(policy(ts), env.action_spec().minimum, env.action_spec().maximum))
    # the true scene: the jittered, scaled block with the trial's friction and mass
    m = env.sim.model
    assert m.geom_friction[:, 0] == pytest.approx(0.5)
    first = runs[0][0]
    true_pos = scene.object("obj").pose.translation + np.array([0.003, 0.0, 0.0])
    assert np.abs(first["object_pos"] - true_pos).max() < 1e-6
    assert first["task_action"][0] == 1.0 and first["goal_pos"] == pytest.approx(seq.object_trajectory.positions[-1])
    env.close()


def test_episode_ends_on_divergence():
    scene, seq, cond = _trial("block")
    env, policy = _env(scene, seq, cond)
    ts = env.reset()
    action = policy(ts)
    action[:3] += 50.0  # a wrist target 50 m away: the weld flings the hand beyond max_speed
    steps = 0
    while not ts.last() and steps < 20:
        ts = env.step(action)
        steps += 1
    assert ts.last() and ts.discount == 0.0
    rec = env.recording()
    assert rec.diverged and "divergence" in {e.kind for e in rec.events}
    env.close()


def test_track_policy_corrects_the_wrist_from_the_observed_object():
    """A sequence planned on a scene whose object is 1.5 cm off (recovery error): replayed open
    loop the hand grasps off-centre and drops it; track-ref's executor sees the true object and
    carries it (the same sequence, the same trial)."""
    from photohoi_bench.methods.track_ref import TrackPolicy
    from photohoi_bench.protocol.policy_trial import run_policy

    true = control_scene("block", goal_xy=control_goal_xy(TARGET))
    seen = control_scene("block", goal_xy=control_goal_xy(TARGET), object_xy=(0.015, 0.0))
    seq = scripted_grasp_and_carry(seen, "obj", TARGET, obstacle_id="obstacle", task=control_place_task())
    cond = TrialConditions(mass_factor=CARRY_MASS_KG / build_object("block").mass_kg)
    verdicts = {}
    for name, policy in (("open", OpenLoopPolicy(seq, CONFIG)), ("track", TrackPolicy(seq))):
        kin, rec = run_policy(policy, true, seq.task, cond, seq.object_trajectory, config=CONFIG)
        verdicts[name] = judge_sequence(true, kin, rec)[0]
    assert not verdicts["open"].tsr
    assert verdicts["track"].tsr and verdicts["track"].scr, verdicts["track"].failure_message


class _HeldStill:
    """A policy that keeps the hand at its home pose (never touches anything)."""

    hand_start = None
    duration_s = 1.0
    trajectory = None
    phases = ()

    def reset(self):
        pass

    def __call__(self, timestep):
        from photohoi_bench.methods.policy import make_action

        o = timestep.observation
        return make_action(o["wrist_pos"], o["wrist_quat"], o["finger_qpos"], 0.0)


def test_a_policy_method_runs_as_a_protocol_trial():
    """The runner's trial path for a policy method: the method's view in, an episode in the true
    scene, a result with the judge's category, the commanded sequence and recording kept for the
    store and the recorder alike."""
    from photohoi_bench.methods.policy import PolicyMethod
    from photohoi_bench.protocol.spec import REAL_PHOTO_V1
    from photohoi_bench.protocol.trial import execute_trial

    seen = {}

    class Still(PolicyMethod):
        name = "still-policy"

        def make_policy(self, scene, task, trajectory, *, seed):
            seen["scene"], seen["task"] = scene, task
            return _HeldStill()

    out = execute_trial(REAL_PHOTO_V1.spec_for("real-photo-v1/block/003"), method=Still(), sim_displacement=False)
    r = out.result
    assert r.method == "still-policy" and not r.tsr
    assert r.failure_category not in (None, "internal", "sim_error", "synthesis"), r.failure_message
    assert out.replay is not None and out.sequence is not None and out.replay.times[-1] > 1.0
    assert out.sequence.task == out.task == seen["task"]
    # the method saw its own (noisy) view, the episode ran in the true scene
    oid = out.task.interaction_object
    assert not np.allclose(seen["scene"].object(oid).pose.translation, out.true_scene.object(oid).pose.translation)
    assert np.allclose(out.replay.object_positions[0], out.true_scene.object(oid).pose.translation, atol=2e-3)


def test_track_ref_is_a_registered_policy_method():
    from photohoi_bench.methods.contract import get_method
    from photohoi_bench.methods.policy import is_policy_method

    method = get_method("track-ref")
    assert is_policy_method(method) and method.name == "track-ref"
    assert not is_policy_method(get_method("heuristic-grasp-v1"))
    # each version executes the PhotoHOI that was best when it was added
    executed = {name: get_method(name).executed for name in ("track-ref", "track-ref-v2", "track-ref-v3", "track-ref-v4",
                                                             "track-ref-v5")}
    assert executed == {"track-ref": "photohoi-v2", "track-ref-v2": "photohoi-v4", "track-ref-v3": "photohoi-v6",
                        "track-ref-v4": "photohoi-v7", "track-ref-v5": "photohoi-v8"}
    assert all(is_policy_method(get_method(name)) for name in executed)
