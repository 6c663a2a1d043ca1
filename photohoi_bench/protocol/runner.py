"""The protocol runner: every (method, trial) of a protocol through an executor into the store.

:func:`run` creates a run (or resumes one), derives the trial specs (:mod:`.spec`), skips the
(method, trial) pairs the store already holds, sends the rest to the executor
(:mod:`.executors`: a local process pool or Ray tasks) and stores each result in its own
transaction as it arrives (:mod:`.store`), with a tqdm progress bar and ETA on stderr.

Crash safety: a ``kill -9`` at any moment loses at most the trials in flight (their results
were not committed) and never duplicates one (the primary key); ``run(resume=RUN_ID)`` runs
exactly the missing ones, with the run's stored configuration, and since every trial's result
is a pure function of its spec, the final table equals that of an uninterrupted run (all
columns but ``duration_s``).

``python -m photohoi_bench.protocol.runner --protocol real-photo-v1 --methods heuristic-grasp-v1
--trials-per-object 2 --workers 2 --db out/runs/results.sqlite`` runs it without the CLI (the
tests kill that process).
"""

from __future__ import annotations

import logging
import os
import platform
import secrets
import sqlite3
import sys
import time
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.provenance import git_commit
from photohoi_bench.protocol.executors import DEFAULT_MAX_TRIALS_PER_WORKER, EXECUTORS, make_executor
from photohoi_bench.protocol.spec import get_protocol
from photohoi_bench.protocol.store import DEFAULT_DB_PATH, ResultsStore, judge_version, verdict_rule
from photohoi_bench.protocol.trial import DEFAULT_TRIAL_TIMEOUT_S
from photohoi_bench.protocol.worker import RECORD_MODES, JobResult, TrialJob, run_job

logger = logging.getLogger(__name__)

__all__ = ["DEFAULT_OUT_DIR", "DEFAULT_WORKERS", "collect_versions", "git_commit", "new_run_id", "run"]

DEFAULT_OUT_DIR = "out/runs"
DEFAULT_WORKERS = 2
DEFAULT_PROTOCOL = "real-photo-v1"


def new_run_id(protocol: str) -> str:
    """``<protocol>-<UTC yyyymmdd-HHMMSS>-<4 hex>`` (the suffix keeps concurrent starts apart)."""
    return f"{protocol}-{datetime.now(timezone.utc):%Y%m%d-%H%M%S}-{secrets.token_hex(2)}"


def collect_versions() -> dict:
    """Versions of what the results depend on."""
    from importlib import metadata

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("photohoi-bench", "numpy", "torch", "mujoco", "scipy", "trimesh", "coacd", "python-fcl", "ray"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def _check_methods(methods: Sequence[str]) -> tuple[str, ...]:
    from photohoi_bench.methods.registry import METHODS

    if not methods:
        raise SchemaError("methods: give at least one method (photohoi-bench ls methods)")
    for m in methods:
        METHODS.get(m)  # did-you-mean RegistryError for an unknown one, before any work
    if len(set(methods)) != len(methods):
        raise SchemaError(f"methods: duplicates in {list(methods)}")
    return tuple(methods)


def run(
    protocol: str | None = None,
    methods: Sequence[str] | None = None,
    *,
    trials_per_object: int | None = None,
    objects: Sequence[str] | None = None,
    workers: int = DEFAULT_WORKERS,
    executor: str = "local",
    address: str | None = None,
    record: str = "failures",
    resume: str | None = None,
    db: str | os.PathLike = DEFAULT_DB_PATH,
    out_dir: str | os.PathLike = DEFAULT_OUT_DIR,
    recorder: Callable | None = None,
    timeout_s: float | None = DEFAULT_TRIAL_TIMEOUT_S,
    run_id: str | None = None,
    progress: bool = True,
    max_trials_per_worker: int = DEFAULT_MAX_TRIALS_PER_WORKER,
    warm_geometry: bool = False,
    verdict: str | None = None,
) -> str:
    """Run (or resume) a protocol; returns the run id.

    Args:
        protocol: protocol id (default ``real-photo-v1``; on resume: the run's).
        methods: registered method ids (on resume: default the run's; a subset of them runs only
            those methods' missing trials, and the run stays incomplete until the others finish).
        trials_per_object: trials per object (default: the protocol's 100; on resume: the run's).
        objects: a subset of the protocol's objects (default all; on resume: the run's).
        workers: local worker processes (0: in this process, serially).
        executor: ``local`` or ``ray``.
        address: the Ray cluster (``ray`` executor; None: a local cluster).
        record: ``failures`` | ``all`` | ``none``: which trials save their artefacts.
        resume: an existing run id: run its missing trials only.
        db: the SQLite store.
        out_dir: runs folder; a run's artefacts go to ``<out_dir>/<run_id>/``.
        recorder: ``recorder(scene, sequence, replay, evaluation, path)`` writes a trial's
            ``.rrd`` (the CLI passes ``viz.trial_log.write_trial_recording``); picklable.
        timeout_s: per-trial wall-clock limit.
        run_id: the id of a new run (default :func:`new_run_id`).
        progress: show the tqdm bar on stderr.
        max_trials_per_worker: a local worker is replaced after this many trials (0: never); it
            bounds the workers' memory and does not change any result.
        warm_geometry: build the hulls and SDF grids the remaining trials need once, in
            parallel, before the first trial (:mod:`photohoi_bench.protocol.warmup`; cached on
            disk; the `run` command turns it on). Off by default: a warm cache still spawns the pool.
        verdict: the verdict rule of every trial (``protocol.trial.VERDICT_RULES``; default
            ``DEFAULT_VERDICT``, "auto": by kind of method; on resume: the run's, "single" for a run
            stored without one).
    """
    from photohoi_bench.protocol.trial import DEFAULT_VERDICT, VERDICT_RULES

    verdict = verdict or DEFAULT_VERDICT
    if verdict not in VERDICT_RULES:
        raise SchemaError(f"verdict: {verdict!r} is not one of {VERDICT_RULES}")
    if executor not in EXECUTORS:
        raise SchemaError(f"executor: {executor!r} is not one of {EXECUTORS}")
    if record not in RECORD_MODES:
        raise SchemaError(f"record: {record!r} is not one of {RECORD_MODES}")
    if workers < 0:
        raise SchemaError(f"workers: expected >= 0, got {workers}")
    with ResultsStore(db) as store:
        if resume is not None:
            meta = store.run(resume)
            for name, given, stored in (("protocol", protocol, meta["protocol"]),
                                        ("trials_per_object", trials_per_object, meta["trials_per_object"]),
                                        ("objects", None if objects is None else list(objects), meta["objects"])):
                if given is not None and given != stored:
                    raise SchemaError(f"--resume {resume}: {name} {given!r} differs from the run's {stored!r}")
            rid = resume
            from photohoi_bench.sim.grip import JUDGE_VERSION

            if judge_version(meta["config"]) != JUDGE_VERSION:  # one run, one judge
                raise SchemaError(f"--resume {resume}: the run was judged by {judge_version(meta['config'])}, this code's "
                                  f"judge is {JUDGE_VERSION}; start a new run (docs/judge.md lists the changes)")
            proto = get_protocol(meta["protocol"])
            methods_t = _check_methods(meta["methods"])
            todo_methods = resume_methods(resume, methods_t, methods)
            n_per = int(meta["trials_per_object"])
            objs = tuple(meta["objects"])
            cfg = meta["config"]
            record = cfg.get("record", record)
            timeout_s = cfg.get("timeout_s", timeout_s)
            verdict = verdict_rule(cfg)
            run_dir = Path(cfg.get("run_dir") or Path(out_dir) / rid)
        else:
            proto = get_protocol(protocol or DEFAULT_PROTOCOL)
            methods_t = _check_methods(list(methods or ()))
            todo_methods = methods_t
            n_per = proto.trials_per_object if trials_per_object is None else int(trials_per_object)
            objs = tuple(objects) if objects else proto.objects
            for o in objs:
                if o not in proto.objects:
                    raise SchemaError(f"objects: {o!r} is not in {proto.protocol_id} ({', '.join(proto.objects)})")
            if n_per < 1:
                raise SchemaError(f"trials_per_object: expected >= 1, got {n_per}")
            rid = run_id or new_run_id(proto.protocol_id)
            run_dir = (Path(out_dir) / rid).resolve()
            cfg = {"executor": executor, "workers": workers, "address": address, "record": record,
                   "timeout_s": timeout_s, "verdict": verdict, "run_dir": str(run_dir), "protocol": proto.to_dict(),
                   "recorder": None if recorder is None else f"{recorder.__module__}:{recorder.__qualname__}"}
            store.create_run(rid, protocol=proto.protocol_id, methods=methods_t, seed=proto.seed, trials_per_object=n_per,
                             objects=objs, config=cfg, versions=collect_versions(), git_commit=git_commit())
        done = store.completed(rid)
        # index-major (trial 0 of every object and method, then trial 1, ...): any prefix of the
        # run, an interrupted one included, is then a balanced sample of every object and method
        specs = sorted(proto.trial_specs(n_per, objects=objs), key=lambda sp: (sp.trial_index, objs.index(sp.object_id)))
        jobs = [TrialJob(rid, spec, m, record, str(run_dir), timeout_s, recorder, verdict)
                for spec in specs for m in todo_methods if (m, spec.trial_id) not in done]
        total = len(methods_t) * len(objs) * n_per
        commit = git_commit()
        if resume is not None and meta.get("git_commit") != commit:
            logger.warning("run %s was started at commit %s and resumes at %s: the sessions' commits are recorded",
                           rid, meta.get("git_commit"), commit)
        if warm_geometry and jobs:
            from photohoi_bench.protocol.warmup import geometry_tasks, warm_up

            warm_up(geometry_tasks(proto.protocol_id, objects=objs, trials_per_object=n_per, methods=methods_t),
                    workers=max(1, workers), progress=progress)
        session = store.start_session(rid, len(jobs), git_commit=commit)
        logger.info("run %s: %d of %d trials to do (%s, %d workers)", rid, len(jobs), total, executor, workers)
        try:
            _execute(store, rid, jobs, executor, workers, address, progress, already=total - len(jobs), total=total,
                     max_trials_per_worker=max_trials_per_worker)
        except BaseException:
            try:
                store.finish_session(rid, session, complete=False)
            except sqlite3.OperationalError as exc:  # a full disk must not hide the error that stopped the run
                logger.warning("run %s: the end of session %s could not be recorded (%s)", rid, session, exc)
            raise
        store.finish_session(rid, session, complete=store.count(rid) >= total)
    return rid


def resume_methods(run_id: str, run_methods: Sequence[str], given: Sequence[str] | None) -> tuple[str, ...]:
    """The methods a resume of ``run_id`` runs: all of ``run_methods``, or the subset ``given``
    (in the run's order), so that one method's missing trials can finish before the others'."""
    if given is None:
        return tuple(run_methods)
    unknown = [m for m in given if m not in run_methods]
    if unknown:
        raise SchemaError(f"--resume {run_id}: {', '.join(unknown)} not among the run's methods ({', '.join(run_methods)})")
    chosen = set(given)
    return tuple(m for m in run_methods if m in chosen)


def _execute(store: ResultsStore, rid: str, jobs: list[TrialJob], executor: str, workers: int, address: str | None,
             progress: bool, *, already: int, total: int, max_trials_per_worker: int) -> None:
    from tqdm import tqdm

    if not jobs:
        return
    succ = 0
    n = 0
    t0 = time.perf_counter()
    with tqdm(total=total, initial=already, unit="trial", file=sys.stderr, disable=not progress, dynamic_ncols=True,
              desc=rid, smoothing=0.1) as bar, make_executor(executor, workers, address, max_trials_per_worker) as ex:
        for out in ex.imap_unordered(run_job, jobs):
            out: JobResult
            store.put_result(rid, out.spec, out.result, out.recording_path)
            n += 1
            succ += bool(out.result.tsr and out.result.scr)
            bar.update(1)
            bar.set_postfix_str(f"success {100.0 * succ / n:.0f}%")
    logger.info("run %s: %d trials in %.1f s (%.3f trials/s)", rid, n, time.perf_counter() - t0, n / max(time.perf_counter() - t0, 1e-9))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m photohoi_bench.protocol.runner``: the ``run`` command without the CLI (prints the run id)."""
    import argparse

    from photohoi_bench.protocol.commands import add_run_arguments, run_command

    parser = argparse.ArgumentParser(prog="python -m photohoi_bench.protocol.runner", description=__doc__.splitlines()[0])
    add_run_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    summary = run_command(args)
    sys.stdout.write(summary["run_id"] + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
