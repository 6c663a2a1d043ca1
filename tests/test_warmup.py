"""Geometry warm-up: what a protocol run needs is listed exactly, built once, and then served from
the cache (or the package's shipped hulls) without any CoACD run or SDF computation in a trial."""

from __future__ import annotations

from pathlib import Path

import pytest

from photohoi_bench.core.cache import CACHE_ENV_VAR
from photohoi_bench.geometry import convex, sdf
from photohoi_bench.protocol import warmup
from photohoi_bench.protocol.spec import REAL_PHOTO_V1
from photohoi_bench.protocol.trial import true_scene
from photohoi_bench.recover.scene_files import load_scene


@pytest.fixture(autouse=True)
def _empty_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    cache = tmp_path / "cache"
    monkeypatch.setenv(CACHE_ENV_VAR, str(cache))
    return cache


def _no_coacd(*args, **kwargs):
    raise AssertionError("CoACD ran")


def test_tasks_cover_every_scene_object_and_the_true_scale() -> None:
    tasks = warmup.geometry_tasks("real-photo-v1", objects=["apple"], trials_per_object=2, methods=["heuristic-grasp-v1"])
    kinds = {t.kind for t in tasks}
    assert "method-sdf" not in kinds  # no PhotoHOI variant among the methods
    for i in range(2):
        spec = REAL_PHOTO_V1.trial_spec("apple", i)
        scene = load_scene(spec.scene_id)
        inter = scene.instruction(spec.instruction_id).task.interaction_object
        true = true_scene(scene, inter, spec.conditions)
        for o in true.objects:
            assert ("physics-hulls", o.object_id) in {(t.kind, t.obj.object_id) for t in tasks}
        scale = true.object(inter).pose.scale
        assert any(t.kind == "measure-sdf" and t.obj.pose.scale == scale for t in tasks)
    assert len({t.key for t in tasks}) == len(tasks)  # no duplicates
    with_photohoi = warmup.geometry_tasks("real-photo-v1", objects=["apple"], trials_per_object=1, methods=["photohoi-v1"])
    assert [t.obj.object_id for t in with_photohoi if t.kind == "method-sdf"] == ["apple"]


def test_shipped_hulls_cover_the_protocol_without_coacd(monkeypatch: pytest.MonkeyPatch) -> None:
    """A fresh machine (empty cache) runs no CoACD for any hull of the protocol: every one is shipped
    and matches its mesh and parameters (a CoACD version or setting change fails here: re-ship)."""
    monkeypatch.setattr(convex, "_run_coacd", _no_coacd)
    tasks = [t for t in warmup.geometry_tasks("real-photo-v1") if t.kind.endswith("-hulls")]
    assert {t.obj.object_id for t in tasks if t.kind == "physics-hulls"} == set(REAL_PHOTO_V1.objects)
    for t in tasks:
        warmup.build_task(t)


def test_warm_up_then_the_trial_reads_the_grid(monkeypatch: pytest.MonkeyPatch, _empty_cache: Path) -> None:
    from photohoi_bench.metrics import geometric

    tasks = [t for t in warmup.geometry_tasks("real-photo-v1", objects=["apple"], trials_per_object=1) if t.kind == "measure-sdf"]
    report = warmup.warm_up(tasks, workers=0, progress=False)
    assert report.tasks == 1 and report.new_entries == 1
    assert len(list((_empty_cache / "sdf").glob("*.npz"))) == 1

    def boom(*a, **k):
        raise AssertionError("the SDF was recomputed inside the trial")

    monkeypatch.setattr(sdf, "compute_sdf", boom)
    monkeypatch.setattr(geometric, "_PREPARED", {})  # as in a fresh trial worker
    spec = REAL_PHOTO_V1.trial_spec("apple", 0)
    scene = load_scene(spec.scene_id)
    inter = scene.instruction(spec.instruction_id).task.interaction_object
    prepared = geometric.prepare_scene_object(true_scene(scene, inter, spec.conditions).object(inter))
    assert prepared.sdf.values.min() < 0
    again = warmup.warm_up(tasks, workers=0, progress=False)  # a second warm-up only reads
    assert again.new_entries == 0


def test_a_failing_task_is_left_to_the_trial(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(task):
        raise RuntimeError("no")

    monkeypatch.setattr(warmup, "build_task", fail)
    tasks = warmup.geometry_tasks("real-photo-v1", objects=["apple"], trials_per_object=1)[:2]
    report = warmup.warm_up(tasks, workers=0, progress=False)
    assert report.tasks == 2 and report.task_seconds == ()


def test_run_warms_the_geometry_of_its_trials_before_the_first(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """``run(warm_geometry=True)`` (what the ``run`` command passes) hands the warm-up exactly the
    geometry of the trials it is about to run, before any trial starts."""
    from photohoi_bench.protocol import runner

    calls: list = []
    monkeypatch.setattr(warmup, "warm_up", lambda tasks, **kw: calls.append([t.key for t in tasks]))
    monkeypatch.setattr(runner, "_execute", lambda *a, **kw: calls.append("trials"))
    runner.run("real-photo-v1", ["heuristic-grasp-v1"], objects=["apple"], trials_per_object=1, workers=0,
               db=tmp_path / "r.sqlite", out_dir=tmp_path / "runs", progress=False, warm_geometry=True)
    expected = [t.key for t in warmup.geometry_tasks("real-photo-v1", objects=["apple"], trials_per_object=1,
                                                      methods=["heuristic-grasp-v1"])]
    assert calls == [expected, "trials"]
