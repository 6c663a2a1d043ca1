"""Per-trial synthesis time of a PhotoHOI version, by stage (issue 19: median <= 1 s on 2 cores).

``python -m photohoi_bench.methods.photohoi.benchmark [--method photohoi-v4] [--trials 20]``
prints one line per trial and the summary: median / p90 wall time of the protocol stages before
synthesis (recover, parse, support refinement, plan) and of ``method.synthesize``, split into
its parts. The trials are the protocol's (``real-photo-v1``): for each object in order, the
first trial index from ``--index`` on whose plan succeeds (the planner fails some trials, which
then have no synthesis), so the 20 default trials are one per object.

How it is timed: one process, torch and BLAS on one thread as in the protocol's workers
(``protocol.executors.WORKER_THREAD_ENV``; BLAS reads it when it loads, so the script re-runs
itself under it where it is not set: with BLAS on two threads the wall time reads ~5 % low).
Every trial is synthesised once untimed first (imports,
weights, the per-object caches a long run has warm: SDF grids, CoACD hulls), then timed after
clearing the caches keyed by the trial's recovered scale (which a long run misses on every
trial). The parts are inclusive wall times of the functions named (patched with timers here,
for this process only); ``priors`` is what the candidate generation spends outside the named
parts (the networks' forward passes and the tensor set-up). Wall time on a machine shared with
other work is inflated: the CPU time of the synthesis (``cpu``) is printed beside it.

A benchmark script, not a test: it asserts nothing. It imports the protocol (a later stage)
inside its functions only, to build the protocol's own trials.
"""

from __future__ import annotations

import argparse
import functools
import logging
import os
import sys
import time
from collections import defaultdict

import numpy as np

logger = logging.getLogger(__name__)

#: (module, attribute, label): the parts of synthesis timed (inclusive)
TIMED_PARTS = (
    ("photohoi_bench.methods.photohoi.method", "path_feasibility", "path_setup"),
    ("photohoi_bench.methods.photohoi.method", "object_inputs", "object_inputs"),
    ("photohoi_bench.methods.photohoi.method", "power_placements", "power_placements"),
    ("photohoi_bench.methods.photohoi.method", "optimise_grasp", "optimise_grasp"),
    ("photohoi_bench.methods.photohoi.method", "complete_contact_batch", "complete_contact"),
    ("photohoi_bench.methods.photohoi.closure", "closures", "closure"),
    ("photohoi_bench.methods.photohoi.method", "compose_sequence", "compose_sequence"),
    ("photohoi_bench.methods.motion", "plan_approach", "plan_approach"),
    ("photohoi_bench.methods.motion", "touch_fractions", "touch_fractions"),
)
#: the part whose return value (the ``feasible`` test) is timed when called
FEASIBLE_PART = "feasible"
PROTOCOL_STAGES = ("recover", "parse", "support", "plan")
PERCENTILE = 90


class _Timers:
    """Accumulates inclusive wall seconds per label for the current trial."""

    def __init__(self) -> None:
        self.current: dict[str, float] = defaultdict(float)

    def wrap(self, fn, label: str):
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                out = fn(*args, **kwargs)
            finally:
                self.current[label] += time.perf_counter() - t
            if label == "path_setup" and callable(out):
                return self.wrap(out, FEASIBLE_PART)
            return out

        timed.cache_clear = getattr(fn, "cache_clear", None)
        return timed

    def take(self) -> dict[str, float]:
        out, self.current = dict(self.current), defaultdict(float)
        return out


def _install(timers: _Timers) -> list:
    import importlib

    undo = []
    for module, attr, label in TIMED_PARTS:
        mod = importlib.import_module(module)
        fn = getattr(mod, attr)
        undo.append((mod, attr, fn))
        setattr(mod, attr, timers.wrap(fn, label))
    return undo


def _scale_keyed_caches() -> list:
    """The caches whose key holds the trial's recovered scale (missed on every protocol trial)."""
    from photohoi_bench.methods.photohoi import method

    return [method.object_inputs]


def trial_inputs(spec) -> tuple:
    """(refined scene, task, trajectory, {stage: seconds}) of one protocol trial as a method
    receives them (the recover, parse, support and plan stages of ``protocol.trial``).

    Raises:
        PlanningError: the trial's plan fails (no method synthesises there).
    """
    from photohoi_bench.parse import parse_instruction
    from photohoi_bench.plan.planner import PlanConfig, plan_task
    from photohoi_bench.protocol.trial import method_scene, true_scene
    from photohoi_bench.recover.scene_files import load_scene
    from photohoi_bench.recover.support import optimize_support_contact

    t = [time.perf_counter()]
    recovered = load_scene(spec.scene_id)
    truth = recovered.instruction(spec.instruction_id)
    true = true_scene(recovered, truth.task.interaction_object, spec.conditions)
    seen = method_scene(true, truth.task.interaction_object, spec.conditions)
    t.append(time.perf_counter())
    task = parse_instruction(truth.text, seen)
    t.append(time.perf_counter())
    refined, _ = optimize_support_contact(seen)
    t.append(time.perf_counter())
    plan = plan_task(refined, task, PlanConfig(seed=int(spec.conditions.sampler_seed)))
    t.append(time.perf_counter())
    return refined, task, plan.trajectory, {s: t[i + 1] - t[i] for i, s in enumerate(PROTOCOL_STAGES)}


def protocol_inputs(trials: int, start_index: int = 0, protocol_id: str = "real-photo-v1", max_tries: int = 5):
    """[(trial_id, refined scene, task, trajectory, seed, {stage: seconds})]: the first trial
    from ``start_index`` on (at most ``max_tries``) whose plan succeeds, per object in order."""
    from photohoi_bench.core.errors import PlanningError
    from photohoi_bench.protocol.spec import get_protocol

    protocol = get_protocol(protocol_id)
    out = []
    for obj in protocol.objects[:trials]:
        for index in range(start_index, start_index + max_tries):
            spec = protocol.trial_spec(obj, index)
            try:
                refined, task, trajectory, stages = trial_inputs(spec)
            except PlanningError as exc:
                logger.info("%s: plan failed (%s), next trial", spec.trial_id, exc.reason)
                continue
            out.append((spec.trial_id, refined, task, trajectory, int(spec.conditions.sampler_seed), stages))
            break
    return out


def _summary(values) -> str:
    v = np.asarray(values, dtype=np.float64)
    return f"median {np.median(v):6.3f} s  p90 {np.percentile(v, PERCENTILE):6.3f} s"


def benchmark(method_name: str = "photohoi-v4", trials: int = 20, start_index: int = 0) -> dict:
    """{"trials": [...per trial: id, stage seconds, synthesis wall/cpu, parts], "median_s", "p90_s", ...}."""
    import torch

    from photohoi_bench.methods.contract import get_method

    torch.set_num_threads(1)
    inputs = protocol_inputs(trials, start_index)
    method = get_method(method_name)
    timers = _Timers()
    undo = _install(timers)
    rows = []
    try:
        for trial_id, scene, task, trajectory, seed, stages in inputs:
            method.synthesize(scene, task, trajectory, seed=seed)  # untimed warm-up (module docstring)
            for cache in _scale_keyed_caches():
                cache.cache_clear()
            timers.take()
            t, c = time.perf_counter(), time.process_time()
            method.synthesize(scene, task, trajectory, seed=seed)
            wall, cpu = time.perf_counter() - t, time.process_time() - c
            parts = timers.take()
            rows.append({"trial_id": trial_id, "stages": stages, "synthesis_s": wall, "cpu_s": cpu, "parts": parts})
            logger.info("%-28s synthesis %6.3f s (cpu %6.3f)  %s", trial_id, wall, cpu,
                        " ".join(f"{k}={v:.3f}" for k, v in parts.items()))
    finally:
        for mod, attr, fn in undo:
            setattr(mod, attr, fn)
    synth = [r["synthesis_s"] for r in rows]
    return {"method": method_name, "n": len(rows), "rows": rows,
            "median_s": float(np.median(synth)), "p90_s": float(np.percentile(synth, PERCENTILE)),
            "cpu_median_s": float(np.median([r["cpu_s"] for r in rows]))}


def _parts_table(rows) -> list[tuple[str, list[float]]]:
    """(label, per-trial seconds) of every part, with the derived exclusive remainders."""
    get = lambda r, k: r["parts"].get(k, 0.0)
    derived = {
        "priors, depth, set-up": lambda r: (r["synthesis_s"] - get(r, "path_setup") - get(r, FEASIBLE_PART)
                                                 - get(r, "compose_sequence") - get(r, "object_inputs")
                                                 - get(r, "power_placements") - get(r, "optimise_grasp")
                                                 - get(r, "complete_contact") - get(r, "closure")),
        "compose: rest": lambda r: get(r, "compose_sequence") - get(r, "plan_approach") - get(r, "touch_fractions"),
    }
    labels = ["path_setup", "object_inputs", "power_placements", "optimise_grasp", "complete_contact", "closure",
              FEASIBLE_PART, "compose_sequence", "plan_approach", "touch_fractions"]
    out = [(k, [get(r, k) for r in rows]) for k in labels]
    out += [(k, [f(r) for r in rows]) for k, f in derived.items()]
    return out


def _under_worker_threads(argv: list[str]) -> None:
    """Re-run this script with the protocol workers' thread environment unless it is set."""
    from photohoi_bench.protocol.executors import WORKER_THREAD_ENV

    if all(os.environ.get(k) == v for k, v in WORKER_THREAD_ENV.items()):
        return
    os.execve(sys.executable, [sys.executable, "-m", __spec__.name, *argv], {**os.environ, **WORKER_THREAD_ENV})


def main(argv=None) -> None:  # pragma: no cover - a benchmark script
    argv = sys.argv[1:] if argv is None else list(argv)
    _under_worker_threads(argv)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--method", default="photohoi-v4")
    p.add_argument("--trials", type=int, default=20, help="objects (one trial each, in protocol order)")
    p.add_argument("--index", type=int, default=0, help="the first trial index tried per object")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    logger.setLevel(logging.INFO)  # this script's per-trial lines, not every stage's log
    res = benchmark(args.method, args.trials, args.index)
    rows = res["rows"]
    total = np.median([r["synthesis_s"] for r in rows])
    logger.info("\n%s: %d trials, one process, torch and BLAS on 1 thread", res["method"], res["n"])
    for s in PROTOCOL_STAGES:
        logger.info("  %-28s %s", s, _summary([r["stages"][s] for r in rows]))
    logger.info("  %-28s %s   (cpu median %.3f s)", "synthesis", _summary([r["synthesis_s"] for r in rows]), res["cpu_median_s"])
    for label, vals in _parts_table(rows):
        share = 100.0 * float(np.median(vals)) / total if total > 0 else 0.0
        logger.info("    %-26s %s  (%4.1f %% of the median synthesis)", label, _summary(vals), share)

if __name__ == "__main__":  # pragma: no cover
    main()
