"""Replay input checks: bad sequences get a clear SequenceError naming the field."""

import dataclasses

import numpy as np
import pytest

from photohoi_bench.core.errors import PhotoHOIError
from photohoi_bench.sim import SequenceError, replay
from photohoi_bench.sim.checks import check_replay_inputs
from photohoi_bench.core.types import TrialConditions

from photohoi_bench.sim.controls import control_scene as tabletop_scene
from photohoi_bench.sim.controls import static_hand_sequence


@pytest.fixture(scope="module")
def scene():
    return tabletop_scene("block", scene_id="checks")


@pytest.fixture(scope="module")
def seq(scene):
    return static_hand_sequence(scene)


def _swap(record, **fields):
    """A copy of a frozen record with fields replaced WITHOUT its own validation (as a buggy
    adapter or a hand-edited file would produce)."""
    out = dataclasses.replace(record)
    for k, v in fields.items():
        object.__setattr__(out, k, v)
    return out


def _hand(seq, **fields):
    return _swap(seq, hand=_swap(seq.hand, **fields))


def test_good_sequence_passes(scene, seq):
    check_replay_inputs(scene, seq, TrialConditions())


@pytest.mark.parametrize(
    "field, make, match",
    [
        ("transl", lambda s: np.where(np.arange(3) == 1, np.nan, s.hand.transl), r"hand\.transl.*NaN"),
        ("hand_pose", lambda s: np.zeros((s.num_frames, 48)), r"hand_pose.*expected 45.*48"),
        ("hand_pose", lambda s: np.zeros((s.num_frames, 20)), r"hand_pose.*expected 45"),
        ("global_orient", lambda s: np.zeros((s.num_frames + 1, 3)), r"global_orient.*expected shape"),
        ("transl", lambda s: s.hand.transl * 1000.0, r"hand\.transl.*millimetres"),
    ],
)
def test_bad_hand_fields(scene, seq, field, make, match):
    bad = _hand(seq, **{field: make(seq)})
    with pytest.raises(SequenceError, match=match):
        replay(scene, bad)


def test_error_is_a_photohoi_error(scene, seq):
    bad = _hand(seq, transl=np.full_like(seq.hand.transl, np.nan))
    with pytest.raises(PhotoHOIError):
        check_replay_inputs(scene, bad, TrialConditions())


def test_object_positions_in_millimetres(scene, seq):
    traj = _swap(seq.object_trajectory, positions=seq.object_trajectory.positions * 1000.0)
    with pytest.raises(SequenceError, match=r"object_trajectory\.positions.*millimetres"):
        replay(scene, _swap(seq, object_trajectory=traj))


def test_object_far_from_table(scene, seq):
    traj = _swap(seq.object_trajectory, positions=seq.object_trajectory.positions + np.array([5.0, 0.0, 0.0]))
    with pytest.raises(SequenceError, match=r"object_trajectory\.positions\[0\]"):
        replay(scene, _swap(seq, object_trajectory=traj))


def test_wrong_rotation_shape(scene, seq):
    traj = _swap(seq.object_trajectory, rotation_matrices=np.zeros((seq.num_frames, 3, 4)))
    with pytest.raises(SequenceError, match="rotation_matrices"):
        replay(scene, _swap(seq, object_trajectory=traj))


def test_interaction_object_not_in_scene(scene, seq):
    task = dataclasses.replace(seq.task, interaction_object="mug_7")
    traj = dataclasses.replace(seq.object_trajectory, instance_id="mug_7")
    with pytest.raises(SequenceError, match=r"interaction_object.*mug_7.*not in scene"):
        replay(scene, _swap(seq, task=task, object_trajectory=traj))


def test_start_pose_does_not_match_scene(scene, seq):
    traj = _swap(seq.object_trajectory, positions=seq.object_trajectory.positions + np.array([0.1, 0.0, 0.0]))
    with pytest.raises(SequenceError, match=r"positions\[0\].*does not start from this scene"):
        replay(scene, _swap(seq, object_trajectory=traj))


def test_other_scene_id(scene, seq):
    with pytest.raises(SequenceError, match="scene_id"):
        replay(scene, dataclasses.replace(seq, scene_id="kitchen-01"))


def test_jitter_widens_the_start_tolerance(scene, seq):
    traj = _swap(seq.object_trajectory, positions=seq.object_trajectory.positions + np.array([0.03, 0.0, 0.0]))
    bad = _swap(seq, object_trajectory=traj)
    with pytest.raises(SequenceError):
        check_replay_inputs(scene, bad, TrialConditions())
    check_replay_inputs(scene, bad, TrialConditions(recovery_position_noise=np.array([0.03, 0.0, 0.0])))


def test_bad_trial_conditions(scene, seq):
    with pytest.raises(SequenceError, match="mass_factor"):
        check_replay_inputs(scene, seq, _swap(TrialConditions(), mass_factor=-1.0))


def _turned_start(scene, seq, rotation):
    """``seq`` with its object held at the scene object's orientation turned by ``rotation`` (3, 3)
    in the object frame."""
    r = scene.object("obj").pose.rotation_matrix @ rotation
    traj = _swap(seq.object_trajectory, rotation_matrices=np.tile(r, (seq.num_frames, 1, 1)))
    return _swap(seq, object_trajectory=traj)


def _rz(deg):
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])


def _rx(deg):
    a = np.radians(deg)
    return np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])


@pytest.mark.parametrize(
    "object_id, accepted, rejected",
    [
        ("block", (90.0, 180.0, -90.0), (45.0, 30.0)),  # square footprint: 4-fold
        ("can", (73.0, 180.0, -121.0), ()),  # body of revolution: any turn
        ("mug", (), (90.0, 180.0)),  # the handle breaks the symmetry
    ],
)
def test_start_orientation_up_to_symmetry(object_id, accepted, rejected):
    scene = tabletop_scene(object_id, object_yaw=0.4, scene_id="checks")
    seq = static_hand_sequence(scene)
    for deg in accepted:
        check_replay_inputs(scene, _turned_start(scene, seq, _rz(deg)), TrialConditions())
    for deg in rejected:
        with pytest.raises(SequenceError, match=r"rotation_matrices\[0\].*equivalent"):
            check_replay_inputs(scene, _turned_start(scene, seq, _rz(deg)), TrialConditions())


def test_tilt_of_a_symmetric_object_is_rejected():
    scene = tabletop_scene("can", scene_id="checks")
    with pytest.raises(SequenceError, match=r"any turn about its axis"):
        check_replay_inputs(scene, _turned_start(scene, static_hand_sequence(scene), _rx(30.0) @ _rz(60.0)),
                            TrialConditions())


def test_symmetry_is_measured_on_the_mesh(tmp_path):
    from photohoi_bench.objects.symmetry import object_yaw_symmetry
    from photohoi_bench.sim.controls import write_box_mesh

    assert object_yaw_symmetry("mesh:" + write_box_mesh(tmp_path, (0.05, 0.05, 0.10))) == 4
    assert object_yaw_symmetry("mesh:" + write_box_mesh(tmp_path, (0.04, 0.06, 0.10))) == 2
    assert object_yaw_symmetry("can") == 0 and object_yaw_symmetry("mug") == 1
