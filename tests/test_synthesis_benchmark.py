"""The synthesis-time benchmark times each trial's synthesize call (tests assert behaviour, not timings)."""

from __future__ import annotations

import pytest

from photohoi_bench.protocol.spec import REAL_PHOTO_V1
from photohoi_bench.protocol.synthesis_benchmark import markdown, time_synthesis

pytest.importorskip("mujoco")


def test_first_trials_sample_every_object_before_the_next_index():
    specs = REAL_PHOTO_V1.first_trials(3, len(REAL_PHOTO_V1.objects) - 1)
    assert [(s.object_id, s.trial_index) for s in specs] == [
        (REAL_PHOTO_V1.objects[-1], 0), (REAL_PHOTO_V1.objects[0], 1), (REAL_PHOTO_V1.objects[1], 1)]


def test_times_one_synthesis_per_trial():
    times = time_synthesis("heuristic-grasp-v1", trials=2)
    assert times.trial_ids == tuple(s.trial_id for s in REAL_PHOTO_V1.first_trials(2))
    assert len(times.seconds) == 2 and all(t > 0 for t in times.seconds)
    assert list(times.warm) == [times.seconds[1]]  # the cold first call is reported apart
    assert "| heuristic-grasp-v1 | 1 |" in markdown([times])


def test_policy_methods_are_refused():
    with pytest.raises(ValueError, match="policy method"):
        time_synthesis("track-ref-v2", trials=1)
