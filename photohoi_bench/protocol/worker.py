"""What a worker does with one job: run the trial and, when asked, save its artefacts.

Artefacts of a recorded trial, under ``<out_dir>/<run_id>/trials/<method>/<object>/<iii>.*``
(written to a temporary name and renamed, so a crash never leaves half a file under the final
name; a re-run overwrites them with identical content):

- ``<iii>.json``: the manifest: spec, result, the names of the files below, the TRUE scene's id;
- ``<iii>.sequence.npz``: the method's HOISequence (``HOISequence.load_npz``);
- ``<iii>.replay.npz``: the physics ReplayResult (``ReplayResult.load_npz``);
- ``<iii>.evaluation.json``: the judge's TaskEvaluation (``to_dict()``);
- ``<iii>.rrd``: the rerun recording, when the run was given a ``recorder`` (the CLI passes
  :func:`photohoi_bench.viz.trial_log.write_trial_recording`; protocol/ never imports viz/).

The stored ``recording_path`` is relative to the run folder ``<out_dir>/<run_id>``: the ``.rrd``
when one was written, else the manifest ``.json``.
"""

from __future__ import annotations

import inspect
import json
import logging
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from photohoi_bench.core.types import TrialResult, TrialSpec
from photohoi_bench.protocol.trial import DEFAULT_VERDICT

logger = logging.getLogger(__name__)

__all__ = ["JobResult", "RECORD_MODES", "TrialJob", "run_job", "should_record", "trial_stem"]

RECORD_MODES = ("failures", "all", "none")
RECORDER_OPTIONAL_KWARGS = ("measures", "trial", "failure")


@dataclass(frozen=True)
class TrialJob:
    """One unit of work: a trial of one method in one run (picklable: ships to workers)."""

    run_id: str
    spec: TrialSpec
    method: str
    record: str = "failures"
    run_dir: str | None = None
    timeout_s: float | None = None
    recorder: Callable | None = None
    verdict: str = DEFAULT_VERDICT  # protocol.trial.VERDICT_RULES


@dataclass(frozen=True)
class JobResult:
    spec: TrialSpec
    result: TrialResult
    recording_path: str | None = None


def should_record(record: str, result: TrialResult) -> bool:
    if record == "all":
        return True
    if record == "failures":
        return not (result.tsr and result.scr)
    return False


def trial_stem(method: str, spec: TrialSpec) -> Path:
    """``trials/<method>/<object>/<iii>`` (relative to the run folder)."""
    return Path("trials") / method / spec.object_id / spec.trial_id.rsplit("/", 1)[-1]


def _sibling(base: Path, suffix: str) -> Path:
    return base.with_name(base.name + suffix)


def _atomic(path: Path, write: Callable[[Path], object]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")  # same suffix: writers may check it
    write(tmp)
    os.replace(tmp, path)
    return path


def _call_recorder(recorder: Callable, outcome, path: Path, run_id: str) -> None:
    spec, res = outcome.spec, outcome.result
    scene = outcome.true_scene
    kwargs = {}
    try:
        params = inspect.signature(recorder).parameters
    except (TypeError, ValueError):
        params = {}
    info = {
        "measures": dict(res.metrics),
        "trial": {"run_id": run_id, "method": res.method, "trial_id": spec.trial_id, "scene_id": spec.scene_id,
                  "instruction_id": spec.instruction_id, "seed": spec.seed, **spec.conditions.to_dict()},
        "failure": None if res.failure_category is None else (res.failure_category, res.failure_message),
    }
    for k in RECORDER_OPTIONAL_KWARGS:
        if k in params:
            kwargs[k] = info[k]
    _atomic(path, lambda tmp: recorder(scene, outcome.sequence, outcome.replay, outcome.evaluation, tmp, **kwargs))


def save_artifacts(outcome, run_dir: Path, run_id: str, recorder: Callable | None) -> str:
    """Write the trial's artefacts (module docstring); returns the relative recording path."""
    stem = trial_stem(outcome.result.method, outcome.spec)
    base = run_dir / stem
    files: dict[str, str] = {}
    if outcome.sequence is not None:
        _atomic(_sibling(base, ".sequence.npz"), lambda p: outcome.sequence.save_npz(p))
        files["sequence"] = base.name + ".sequence.npz"
    if outcome.replay is not None:
        _atomic(_sibling(base, ".replay.npz"), lambda p: outcome.replay.save_npz(p))
        files["replay"] = base.name + ".replay.npz"
    if outcome.evaluation is not None:
        text = json.dumps(outcome.evaluation.to_dict(), indent=1, allow_nan=True)
        _atomic(_sibling(base, ".evaluation.json"), lambda p: p.write_text(text + "\n"))
        files["evaluation"] = base.name + ".evaluation.json"
    rel = _sibling(stem, ".json")
    if recorder is not None and outcome.true_scene is not None:
        try:
            _call_recorder(recorder, outcome, _sibling(base, ".rrd"), run_id)
            files["recording"] = base.name + ".rrd"
            rel = _sibling(stem, ".rrd")
        except Exception as exc:  # noqa: BLE001 - a failed recording never fails the trial
            logger.warning("trial %s: the recorder failed (%s: %s)", outcome.spec.trial_id, type(exc).__name__, exc)
    manifest = {"run_id": run_id, "spec": outcome.spec.to_dict(), "result": outcome.result.to_dict(), "files": files,
                "true_scene_id": outcome.spec.scene_id}
    text = json.dumps(manifest, indent=1, allow_nan=True)
    _atomic(_sibling(base, ".json"), lambda p: p.write_text(text + "\n"))
    return str(rel)


def run_job(job: TrialJob) -> JobResult:
    """Run one trial (never raises for a trial failure) and save its artefacts if asked."""
    from photohoi_bench.protocol.trial import execute_trial

    outcome = execute_trial(job.spec, job.method, timeout_s=job.timeout_s, verdict=job.verdict)
    path = None
    if job.run_dir is not None and should_record(job.record, outcome.result):
        try:
            path = save_artifacts(outcome, Path(job.run_dir), job.run_id, job.recorder)
        except Exception as exc:  # noqa: BLE001 - a disk problem is logged; the result still counts
            logger.warning("trial %s: saving artefacts failed (%s: %s)", job.spec.trial_id, type(exc).__name__, exc)
    return JobResult(spec=outcome.spec, result=outcome.result, recording_path=path)
