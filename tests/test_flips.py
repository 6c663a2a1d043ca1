"""Verdict-flip tooling (protocol/flips.py): the majority verdict and the hull re-ordering."""

import numpy as np
import pytest

from photohoi_bench.protocol.flips import majority_verdict, reversed_hull_order


def test_majority_verdict():
    assert majority_verdict([(True, False), (True, True), (False, False)]) == (True, False)
    assert majority_verdict([(False, True)]) == (False, True)
    with pytest.raises(ValueError):
        majority_verdict([(True, True), (False, False)])


def test_reversed_hull_order_is_the_same_solid():
    from photohoi_bench.sim import SimConfig, scene_model

    args = ("obj", "can", {}, np.eye(3), np.zeros(3), 1.0, 1.0, SimConfig())
    base = scene_model.body_spec(*args)
    with reversed_hull_order():
        turned = scene_model.body_spec(*args)
    assert len(turned.hull_vertices) == len(base.hull_vertices)
    for v, f, v2, f2 in zip(base.hull_vertices[::-1], base.hull_faces[::-1], turned.hull_vertices, turned.hull_faces):
        assert np.array_equal(v[::-1], v2)
        # the same triangles (vertex positions), in another order
        assert sorted(map(tuple, np.round(v[f].reshape(len(f), -1), 12))) == sorted(map(tuple, np.round(v2[f2].reshape(len(f2), -1), 12)))
    assert scene_model.body_spec.__name__ == "body_spec"  # restored after the block


def test_mujoco_replay_is_the_same_under_reversed_hull_order():
    """MuJoCo builds every body from the hulls' canonical order (sim.scene_model.ordered_hulls):
    the same hulls in reverse order give the same model, so the replay is identical, not just
    its verdict (before judge-v2.1, 2 of 37 verdicts flipped under this perturbation)."""
    from photohoi_bench.sim import replay
    from photohoi_bench.sim.controls import control_scene, scripted_grasp_and_carry

    scene = control_scene("bottle")
    seq = scripted_grasp_and_carry(scene, "obj", np.array([0.3, 0.0, 0.75]), obstacle_id="obstacle")
    base = replay(scene, seq)
    with reversed_hull_order():
        turned = replay(scene, seq)
    assert base.first_event("lift_off") is not None
    np.testing.assert_array_equal(turned.object_positions, base.object_positions)
    np.testing.assert_array_equal(turned.finger_qpos, base.finger_qpos)


def test_flip_rate_upper_bound_is_clopper_pearson():
    from photohoi_bench.protocol.flips import flip_rate_upper_bound

    # 0 of n: the exact one-sided bound is 1 - 0.05 ** (1 / n) (the "rule of three" ~ 3 / n)
    for n in (74, 300):
        assert abs(flip_rate_upper_bound(0, n) - (1 - 0.05 ** (1 / n))) < 1e-9
    assert flip_rate_upper_bound(0, 300) < 0.01 < flip_rate_upper_bound(0, 200)
    assert flip_rate_upper_bound(2, 111) > 2 / 111
    assert flip_rate_upper_bound(0, 0) == 1.0


def test_measure_flips_refuses_unknown_perturbations():
    from photohoi_bench.protocol.flips import measure_flips

    with pytest.raises(ValueError, match="perturbations"):
        measure_flips(("heuristic-grasp-v1",), trials=1, perturbations=("pose_1mm",))
    with pytest.raises(ValueError, match="perturbations"):
        measure_flips(("heuristic-grasp-v1",), trials=1, perturbations=())


def test_flip_table_marks_a_perturbation_left_out():
    from photohoi_bench.protocol.flips import FlipReport, TrialFlips

    rows = [TrialFlips("t/0", "m", (True, False), "", {"pose_1um": [(True, False), (False, False)]})]
    md = FlipReport(("m",), 1, 0, rows, 1.0, ("pose_1um",)).markdown()
    line = next(ln for ln in md.splitlines() if ln.startswith("| m |"))
    assert "| 1 / 2 | not run |" in line and "50.0%" in line
    assert "hull" not in md.splitlines()[0].split("Perturbations:")[1]


def test_every_report_quotes_its_judges_measured_flip_rate():
    from photohoi_bench.protocol.flips import MEASURED_FLIP_RATES, flip_rate_text
    from photohoi_bench.report.build import _meta_rows
    from photohoi_bench.sim.grip import JUDGE_VERSION

    assert JUDGE_VERSION in MEASURED_FLIP_RATES  # a judge change re-measures its flips
    from pathlib import Path

    assert set(MEASURED_FLIP_RATES[JUDGE_VERSION]) == {"kinematic", "policy"}
    for flips, replays, _, report in MEASURED_FLIP_RATES[JUDGE_VERSION].values():
        assert 0 <= flips <= replays and report.startswith("reports/calibration/")
        assert (Path(__file__).resolve().parents[1] / report).is_file()
    text = flip_rate_text("judge-v2.1")
    assert "kinematic methods 6 / 1040" in text and "0.6 %" in text and "1.1 %" in text
    assert "policy methods 5 / 152" in text and "3.3 %" in text and "6.8 %" in text
    assert flip_rate_text("judge-v0") == "not measured for judge-v0"
    import pandas as pd

    rows = dict(_meta_rows(pd.DataFrame({"method": ["m"]}), {"config": {"judge_version": "judge-v2.1"}}))
    assert rows["verdict flips"] == flip_rate_text("judge-v2.1")


def _still_method(starts: list | None = None):
    """A policy method whose policy holds the hand at its home pose; ``starts`` collects, per
    episode, where the interaction object was when the episode began."""
    from photohoi_bench.methods.policy import PolicyMethod, make_action

    starts = [] if starts is None else starts

    class Still:
        hand_start, duration_s, trajectory, phases = None, 0.5, None, ()

        def reset(self):
            starts.append(None)

        def __call__(self, ts):
            o = ts.observation
            if starts and starts[-1] is None:
                starts[-1] = o["object_pos"].copy()  # the object where this episode found it
            return make_action(o["wrist_pos"], o["wrist_quat"], o["finger_qpos"], 0.0)

    class StillMethod(PolicyMethod):
        name = "still-policy"

        def make_policy(self, scene, task, trajectory, *, seed):
            return Still()

    return StillMethod()


def test_a_policy_method_acts_again_in_each_perturbed_scene():
    """A policy's perturbed verdicts come from new closed-loop episodes in the moved scene, not
    from an open-loop replay of its recorded commands (which judges another controller)."""
    import numpy as np

    from photohoi_bench.protocol.flips import POSE_PERTURBATION_M, POSE_REPEATS, _perturbed_verdicts
    from photohoi_bench.protocol.spec import REAL_PHOTO_V1
    from photohoi_bench.protocol.trial import execute_trial

    starts: list = []
    spec = REAL_PHOTO_V1.spec_for("real-photo-v1/block/003")
    out = execute_trial(spec, method=_still_method(starts), sim_displacement=False, verdict="single")
    assert out.policy is not None and out.replay is not None and len(starts) == 1
    verdicts = _perturbed_verdicts(out, spec, 0, ("pose_1um",))
    assert len(starts) == 1 + POSE_REPEATS  # one new episode per perturbed scene
    assert verdicts["pose_1um"] == [(bool(out.evaluation.tsr), bool(out.evaluation.scr))] * POSE_REPEATS
    for moved in starts[1:]:
        shift = np.linalg.norm(moved - starts[0])
        assert 0.5 * POSE_PERTURBATION_M < shift < 2 * POSE_PERTURBATION_M
