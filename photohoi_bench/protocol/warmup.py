"""Geometry warm-up: build the derived geometry a protocol run needs once, in parallel, before its
first trial, instead of inside the trials (where a cold cache stalls every worker on the same
CoACD run and the progress bar shows "success 0 %" for minutes).

What a trial needs (each through the very function the trial calls, so the cache keys match):

- ``physics-hulls``: the CoACD hulls of every scene object's canonical mesh with the physics'
  settings (:func:`photohoi_bench.protocol.trial._canonical_hulls`; the same key serves the
  simulator, the judge and the methods' ``motion.canonical_hulls``);
- ``planner-hulls``: the planner's coarser hulls of every receptacle in the scene
  (:func:`photohoi_bench.plan.collision._canonical_hulls`);
- ``measure-sdf``: the SDF grid of the interaction object at its TRUE scale (scene scale x the
  trial's scale factor: one of the protocol's ``scale_factors``), for IV/ID/CR/SP and the judge
  (:func:`photohoi_bench.metrics.geometric.prepare_scene_object`);
- ``method-sdf``: the canonical-mesh SDF grid of PhotoHOI's optimiser (only when a PhotoHOI
  variant runs; :func:`photohoi_bench.methods.photohoi.method._canonical_sdf`).

Entries live in the disk cache (:mod:`photohoi_bench.core.cache`, docs/caches.md), keyed by the
mesh's content hash and every parameter, so a warm-up never makes a trial see stale geometry:
it only moves the same computation earlier. Tasks already cached cost a file read.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

from photohoi_bench.core.cache import resolve_cache_dir
from photohoi_bench.core.types import SceneObject

logger = logging.getLogger(__name__)

__all__ = ["GEOMETRY_KINDS", "GeometryTask", "WarmupReport", "build_task", "geometry_tasks", "ship_hulls", "warm_up"]

GEOMETRY_KINDS = ("physics-hulls", "planner-hulls", "measure-sdf", "method-sdf")
#: the cache sub-folders whose new entries a warm-up counts
_CACHE_KINDS = ("coacd", "sdf")
#: methods defined here read the canonical-mesh SDF (``method-sdf``)
_PHOTOHOI_MODULE = "photohoi_bench.methods.photohoi"


@dataclass(frozen=True)
class GeometryTask:
    """One cache entry to build: ``kind`` (one of :data:`GEOMETRY_KINDS`) of ``obj`` (a scene
    object whose ``pose.scale`` is the scale the trial uses; canonical kinds ignore it)."""

    kind: str
    obj: SceneObject

    @property
    def key(self) -> tuple:
        scale = float(self.obj.pose.scale) if self.kind == "measure-sdf" else 1.0
        return (self.kind, self.obj.object_id, tuple(sorted((self.obj.params or {}).items())), scale)

    @property
    def label(self) -> str:
        k = self.key
        return f"{k[0]} {k[1]}" + (f" x{k[3]:.4g}" if k[0] == "measure-sdf" else "")


@dataclass(frozen=True)
class WarmupReport:
    """What a warm-up did: tasks run, cache entries written, wall seconds, per-task CPU seconds."""

    tasks: int
    new_entries: int
    seconds: float
    task_seconds: tuple[tuple[str, float], ...]

    def to_dict(self) -> dict:
        return {"tasks": self.tasks, "new_entries": self.new_entries, "seconds": round(self.seconds, 2),
                "task_seconds": {k: round(v, 2) for k, v in self.task_seconds}}


def _uses_method_sdf(methods: Iterable[str]) -> bool:
    """Whether one of ``methods`` is a PhotoHOI variant (its optimiser reads the canonical SDF)."""
    from photohoi_bench.methods.registry import METHODS

    return any(getattr(METHODS.get(m), "__module__", "").startswith(_PHOTOHOI_MODULE) for m in methods)


def geometry_tasks(protocol: str, *, objects: Sequence[str] | None = None, trials_per_object: int | None = None,
                   methods: Sequence[str] = ()) -> list[GeometryTask]:
    """The distinct geometry the trials of ``protocol`` (restricted to ``objects`` and
    ``trials_per_object``, as :func:`photohoi_bench.protocol.runner.run` takes them) need,
    most expensive kinds first."""
    from photohoi_bench.objects import get_object
    from photohoi_bench.protocol.spec import get_protocol
    from photohoi_bench.protocol.trial import true_scene
    from photohoi_bench.recover.scene_files import load_scene

    proto = get_protocol(protocol)
    objs = tuple(objects) if objects else proto.objects
    method_sdf = _uses_method_sdf(methods)
    tasks: dict[tuple, GeometryTask] = {}

    def add(kind: str, obj: SceneObject) -> None:
        t = GeometryTask(kind, obj)
        tasks.setdefault(t.key, t)

    scenes: dict = {}
    for spec in proto.trial_specs(trials_per_object, objects=objs):
        scene = scenes.get(spec.scene_id)
        if scene is None:
            scene = scenes[spec.scene_id] = load_scene(spec.scene_id, proto.scenes_dir)
        inter = scene.instruction(spec.instruction_id).task.interaction_object
        true = true_scene(scene, inter, spec.conditions)
        for o in true.objects:
            add("physics-hulls", o)
            if get_object(o.object_id).receptacle:
                add("planner-hulls", o)
        add("measure-sdf", true.object(inter))
        if method_sdf:
            add("method-sdf", true.object(inter))
    order = {k: i for i, k in enumerate(("measure-sdf", "physics-hulls", "method-sdf", "planner-hulls"))}
    return sorted(tasks.values(), key=lambda t: (order[t.kind], t.key))


def build_task(task: GeometryTask) -> tuple[str, float]:
    """Build (or load) one task's cache entry through the trial's own function; (label, CPU
    seconds of this process: wall seconds mislead on a shared machine)."""
    t0 = time.process_time()
    o = task.obj
    params_key = tuple(sorted((o.params or {}).items()))
    if task.kind == "physics-hulls":
        from photohoi_bench.protocol.trial import _canonical_hulls

        _canonical_hulls(o.object_id, params_key)
    elif task.kind == "planner-hulls":
        from photohoi_bench.plan.collision import _canonical_hulls as planner_hulls

        planner_hulls(o.object_id, params_key, None)
    elif task.kind == "measure-sdf":
        from photohoi_bench.metrics.geometric import prepare_scene_object

        prepare_scene_object(o)
    elif task.kind == "method-sdf":
        from photohoi_bench.methods.photohoi.method import _canonical_sdf

        _canonical_sdf(o.object_id, params_key)
    else:
        raise ValueError(f"unknown geometry kind {task.kind!r} (expected one of {GEOMETRY_KINDS})")
    return task.label, time.process_time() - t0


def _count_entries(cache_dir) -> int:
    root = resolve_cache_dir(cache_dir)
    return sum(1 for k in _CACHE_KINDS if (root / k).is_dir() for _ in (root / k).glob("*.npz"))


def _init_worker() -> None:
    from photohoi_bench.protocol.executors import WORKER_THREAD_ENV

    os.environ.update(WORKER_THREAD_ENV)
    try:
        import coacd

        coacd.set_log_level("off")
    except ImportError:  # pragma: no cover - coacd is a core dependency
        pass


def warm_up(tasks: Sequence[GeometryTask], *, workers: int = 2, progress: bool = True) -> WarmupReport:
    """Build every task's cache entry (``workers`` processes; 0: in this process), with a tqdm
    bar on stderr. A task that fails is logged and left to the trial, which records the failure
    in its own category as before."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    before = _count_entries(None)
    times: list[tuple[str, float]] = []
    with tqdm(total=len(tasks), desc="geometry (hulls, SDF grids)", unit="item", file=sys.stderr,
              disable=not progress or not tasks, dynamic_ncols=True) as bar:
        if workers <= 0 or len(tasks) <= 1:
            for t in tasks:
                try:
                    times.append(build_task(t))
                except Exception as exc:  # noqa: BLE001 - the trial records it
                    logger.warning("warm-up: %s failed (%s); the trials will retry it", t.label, exc)
                bar.update(1)
        else:
            import multiprocessing as mp

            with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=mp.get_context("spawn"),
                                     initializer=_init_worker) as pool:
                futures = {pool.submit(build_task, t): t for t in tasks}
                for fut in as_completed(futures):
                    try:
                        times.append(fut.result())
                    except Exception as exc:  # noqa: BLE001 - the trial records it
                        logger.warning("warm-up: %s failed (%s); the trials will retry it", futures[fut].label, exc)
                    bar.update(1)
    report = WarmupReport(tasks=len(tasks), new_entries=_count_entries(None) - before,
                          seconds=time.perf_counter() - t0, task_seconds=tuple(sorted(times, key=lambda x: -x[1])))
    logger.info("warm-up: %d geometry items (%d new cache entries) in %.1f s", report.tasks, report.new_entries, report.seconds)
    return report


def ship_hulls(protocol: str = "real-photo-v1", *, workers: int = 2) -> list[str]:
    """Build the protocol's hull tasks in an empty cache and copy the entries into the package's
    :data:`~photohoi_bench.geometry.convex.SHIPPED_HULLS_DIR`; returns the file names."""
    import shutil
    import tempfile

    from photohoi_bench.core.cache import CACHE_ENV_VAR
    from photohoi_bench.geometry.convex import SHIPPED_HULLS_DIR

    tasks = [t for t in geometry_tasks(protocol) if t.kind.endswith("-hulls")]
    with tempfile.TemporaryDirectory(prefix="photohoi-ship-") as tmp:
        old = os.environ.get(CACHE_ENV_VAR)
        os.environ[CACHE_ENV_VAR] = tmp  # spawned workers inherit it
        try:
            warm_up(tasks, workers=workers)
        finally:
            if old is None:
                os.environ.pop(CACHE_ENV_VAR, None)
            else:
                os.environ[CACHE_ENV_VAR] = old
        names = []
        for f in sorted((resolve_cache_dir(tmp) / "coacd").glob("*.npz")):
            shutil.copy2(f, SHIPPED_HULLS_DIR / f.name)
            names.append(f.name)
    return names


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m photohoi_bench.protocol.warmup``: build a protocol's geometry into the cache."""
    import argparse
    import json

    parser = argparse.ArgumentParser(prog="python -m photohoi_bench.protocol.warmup", description=__doc__.splitlines()[0])
    parser.add_argument("--protocol", default="real-photo-v1", help="protocol id (default real-photo-v1)")
    parser.add_argument("--objects", default=None, help="comma-separated subset of the protocol's objects (default all)")
    parser.add_argument("--trials-per-object", type=int, default=None, help="trials per object (default: the protocol's)")
    parser.add_argument("--methods", default=None, help="comma-separated method ids (default every registered method)")
    parser.add_argument("--kinds", default=",".join(GEOMETRY_KINDS), help=f"which geometry (default {','.join(GEOMETRY_KINDS)})")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2; 0: this process)")
    parser.add_argument("--ship", action="store_true", help="rebuild the package's shipped hulls (maintainers)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr)
    if args.ship:
        names = ship_hulls(args.protocol, workers=args.workers)
        sys.stdout.write(json.dumps({"shipped": len(names)}) + "\n")
        return 0
    from photohoi_bench.methods.registry import METHODS

    kinds = {k for k in args.kinds.split(",") if k}
    bad = kinds - set(GEOMETRY_KINDS)
    if bad:
        parser.error(f"--kinds: unknown {sorted(bad)} (known: {', '.join(GEOMETRY_KINDS)})")
    methods = [m for m in args.methods.split(",") if m] if args.methods else METHODS.names()
    objects = [o for o in args.objects.split(",") if o] if args.objects else None
    tasks = [t for t in geometry_tasks(args.protocol, objects=objects, trials_per_object=args.trials_per_object, methods=methods)
             if t.kind in kinds]
    report = warm_up(tasks, workers=args.workers)
    sys.stdout.write(json.dumps(report.to_dict(), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
