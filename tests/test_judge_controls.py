"""The judge end to end on scripted controls (issue #3, "Controls in tests"): MuJoCo replay +
``evaluate_task`` + geometric measures, each control with the verdict it must get.

The controls place the object behind a goal block (camera frame) 30 cm from its start, so every
TSR/SCR condition of a placement applies (carried, set down, released, relation, at rest,
supported, penetration-free)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from photohoi_bench.core.types import TrialConditions
from photohoi_bench.metrics.geometric import measure_sequence
from photohoi_bench.metrics.task import HAND_OBJECT_MAX_PENETRATION_M, evaluate_task
from photohoi_bench.objects import build_object
from photohoi_bench.sim import SequenceError, SimConfig, replay
from photohoi_bench.sim.controls import (
    CONTROL_TABLE_TOP,
    control_goal_xy,
    control_place_task,
    control_scene,
    scripted_grasp_and_carry,
    write_box_mesh,
)

pytest.importorskip("mujoco")

TARGET = np.array([0.30, 0.0, CONTROL_TABLE_TOP])
CARRY_MASS_KG = 0.5  # issue #3: a good grasp carries a 0.5 kg object
BOX_MASS_KG = 0.25  # the 5 x 5 x 10 cm box at 1000 kg/m^3
SUNK_MIN_ID_M = 0.005  # "large" ID: beyond the judge's tolerance (the control sinks the palm 1 cm)


@pytest.fixture(scope="module")
def box_id(tmp_path_factory):
    return "mesh:" + write_box_mesh(tmp_path_factory.mktemp("box"))


def _mass_factor(object_id: str) -> float:
    base = BOX_MASS_KG if object_id.startswith("mesh:") else build_object(object_id).mass_kg
    return CARRY_MASS_KG / base


def _control(object_id: str, variant: str = "good", *, obstacle_xy=(0.0, 0.25), **kw):
    scene = control_scene(object_id, obstacle_xy=obstacle_xy, goal_xy=control_goal_xy(TARGET))
    seq = scripted_grasp_and_carry(scene, "obj", TARGET, variant=variant, obstacle_id="obstacle",
                                   task=control_place_task(), **kw)
    return scene, seq


def _judge(scene, seq, *, config=None, conditions=None):
    conditions = conditions or TrialConditions(mass_factor=_mass_factor(scene.object("obj").object_id))
    res = replay(scene, seq, conditions=conditions, config=config)
    return res, evaluate_task(scene, seq, res)


@pytest.fixture(scope="module")
def can_sunk():
    scene, seq = _control("can", "sunk")
    return scene, seq, *_judge(scene, seq)


@pytest.mark.parametrize("shape", ["cylinder", "box"])
def test_good_grasp_and_carry_succeeds(shape, box_id):
    scene, seq = _control("can" if shape == "cylinder" else box_id)
    res, ev = _judge(scene, seq)
    assert ev.tsr and ev.scr, ev.reasons
    assert ev.failure_category is None
    assert res.first_event("lift_off") is not None and res.first_event("drop") is None
    assert ev.condition("hand_penetration_free").value <= HAND_OBJECT_MAX_PENETRATION_M
    assert measure_sequence(seq, scene).id_mm < 1.0  # the scripted grasp closes onto the surface


def test_hand_3cm_away_never_moves_the_object():
    scene, seq = _control("can", "offset")
    res, ev = _judge(scene, seq)
    assert not ev.tsr
    assert ev.failure_category == "not_grasped", ev.reasons
    # judge-v2's grip closes the fingers up to 0.47 rad past the pose: a fingertip may graze the
    # can, but the hand never lifts or moves it
    assert res.first_event("lift_off") is None
    assert np.linalg.norm(res.object_positions - res.object_positions[0], axis=1).max() < 0.005


def test_hand_sunk_1cm_is_large_iv_id_and_fails_scr(can_sunk):
    scene, seq, res, ev = can_sunk
    gm = measure_sequence(seq, scene)
    assert gm.id_mm > SUNK_MIN_ID_M * 1e3, gm.reported()
    assert gm.iv_cm3 > 1.0, gm.reported()  # > 8 of the 5 mm voxels
    assert not ev.scr
    assert ev.failure_category == "penetration", ev.reasons
    cond = ev.condition("hand_penetration_free")
    assert not cond.passed and cond.value > SUNK_MIN_ID_M and "mm deep inside obj" in cond.reason


def test_sunk_penetration_is_the_geometric_id(can_sunk):
    """The SCR condition reads the per-frame ID of the reported measure, on every contact frame
    (the measure's K frames are a subset)."""
    scene, seq, _, ev = can_sunk
    gm = measure_sequence(seq, scene)
    value = ev.condition("hand_penetration_free").value
    assert value >= gm.id_m.max() - 1e-9
    assert value == pytest.approx(gm.id_m.max(), abs=1e-3)  # the sunk grasp is held still: constant depth


def test_transport_through_another_object_fails_scr():
    scene, seq = _control("can", "through_obstacle", obstacle_xy=(0.15, 0.0), approach_direction=(0.0, 1.0, 0.0))
    res, ev = _judge(scene, seq)
    assert not ev.scr
    assert ev.failure_category == "collision", ev.reasons
    assert not ev.condition("kinematic_collision_free").passed
    assert "passes through obstacle" in ev.condition("kinematic_collision_free").reason
    assert not ev.condition("scene_undisturbed").passed  # and the physics knocked the block away
    assert any(e.kind == "collision" and e.other == "obstacle" for e in res.events)


def test_release_from_20cm_fails_the_placement():
    scene, seq = _control("can", "drop_from_height")
    res, ev = _judge(scene, seq)
    assert not ev.tsr
    assert ev.failure_category == "dropped", ev.reasons
    assert not ev.condition("set_down").passed
    assert ev.condition("carried").passed  # it was carried: only the release is wrong
    assert res.first_event("drop").time > seq.phase("manipulation").end / seq.hand.fps - 0.05


def test_diverging_simulation_is_never_a_success():
    scene, seq = _control("can")
    # explicit Euler at 10 ms with servo gains x 1e4: unstable by construction
    config = SimConfig(integrator="Euler", timestep=0.01, record_dt=0.01, finger_gain_scale=1e4, finger_force_scale=1e4)
    res, ev = _judge(scene, seq, config=config)
    assert res.diverged and res.message
    assert not ev.tsr and not ev.scr
    assert ev.failure_category in ("sim_error", "diverged")
    assert ev.conditions[0].name == "replay_valid" and not ev.conditions[0].passed
    assert "diverged" in ev.failure_message


def _swap(record, **fields):
    """A copy of a frozen record with fields replaced without its validation (a buggy adapter)."""
    out = dataclasses.replace(record)
    for k, v in fields.items():
        object.__setattr__(out, k, v)
    return out


def _bad_hand(**makers):
    """A sequence whose hand fields are replaced by ``maker(sequence)``."""
    return lambda s: _swap(s, hand=_swap(s.hand, **{k: f(s) for k, f in makers.items()}))


def _bad_traj(**makers):
    return lambda s: _swap(s, object_trajectory=_swap(s.object_trajectory, **{k: f(s) for k, f in makers.items()}))


@pytest.mark.parametrize(
    "make, match",
    [
        (_bad_hand(transl=lambda s: np.where(np.arange(s.num_frames)[:, None] == 40, np.nan, s.hand.transl)),
         r"hand\.transl: contains NaN.*index \(40, 0\)"),
        (_bad_hand(hand_pose=lambda s: np.zeros((s.num_frames, 48))), r"hand_pose: expected 45 values.*got 48"),
        (_bad_hand(global_orient=lambda s: np.zeros((s.num_frames - 1, 3))), r"global_orient: expected shape"),
        (_bad_hand(transl=lambda s: s.hand.transl * 1000.0), r"hand\.transl.*metres \(millimetres\?\)"),
        (_bad_traj(positions=lambda s: s.object_trajectory.positions * 1000.0), r"positions.*millimetres"),
        (_bad_traj(positions=lambda s: s.object_trajectory.positions + [0.1, 0.0, 0.0]), r"does not start from this scene"),
        (lambda s: dataclasses.replace(s, scene_id="kitchen-01"), r"scene_id.*does not match"),
    ],
    ids=["nan", "joint_count", "shape", "mm_hand", "mm_object", "wrong_start", "scene_id"],
)
def test_bad_sequences_get_a_clear_error(make, match):
    scene, seq = _control("can")
    with pytest.raises(SequenceError, match=match):
        replay(scene, make(seq))


# ---- broken kinds a forgiving grip could wrongly pass (issue 18 part 4) ----------------------


@pytest.mark.parametrize("variant, category", [("one_sided", "not_grasped"), ("off_2cm", "not_grasped")])
def test_grasps_that_cannot_hold_are_rejected(variant, category):
    """Contacts on one side only (the open hand against the near face) and the hand 2 cm off:
    the judge's grip closes the fingers for the method at most grip_max_extra, so neither
    carries the can."""
    scene, seq = _control("can", variant)
    res, ev = _judge(scene, seq)
    assert not ev.tsr and ev.failure_category == category, ev.reasons
    assert np.linalg.norm(res.object_positions[-1] - res.object_positions[0]) < 0.05


def test_fingers_through_the_object_are_rejected():
    scene, seq = _control("can", "fingers_through")
    _, ev = _judge(scene, seq)
    assert not ev.scr and ev.failure_category == "penetration", ev.reasons
    assert ev.condition("hand_penetration_free").value > 0.02  # a fist through a 6.6 cm can


def test_grasp_of_the_wrong_object_is_rejected():
    """The hand carries a copy of the can 25 cm away; the sequence claims the task can moved."""
    target = TARGET
    scene = control_scene("can", obstacle_xy=(-0.25, -0.25), goal_xy=control_goal_xy(target), neighbour_xy=(0.0, 0.25))
    seq = scripted_grasp_and_carry(scene, "obj", target, variant="wrong_object", task=control_place_task(),
                                   neighbour_id="neighbour")
    res, ev = _judge(scene, seq)
    assert not ev.tsr and not ev.scr, ev.reasons
    assert np.linalg.norm(res.object_positions[-1] - res.object_positions[0]) < 0.01  # never touched
    k = res.other_ids.index("neighbour")
    assert res.other_positions[-1, k, 2] > res.other_positions[0, k, 2] - 0.01  # ... the neighbour was carried
    assert np.linalg.norm(res.other_positions[-1, k, :2] - res.other_positions[0, k, :2]) > 0.2


# ---- the good grasp chosen from the object's geometry (issue 18 part 4) -----------------------


def _calibration_control(object_name: str, kind: str):
    """The control of the seed-0 library calibration's (object, kind) trial (its scene pose,
    target, friction and mass draws), as `python -m photohoi_bench.metrics.calibration` builds it."""
    from photohoi_bench.metrics.calibration import build_control, draw_trials

    draw = next(d for d in draw_trials(200, 0) if d.object_name == object_name and d.kind == kind)
    return build_control(draw, "")


@pytest.fixture(scope="module")
def knife_pinch():
    """The knife's scene with every broken kind of its pinch (the good pinch is planned once)."""
    scene = control_scene("knife", goal_xy=control_goal_xy(TARGET))
    kinds = ("good", "one_sided", "off_2cm", "sunk", "fingers_through")
    return scene, {k: scripted_grasp_and_carry(scene, "obj", TARGET, variant=k, obstacle_id="obstacle",
                                               task=control_place_task()) for k in kinds}


def test_the_grasp_is_chosen_from_the_geometry(knife_pinch):
    """A standing can gets the side power grasp; a 1.4 cm flat knife a pinch from above across its
    thin axis, the thumb and the finger pads at its two sides, the hand above it."""
    scene, seqs = knife_pinch
    can_scene = control_scene("can", goal_xy=control_goal_xy(TARGET))
    assert scripted_grasp_and_carry(can_scene, "obj", TARGET).metadata["grasp"] == "power"
    good = seqs["good"]
    assert good.metadata["grasp"] == "pinch"
    f = good.phase("grasp").start
    assert good.hand.transl[f, 2] > CONTROL_TABLE_TOP + 0.05  # the wrist above the knife
    assert measure_sequence(good, scene).id_mm < 2.0  # closed onto the surface, not into it


@pytest.mark.parametrize("variant, field", [("one_sided", "tsr"), ("off_2cm", "tsr"), ("sunk", "scr"),
                                            ("fingers_through", "scr")])
def test_broken_kinds_built_from_a_pinch_are_rejected(knife_pinch, variant, field):
    """Each broken kind, built from the knife's pinch instead of the power grasp, still fails the
    verdict it must fail on MuJoCo (thumb left open, digits 2 cm short, digits 1 cm into the knife,
    digits pushed through it)."""
    scene, seqs = knife_pinch
    res = replay(scene, seqs[variant])
    ev = evaluate_task(scene, seqs[variant], res)
    assert not getattr(ev, field), ev.reasons
    if field == "tsr":
        assert res.first_event("lift_off") is None, ev.reasons
    else:
        assert ev.failure_category == "penetration", ev.reasons


def test_good_pinch_lifts_a_thin_object_on_pybullet():
    """The marker (1.9 cm, lying flat): the seed-0 calibration's good pinch carries it and sets it
    down behind the goal on PyBullet (on MuJoCo it turns > 30 deg in the contact grip and is
    judged dropped: reports/calibration/judge-calibration-library-grasps-good-seed0.md)."""
    pytest.importorskip("pybullet")
    scene, seq, cond = _calibration_control("marker", "good")
    assert seq.metadata["grasp"] == "pinch"
    res = replay(scene, seq, backend="pybullet", conditions=cond)
    ev = evaluate_task(scene, seq, res)
    assert ev.tsr and ev.scr, ev.reasons
    assert res.first_event("lift_off") is not None
