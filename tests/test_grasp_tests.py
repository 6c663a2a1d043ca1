"""Static grasp tests (sim/grasp_tests.py): hold test in six directions and lift-and-shake."""

from __future__ import annotations

import numpy as np
import pytest

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.hand import make_params
from photohoi_bench.objects import build_object
from photohoi_bench.sim.controls import control_scene, grasp_pose_at, scripted_grasp_and_carry
from photohoi_bench.sim.grasp_tests import (
    HOLD_DIRECTION_NAMES,
    HOLD_TOLERANCE_M,
    hold_test,
    lift_and_shake_test,
    state_params,
)

pytest.importorskip("mujoco")

TARGET = np.array([0.30, 0.0, 0.75])
OPEN_HAND_OFFSET_M = 0.03


@pytest.fixture(scope="module")
def can_grasp():
    """(rig, params, geometry, object pose, approach direction) of the scripted good can grasp at
    the last frame of its grasp phase (fingers closed, object still on its start pose)."""
    scene = control_scene("can")
    seq = scripted_grasp_and_carry(scene, "obj", TARGET)
    frame = seq.phase("grasp").end - 1
    wrist = grasp_pose_at(seq, frame)
    state = seq.hand.state(frame)
    assert np.allclose(wrist.translation, state.transl)
    rig, params = state_params(state)
    pose = scene.object("obj").pose.rigid.matrix
    return rig, params, build_object("can"), pose, np.asarray(seq.metadata["approach_direction"])


def test_good_can_grasp_passes_hold_test(can_grasp):
    rig, params, geom, pose, _ = can_grasp
    hold_test(rig, params, geom, pose)  # warm the hull cache
    res = hold_test(rig, params, geom, pose)
    assert res.passed, res.to_dict()
    assert res.per_direction_displacement_m.shape == (6,) and res.per_direction_contact.shape == (6,)
    assert res.per_direction_contact.all()
    assert (res.per_direction_displacement_m < HOLD_TOLERANCE_M / 2).all()
    assert res.directions == HOLD_DIRECTION_NAMES
    assert res.mass_kg == pytest.approx(geom.mass_kg, rel=1e-6)  # volume x density
    assert not res.diverged
    # the timing is reported, not judged here (tests assert behaviour; speed: sim/benchmark.py)
    assert res.timing["wall_s"] > 0


def test_good_can_grasp_survives_lift_and_shake(can_grasp):
    rig, params, geom, pose, _ = can_grasp
    res = lift_and_shake_test(rig, params, geom, pose)
    assert res.passed, res.to_dict()
    assert res.contact_at_end and res.max_displacement_m < 0.01


def test_open_hand_3cm_away_fails(can_grasp):
    rig, params, geom, pose, approach = can_grasp
    p = params.to_numpy()
    open_hand = make_params(hand_pose=np.zeros((1, 45)), global_orient=p.global_orient,
                            transl=p.transl - OPEN_HAND_OFFSET_M * approach[None])
    res = hold_test(rig, open_hand, geom, pose)
    assert not res.passed
    assert res.squeeze_contacts == 0
    assert not res.per_direction_contact.all()
    assert (res.per_direction_displacement_m > HOLD_TOLERANCE_M).sum() >= 5  # it falls in every direction but the palm's
    shake = lift_and_shake_test(rig, open_hand, geom, pose)
    assert not shake.passed and not shake.contact_at_end and not shake.diverged


def test_hold_test_is_deterministic(can_grasp):
    rig, params, geom, pose, _ = can_grasp
    a, b = hold_test(rig, params, geom, pose), hold_test(rig, params, geom, pose)
    assert np.array_equal(a.per_direction_displacement_m, b.per_direction_displacement_m)
    assert np.array_equal(a.per_direction_contact, b.per_direction_contact)
    assert a.squeeze_displacement_m == b.squeeze_displacement_m
    s1, s2 = lift_and_shake_test(rig, params, geom, pose), lift_and_shake_test(rig, params, geom, pose)
    assert s1.max_displacement_m == s2.max_displacement_m and s1.final_displacement_m == s2.final_displacement_m


def test_bad_inputs(can_grasp):
    rig, params, geom, pose, _ = can_grasp
    with pytest.raises(SchemaError, match="backend"):
        hold_test(rig, params, geom, pose, backend="pybullet")
    with pytest.raises(SchemaError, match="object_pose"):
        hold_test(rig, params, geom, np.eye(3))
    with pytest.raises(SchemaError, match="batch 1"):
        p = params.to_numpy()
        hold_test(rig, make_params(np.repeat(p.hand_pose, 2, 0)), geom, pose)
    with pytest.raises(SchemaError, match="friction"):
        hold_test(rig, params, geom, pose, friction=0.0)


def test_fail_fast_hold_test_keeps_the_verdict_and_a_passing_grasps_figures(can_grasp):
    rig, params, geom, pose, approach = can_grasp
    full, fast = hold_test(rig, params, geom, pose), hold_test(rig, params, geom, pose, fail_fast=True)
    assert full.passed and fast.passed
    np.testing.assert_array_equal(full.per_direction_displacement_m, fast.per_direction_displacement_m)
    p = params.to_numpy()
    open_hand = make_params(hand_pose=np.zeros((1, 45)), global_orient=p.global_orient,
                            transl=p.transl - OPEN_HAND_OFFSET_M * approach[None])
    full, fast = hold_test(rig, open_hand, geom, pose), hold_test(rig, open_hand, geom, pose, fail_fast=True)
    assert not full.passed and not fast.passed
    first = int(np.flatnonzero(~full.per_direction_passed)[0])
    assert fast.per_direction_displacement_m[first] == full.per_direction_displacement_m[first]
    assert np.isnan(fast.per_direction_displacement_m[first + 1:]).all()
    assert fast.timing["steps"] < full.timing["steps"]
