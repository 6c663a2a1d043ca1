"""The logic of the protocol commands (the CLI owns the terminal; these return data and log).

- ``photohoi-bench run --protocol real-photo-v1 --methods A,B [--trials-per-object N]
  [--objects O1,O2] [--workers K] [--executor local|ray] [--address HOST:PORT]
  [--record failures|all|none] [--resume RUN] [--db PATH] [--out DIR] [--run-id ID]
  [--timeout S] [--verdict auto|single|majority3] [--max-trials-per-worker N] [--no-progress] [--json]``
  -> :func:`run_command`
- ``photohoi-bench trial RUN TRIAL_ID [--method M] [--db PATH] [--out DIR] [--json]``
  -> :func:`trial_command` (re-run one trial alone and compare with the stored result)
- ``photohoi-bench results RUN [RUN ...] [--db PATH] [--json]`` -> :func:`results_command`
  (several runs of the same trials, e.g. one per method, are joined into one comparison; a run
  written ``RUN:A,B`` contributes only its methods A and B, :func:`split_run_selector`)
- ``photohoi-bench ls runs [--db PATH] [--json]`` -> :func:`ls_runs_command`

:func:`add_run_arguments` / :func:`add_trial_arguments` / :func:`add_results_arguments` add the
flags to an argparse (sub)parser. The ``recorder`` (rerun ``.rrd`` per recorded trial) is the
CLI's to pass (``viz.trial_log.write_trial_recording``; protocol/ never imports viz/).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
from collections.abc import Callable
from pathlib import Path

from photohoi_bench.protocol.store import DEFAULT_DB_PATH, ResultsStore, verdict_rule

logger = logging.getLogger(__name__)

__all__ = [
    "add_results_arguments", "add_run_arguments", "add_trial_arguments", "common_trials", "load_run", "load_runs", "ls_runs_command",
    "results_command", "results_summary", "run_command", "split_run_selector", "trial_command",
]

#: result fields compared when a trial is re-run alone (everything but the wall time)
COMPARED_FIELDS = ("tsr", "scr", "failure_category", "failure_message", "metrics", "events")


def _csv(text: str | None) -> list[str] | None:
    if text is None:
        return None
    return [t.strip() for t in text.split(",") if t.strip()]


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    from photohoi_bench.protocol.executors import DEFAULT_MAX_TRIALS_PER_WORKER, EXECUTORS
    from photohoi_bench.protocol.runner import DEFAULT_OUT_DIR, DEFAULT_WORKERS
    from photohoi_bench.protocol.trial import DEFAULT_TRIAL_TIMEOUT_S, DEFAULT_VERDICT, VERDICT_RULES
    from photohoi_bench.protocol.worker import RECORD_MODES

    p.add_argument("--protocol", default=None, help="protocol id (default real-photo-v1; on --resume: the run's)")
    p.add_argument("--methods", default=None, help="comma-separated method ids (photohoi-bench ls methods); with "
                   "--resume: a subset of the run's methods, whose missing trials alone run now")
    p.add_argument("--trials-per-object", type=int, default=None, help="trials per object (default: the protocol's 100)")
    p.add_argument("--objects", default=None, help="comma-separated subset of the protocol's objects")
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS, help="local worker processes (0: in-process)")
    p.add_argument("--executor", choices=EXECUTORS, default="local", help="where trials run: local processes or a Ray cluster")
    p.add_argument("--address", default=None, help="Ray cluster address (--executor ray; default: a local cluster)")
    p.add_argument("--record", choices=RECORD_MODES, default="failures", help="which trials save artefacts/recordings")
    p.add_argument("--resume", default=None, metavar="RUN", help="resume run RUN: run only its missing trials")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help=f"results store (default {DEFAULT_DB_PATH})")
    p.add_argument("--out", default=DEFAULT_OUT_DIR, help=f"runs folder for artefacts (default {DEFAULT_OUT_DIR})")
    p.add_argument("--run-id", default=None, help="id of a new run (default: <protocol>-<UTC time>-<hex>)")
    p.add_argument("--timeout", type=float, default=DEFAULT_TRIAL_TIMEOUT_S, help="per-trial timeout, s")
    p.add_argument("--verdict", choices=VERDICT_RULES, default=DEFAULT_VERDICT,
                   help="verdict rule: 'single', the judged replay alone; 'majority3', the majority of it and two "
                        "with the object's start moved by 1 um (3x the physics); 'auto' (default), majority3 for a "
                        "kind of method whose verdicts flip more than 1 %% under the judge (closed-loop policies: "
                        "3.3 %%), single for the others (kinematic sequences: 0.6 %%; docs/protocol.md)")
    p.add_argument("--max-trials-per-worker", type=int, default=DEFAULT_MAX_TRIALS_PER_WORKER,
                   help=f"replace a local worker after this many trials, bounding its memory (0: never; "
                        f"default {DEFAULT_MAX_TRIALS_PER_WORKER})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the run summary as JSON")


def add_trial_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", metavar="RUN", help="the run's id (photohoi-bench ls runs)")
    p.add_argument("trial_id", metavar="TRIAL_ID", help="e.g. real-photo-v1/mug/007")
    p.add_argument("--method", default=None, help="method (default: the run's first)")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help=f"results store (default {DEFAULT_DB_PATH}; read only)")
    p.add_argument("--out", default=None, help="save the re-run's artefacts (and recording) under this folder")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")


def add_results_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", metavar="RUN", nargs="+", help="a run, or several runs of the same trials to compare; "
                   "RUN:A,B takes only the methods A and B of RUN")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help=f"results store (default {DEFAULT_DB_PATH}; read only)")
    p.add_argument("--common-trials", action="store_true", help="only the trials every method has (unfinished runs, "
                   "or runs of different objects: their shared objects)")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")


def run_command(args: argparse.Namespace, recorder: Callable | None = None) -> dict:
    """``run``: returns ``{"run_id", "db", "run_dir", "stored", "expected", "status", "summary",
    "methods_run", "methods_run_stored", "methods_run_expected"}`` (``methods_run``: the methods this
    call ran, a subset of the run's after ``--resume RUN --methods A,B``)."""
    from photohoi_bench.protocol.runner import resume_methods, run

    rid = run(args.protocol, _csv(args.methods), trials_per_object=args.trials_per_object, objects=_csv(args.objects),
              workers=args.workers, executor=args.executor, address=args.address, record=args.record,
              resume=args.resume, db=args.db, out_dir=args.out, recorder=recorder, timeout_s=args.timeout,
              run_id=args.run_id, progress=not args.no_progress, max_trials_per_worker=args.max_trials_per_worker,
              warm_geometry=True, verdict=args.verdict)
    with ResultsStore(args.db) as store:
        meta = store.run(rid)
        df = store.to_dataframe(rid)
    per_method = len(meta["objects"]) * int(meta["trials_per_object"])
    # a resume of some of the run's methods (--resume RUN --methods A,B) is done when theirs are in
    ran = list(resume_methods(rid, meta["methods"], _csv(args.methods) or None))
    return {"run_id": rid, "db": str(args.db), "run_dir": meta["config"].get("run_dir"), "stored": int(len(df)),
            "expected": len(meta["methods"]) * per_method, "status": meta["status"], "summary": results_summary(df),
            "methods_run": ran, "methods_run_stored": int(df["method"].isin(ran).sum()) if len(df) else 0,
            "methods_run_expected": len(ran) * per_method}


def split_run_selector(text: str) -> tuple[str, list[str] | None]:
    """``"RUN"`` -> (RUN, None); ``"RUN:A,B"`` -> (RUN, [A, B]): some of a run's methods, so that
    one table can take each method from the run that has all its trials (e.g. the ``-ref``
    methods of one run, the heuristic of another)."""
    run_id, sep, methods = text.rpartition(":")
    if not sep:
        return text, None
    return run_id, _csv(methods) or []


def load_run(run_id: str, db: str | os.PathLike = DEFAULT_DB_PATH):
    """(DataFrame, run metadata dict) of a stored run (for ``report``/``inspect``); opens the store
    read-only (a missing or non-SQLite ``db`` is an error, never created). ``run_id`` may select
    some of the run's methods (``RUN:A,B``, :func:`split_run_selector`); the metadata then lists
    only those, and ``all_methods`` the run's."""
    from photohoi_bench.core.errors import SchemaError

    rid, selected = split_run_selector(run_id)
    with ResultsStore(db, readonly=True) as store:
        meta = store.run(rid)
        # a resumed run may have run on later commits: name them (older stores have NULL here)
        later = [s["git_commit"] for s in store.sessions(rid) if s.get("git_commit")]
        meta["resumed_at_commits"] = [c for c in dict.fromkeys(later) if c != meta.get("git_commit")]
        df = store.to_dataframe(rid)
        meta["verdict_flips"] = store.verdict_flips(rid)
    if selected is None:
        return df, meta
    missing = [m for m in selected if m not in meta["methods"]]
    if not selected or missing:
        raise SchemaError(f"{run_id}: {', '.join(missing) or 'no method named'}: expected some of the run's methods "
                          f"({', '.join(meta['methods'])})")
    meta = {**meta, "methods": [m for m in meta["methods"] if m in selected], "all_methods": list(meta["methods"]),
            "verdict_flips": {m: v for m, v in meta["verdict_flips"].items() if m in selected}}
    return df[df["method"].isin(meta["methods"])].reset_index(drop=True), meta


#: run fields that must agree for runs to be compared in one table (the same trial specs)
COMPARABLE_FIELDS = ("protocol", "seed", "trials_per_object", "objects")


def common_trials(df, meta: dict):
    """The rows of the trials that every method of ``df`` has (a fair comparison when some runs
    are unfinished), and ``meta`` noting how many trials were kept of how many."""
    methods = df["method"].unique()
    counts = df.groupby("trial_id")["method"].nunique()
    keep = set(counts.index[counts == len(methods)])
    out = df[df["trial_id"].isin(keep)].reset_index(drop=True)
    note = f"only the {len(keep)} trials every method has ({len(out)} of {len(df)} rows)"
    return out, {**meta, "run_id": f"{meta['run_id']} (common trials)", "common_trials": note}


def load_runs(run_ids, db: str | os.PathLike = DEFAULT_DB_PATH, *, shared_objects: bool = False):
    """(DataFrame, metadata) of one run, or of several runs of the same trials joined into one
    comparison (each method from one run only): a week of compute is usually one run per
    method, and the paper's table compares them all.

    The joined metadata has ``run_id`` ``"A+B+..."``, the shared protocol fields, every git
    commit, the earliest start and latest finish, and ``runs``: each run's own metadata. With
    ``shared_objects`` (``--common-trials``) runs of different object subsets join on the objects
    they all have (the trial specs of an object do not depend on the others); ``objects`` is then
    that intersection.

    Raises:
        SchemaError: the runs differ in a field of :data:`COMPARABLE_FIELDS` (``objects``
            excepted with ``shared_objects``, unless they share none), or share a method.
    """
    from photohoi_bench.core.errors import SchemaError

    ids = list(dict.fromkeys(run_ids))
    if len(ids) == 1:
        return load_run(ids[0], db)
    import pandas as pd

    loaded = [load_run(r, db) for r in ids]
    first = loaded[0][1]
    owner: dict[str, str] = {}
    compared = [f for f in COMPARABLE_FIELDS if not (shared_objects and f == "objects")]
    objects = [o for o in first["objects"] if all(o in meta["objects"] for _, meta in loaded)]
    if shared_objects and not objects:
        raise SchemaError(f"runs {', '.join(ids)} have no object in common")
    for df, meta in loaded:
        for f in compared:
            if meta[f] != first[f]:
                raise SchemaError(f"runs {first['run_id']} and {meta['run_id']} differ in {f} ({first[f]!r} against "
                                  f"{meta[f]!r}): their trials are not the same, so one table would mislead")
        for m in meta["methods"]:
            if m in owner:
                raise SchemaError(f"method {m!r} is in both {owner[m]} and {meta['run_id']}: pass one of them")
            owner[m] = meta["run_id"]
    metas = [m for _, m in loaded]
    finished = [m.get("finished_at") for m in metas]
    commits = list(dict.fromkeys(str(m.get("git_commit")) for m in metas))
    joined = {
        "run_id": "+".join(ids), **{f: first[f] for f in COMPARABLE_FIELDS}, "objects": objects,
        "methods": [m for meta in metas for m in meta["methods"]],
        "git_commit": ", ".join(commits),
        "created_at": min(m["created_at"] for m in metas), "started_at": min(m["started_at"] for m in metas),
        "finished_at": None if None in finished else max(finished),
        "status": "finished" if all(m["status"] == "finished" for m in metas) else "incomplete",
        "config": {**first["config"], "run_dir": None}, "versions": first["versions"], "runs": metas,
        "verdict_flips": {m: v for meta in metas for m, v in meta.get("verdict_flips", {}).items()},
    }
    df = pd.concat([df for df, _ in loaded], ignore_index=True)
    return df[df["object_id"].isin(objects)].reset_index(drop=True), joined


def _mean(values) -> float | None:
    vals = [float(v) for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return sum(vals) / len(vals) if vals else None


def results_summary(df) -> dict:
    """Per method: trials, TSR/SCR/success %, mean of each metric (NaN ignored), failure counts."""
    from photohoi_bench.protocol.store import METRIC_COLUMNS

    out: dict = {}
    for method, g in df.groupby("method", sort=True):
        n = len(g)
        cats = g["failure_category"].dropna().value_counts()
        out[method] = {
            "trials": int(n),
            "tsr_percent": 100.0 * float(g["tsr"].mean()) if n else None,
            "scr_percent": 100.0 * float(g["scr"].mean()) if n else None,
            "success_percent": 100.0 * float((g["tsr"] & g["scr"]).mean()) if n else None,
            "metrics_mean": {c: _mean(g[c].tolist()) for c in METRIC_COLUMNS},
            "failure_categories": {str(k): int(v) for k, v in sorted(cats.items())},
            "duration_s_mean": _mean(g["duration_s"].tolist()),
        }
    return out


def results_command(run_id, db: str | os.PathLike = DEFAULT_DB_PATH, *, common: bool = False) -> dict:
    """``results RUN [RUN ...] --json``: ``{"run": {run metadata}, "methods": results_summary(...)}``
    (several runs: joined as :func:`load_runs`). (The report package's ``results_json(df, meta)``
    gives the report's figures from :func:`load_runs`.)"""
    df, meta = load_runs([run_id] if isinstance(run_id, str) else run_id, db, shared_objects=common)
    if common:
        df, meta = common_trials(df, meta)
    expected = len(meta["methods"]) * len(meta["objects"]) * int(meta["trials_per_object"])
    return {"run": {**meta, "stored": int(len(df)), "expected": expected}, "methods": results_summary(df)}


def ls_runs_command(db: str | os.PathLike = DEFAULT_DB_PATH) -> dict:
    """``ls runs``: ``{"kind": "runs", "count", "items": [{run_id, protocol, methods, status, stored,
    expected, created_at, finished_at, git_commit}]}``."""
    if not Path(db).exists():
        return {"kind": "runs", "count": 0, "items": []}
    keys = ("run_id", "protocol", "methods", "trials_per_object", "status", "stored", "expected", "created_at",
            "finished_at", "git_commit")
    with ResultsStore(db, readonly=True) as store:
        items = [{k: r[k] for k in keys} for r in store.runs()]
    return {"kind": "runs", "count": len(items), "items": items}


def _comparable(result_dict: dict) -> dict:
    return {k: result_dict.get(k) for k in COMPARED_FIELDS}


def trial_command(run_id: str, trial_id: str, *, method: str | None = None, db: str | os.PathLike = DEFAULT_DB_PATH,
                  out_dir: str | os.PathLike | None = None, recorder: Callable | None = None) -> dict:
    """``trial RUN TRIAL_ID``: re-run one trial of a run alone (in this process) and compare it
    with the stored result. Returns ``{"run_id", "trial_id", "method", "spec", "result",
    "stored" (or None), "identical" (None if not stored), "differences": [field, ...],
    "recording_path"}``."""
    import json

    from photohoi_bench.protocol.spec import get_protocol
    from photohoi_bench.protocol.trial import execute_trial
    from photohoi_bench.protocol.worker import save_artifacts

    with ResultsStore(db, readonly=True) as store:
        meta = store.run(run_id)
        method = method or meta["methods"][0]
        if method not in meta["methods"]:
            from photohoi_bench.core.errors import SchemaError

            raise SchemaError(f"--method {method!r}: run {run_id} has methods {meta['methods']}")
        row = store.result(run_id, method, trial_id)
    spec = get_protocol(meta["protocol"]).spec_for(trial_id, method)
    outcome = execute_trial(spec, method, timeout_s=meta["config"].get("timeout_s"),
                            verdict=verdict_rule(meta["config"]))
    rerun = outcome.result.to_dict()
    stored = json.loads(row["result_json"]) if row else None
    diffs = []
    if stored is not None:
        a, b = _comparable(json.loads(json.dumps(rerun, allow_nan=True))), _comparable(stored)
        diffs = [k for k in COMPARED_FIELDS if json.dumps(a[k], sort_keys=True) != json.dumps(b[k], sort_keys=True)]
    path = None
    if out_dir is not None:
        run_dir = Path(out_dir)
        path = str(run_dir / save_artifacts(outcome, run_dir, run_id, recorder))
    return {"run_id": run_id, "trial_id": trial_id, "method": method, "spec": spec.to_dict(), "result": rerun,
            "stored": stored, "identical": None if stored is None else not diffs, "differences": diffs,
            "recording_path": path}
