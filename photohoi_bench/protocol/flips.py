"""Verdict stability: how often a TSR / SCR verdict flips under perturbations far below any
physical meaning.

    python -m photohoi_bench.protocol.flips --methods heuristic-grasp-v1,photohoi-v1 --trials 20 \\
        [--seed 0] [--out FILE.md] [--json]

Each trial of the real-photo protocol (trial index 0 of every object, then index 1, ..., the
first ``--trials``) is run as the protocol runs it (:func:`~photohoi_bench.protocol.trial
.execute_trial`, MuJoCo). Its sequence is then replayed again on perturbed but equivalent
physics, and judged again (:func:`~photohoi_bench.protocol.trial.judge_sequence`):

- ``pose_1um`` (x ``POSE_REPEATS``): the interaction object's true start position moved by
  ``POSE_PERTURBATION_M`` = 1e-6 m in a random direction (one generator per trial and seed);
- ``hull_order``: every body's convex hulls handed to the backend in reverse order
  (:func:`reversed_hull_order`): the same solid.

A kinematic method's sequence is replayed again; a policy method's policy acts again in the
perturbed scene (``protocol.policy_trial.run_policy``, closed loop): replaying its recorded
commands open loop would judge another controller, not the perturbation (before 2026-12-18
this module did, and measured 9 "flips" of 76 for track-ref-v5 that were that difference).

A replay whose (TSR, SCR) differs from the unperturbed one is a flip. The flip rate is flipped
replays / perturbed replays, per method and perturbation. Trials that fail before the physics
(parse, plan, synthesis) have no physical verdict to flip and are counted apart.

:func:`majority_verdict` is the robust verdict this module offers for a judge whose flip rate
is above ``FLIP_RATE_GOAL``: the majority of the unperturbed and two perturbed replays.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["FLIP_RATE_GOAL", "MEASURED_FLIP_RATES", "PERTURBATIONS", "POSE_PERTURBATION_M", "FlipReport", "TrialFlips",
           "flip_rate_text", "flip_rate_upper_bound", "majority_verdict", "rate_text",
           "measure_flips", "reversed_hull_order"]

#: size of the start-pose perturbation (m): three orders below anything a sensor could tell apart
POSE_PERTURBATION_M = 1e-6
#: perturbed replays per trial of the start-pose kind
POSE_REPEATS = 2
PERTURBATIONS = ("pose_1um", "hull_order")
#: a judge that flips more often than this needs a robust verdict (issue 18 part 6)
FLIP_RATE_GOAL = 0.01
#: flip rates measured with this module, per judge version and kind of method ("kinematic"
#: sequences, closed-loop "policy" methods): (flipped replays, perturbed replays, perturbation,
#: the report); every protocol report quotes its judge's entries
MEASURED_FLIP_RATES: dict[str, dict[str, tuple[int, int, str, str]]] = {
    "judge-v2.1": {"kinematic": (6, 1040, "pose_1um", "reports/calibration/verdict-flips-judge-v2.1-per-method-seed0.md"),
                   "policy": (5, 152, "pose_1um", "reports/calibration/verdict-flips-judge-v2.1-per-method-seed0.md")},
    # photohoi-v8 and heuristic-grasp-v1 (kinematic), track-ref-v5 (policy) on trials 0-79 again
    "judge-v2.2": {"kinematic": (1, 280, "pose_1um", "reports/calibration/verdict-flips-judge-v2.2-seed0.md"),
                   "policy": (5, 152, "pose_1um", "reports/calibration/verdict-flips-judge-v2.2-seed0.md")},
}
DEFAULT_METHODS = ("heuristic-grasp-v1", "photohoi-v1", "graspd-ref", "diffh2o-ref", "text2hoi-ref", "openhoi-ref")


@contextlib.contextmanager
def reversed_hull_order() -> Iterator[None]:
    """Within the block every replay's bodies get their convex hulls in reverse order (each
    hull's vertices reversed too, faces renumbered): the same solid, another input order."""
    import dataclasses

    from photohoi_bench.sim import scene_model

    original = scene_model.body_spec

    def reordered(*args, **kwargs):
        body = original(*args, **kwargs)
        verts = tuple(np.ascontiguousarray(v[::-1]) for v in body.hull_vertices[::-1])
        faces = tuple(np.ascontiguousarray((len(v) - 1 - f)[::-1])
                      for v, f in zip(body.hull_vertices[::-1], body.hull_faces[::-1]))
        return dataclasses.replace(body, hull_vertices=verts, hull_faces=faces)

    scene_model.body_spec = reordered
    try:
        yield
    finally:
        scene_model.body_spec = original


def shifted_scene(scene, instance_id: str, delta: np.ndarray):
    """``scene`` with object ``instance_id`` translated by ``delta`` (3,) m."""
    import dataclasses

    from photohoi_bench.protocol.trial import _replace_object

    pose = scene.object(instance_id).pose
    return _replace_object(scene, instance_id, dataclasses.replace(pose, translation=pose.translation + delta))


def unit_vector(rng: np.random.Generator) -> np.ndarray:
    """A random direction (3,)."""
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


@dataclass
class TrialFlips:
    """One trial's unperturbed verdict and its perturbed ones ({perturbation: [(tsr, scr), ...]})."""

    trial_id: str
    method: str
    base: tuple[bool, bool] | None
    stage_failure: str = ""
    perturbed: dict[str, list[tuple[bool, bool]]] = field(default_factory=dict)
    seconds: float = 0.0

    def flips(self, kind: str | None = None) -> int:
        kinds = [kind] if kind else list(self.perturbed)
        return sum(v != self.base for k in kinds for v in self.perturbed.get(k, ()))

    def replays(self, kind: str | None = None) -> int:
        kinds = [kind] if kind else list(self.perturbed)
        return sum(len(self.perturbed.get(k, ())) for k in kinds)


def _perturbed_verdicts(outcome, spec, seed: int = 0,
                        perturbations: tuple[str, ...] = PERTURBATIONS) -> dict[str, list[tuple[bool, bool]]]:
    """(TSR, SCR) of each perturbed replay (a policy's: each new episode) of a trial's outcome;
    ``pose_1um`` is :func:`~photohoi_bench.protocol.trial.perturbed_judgements` (the directions
    from ``seed`` and the trial's seed), the same judgements a ``majority3`` run makes."""
    from photohoi_bench.protocol.trial import judge_again, perturbed_judgements

    true, seq = outcome.true_scene, outcome.sequence
    out: dict[str, list[tuple[bool, bool]]] = {k: [] for k in perturbations}
    if "pose_1um" in perturbations:
        for *_, ev, _ in perturbed_judgements(spec, true, seq, outcome.task, policy=outcome.policy,
                                              trajectory=outcome.trajectory, method=seq.method, seed=seed):
            out["pose_1um"].append((bool(ev.tsr), bool(ev.scr)))
    if "hull_order" in perturbations:
        with reversed_hull_order():
            _, _, ev, _ = judge_again(spec, true, seq, outcome.task, policy=outcome.policy, trajectory=outcome.trajectory,
                                      method=seq.method)
        out["hull_order"].append((bool(ev.tsr), bool(ev.scr)))
    return out


def flip_rate_upper_bound(flips: int, replays: int, confidence: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper bound of a flip rate from ``flips`` of ``replays``: what
    the count can rule out (0 of 300 still allows 1.0 %)."""
    from scipy.stats import beta

    if replays <= 0:
        return 1.0
    if flips >= replays:
        return 1.0
    return float(beta.ppf(confidence, flips + 1, replays - flips))


def rate_text(flips: int, replays: int, unit: str = "", note: str = "") -> str:
    """``"f / n [unit] (x %, 95 % upper bound y %[; note])"``: a flip count, its rate and upper bound."""
    return (f"{flips} / {replays}{' ' + unit if unit else ''} ({100.0 * flips / replays:.1f} %, 95 % upper bound "
            f"{100.0 * flip_rate_upper_bound(flips, replays):.1f} %{'; ' + note if note else ''})")


def flip_rate_text(judge_version: str) -> str:
    """One line on the measured verdict-flip rate of ``judge_version`` (or that none was measured)."""
    entries = MEASURED_FLIP_RATES.get(judge_version)
    if not entries:
        return f"not measured for {judge_version}"
    parts = [f"{methods} methods {rate_text(flips, replays, 'perturbed replays', kind)}"
             for methods, (flips, replays, kind, _) in entries.items()]
    reports = sorted({e[3] for e in entries.values()})
    return (f"{'; '.join(parts)}, measured for {judge_version} on a sample of protocol trials, not on this run: "
            f"{', '.join(reports)}")


def majority_verdict(verdicts: list[tuple[bool, bool]]) -> tuple[bool, bool]:
    """Per field, the majority of an odd number of (TSR, SCR) verdicts of equivalent replays."""
    if not verdicts or len(verdicts) % 2 == 0:
        raise ValueError(f"majority_verdict needs an odd number of verdicts, got {len(verdicts)}")
    n = len(verdicts)
    return (sum(v[0] for v in verdicts) * 2 > n, sum(v[1] for v in verdicts) * 2 > n)


def measure_flips(methods=DEFAULT_METHODS, trials: int = 20, seed: int = 0, *, start: int = 0, progress=None,
                  perturbations: tuple[str, ...] = PERTURBATIONS) -> FlipReport:
    """Run ``trials`` protocol trials per method (from the ``start``-th of the order) and their
    perturbed replays (module docstring); ``perturbations`` picks the kinds (hull_order cannot
    flip a MuJoCo verdict since judge-v2.1: its replay is bit-identical)."""
    unknown = set(perturbations) - set(PERTURBATIONS)
    if unknown or not perturbations:
        raise ValueError(f"perturbations: expected a non-empty subset of {PERTURBATIONS}, got {perturbations}")
    from photohoi_bench.protocol.spec import get_protocol
    from photohoi_bench.protocol.trial import execute_trial

    rows: list[TrialFlips] = []
    t0 = time.perf_counter()
    for method in methods:
        for spec in get_protocol("real-photo-v1").first_trials(trials, start):
            t1 = time.perf_counter()
            # the single judgement is what the flips are measured against
            outcome = execute_trial(spec, method, sim_displacement=False, verdict="single")
            if outcome.replay is None or outcome.evaluation is None:
                rows.append(TrialFlips(spec.trial_id, method, None, outcome.result.failure_category or "",
                                       seconds=time.perf_counter() - t1))
                continue
            ev = outcome.evaluation
            try:
                perturbed = _perturbed_verdicts(outcome, spec, seed, tuple(perturbations))
            except Exception as exc:  # noqa: BLE001 - a perturbed replay that raises is reported, not hidden
                logger.warning("%s %s: perturbed replay failed: %s", method, spec.trial_id, exc)
                rows.append(TrialFlips(spec.trial_id, method, (bool(ev.tsr), bool(ev.scr)), f"perturbed replay: {exc}",
                                       seconds=time.perf_counter() - t1))
                continue
            rows.append(TrialFlips(spec.trial_id, method, (bool(ev.tsr), bool(ev.scr)), "", perturbed,
                                   time.perf_counter() - t1))
            if progress is not None:
                progress(rows[-1])
    return FlipReport(tuple(methods), trials, seed, rows, time.perf_counter() - t0, tuple(perturbations))


@dataclass
class FlipReport:
    methods: tuple[str, ...]
    trials: int
    seed: int
    rows: list[TrialFlips]
    wall_s: float
    perturbations: tuple[str, ...] = PERTURBATIONS

    def summary(self) -> dict[str, dict]:
        out = {}
        for m in self.methods:
            rs = [r for r in self.rows if r.method == m]
            judged = [r for r in rs if r.perturbed]
            entry = {"trials": len(rs), "judged": len(judged), "no_replay": len(rs) - len(judged),
                     "tsr_true": sum(r.base[0] for r in judged), "scr_true": sum(r.base[1] for r in judged),
                     "replays": sum(r.replays() for r in judged), "flips": sum(r.flips() for r in judged),
                     "trials_flipped": sum(r.flips() > 0 for r in judged)}
            for k in PERTURBATIONS:
                entry[f"{k}_replays"] = sum(r.replays(k) for r in judged)
                entry[f"{k}_flips"] = sum(r.flips(k) for r in judged)
            # the robust verdict: the majority of the unperturbed replay and the two pose ones
            entry["majority_changes"] = sum(majority_verdict([r.base] + r.perturbed["pose_1um"][:2]) != r.base
                                            for r in judged if len(r.perturbed.get("pose_1um", ())) >= 2)
            out[m] = entry
        return out

    def markdown(self) -> str:
        def pct(n, d):
            return f"{100.0 * n / d:.1f}%" if d else "-"

        from photohoi_bench.metrics.calibration import _judge_version

        kinds = []
        if "pose_1um" in self.perturbations:
            kinds.append(f"the interaction object's start moved by {POSE_PERTURBATION_M:g} m ({POSE_REPEATS} random directions)")
        if "hull_order" in self.perturbations:
            kinds.append("the hulls in reverse order (1 replay)")
        lines = [f"Verdict flips: {self.trials} real-photo-v1 trials per method (trial index 0 of each object first), "
                 f"seed {self.seed}, MuJoCo, judge {_judge_version()} ({self.wall_s:.0f} s wall). Perturbations: "
                 + "; ".join(kinds) + ".", "",
                 "| method | trials with a replay | TSR / SCR true | pose 1 um flips | hull order flips | "
                 "flip rate (all replays) | 95 % upper bound | trials with a flip |", "|---|---|---|---|---|---|---|---|"]
        summary = self.summary()

        def row(label: str, e: dict, verdicts: str) -> str:
            # a perturbation left out of the run reads "not run", not 0 / 0
            count = {k: f"{e[k + '_flips']} / {e[k + '_replays']}" if k in self.perturbations else "not run"
                     for k in PERTURBATIONS}
            return (f"| {label} | {e['judged']} / {e['trials']} | {verdicts}{' ' if verdicts else ''}| {count['pose_1um']} | {count['hull_order']} | "
                    f"{pct(e['flips'], e['replays'])} | {100 * flip_rate_upper_bound(e['flips'], e['replays']):.1f}% | "
                    f"{e['trials_flipped']} |")

        for m, e in summary.items():
            lines.append(row(m, e, f"{e['tsr_true']} / {e['scr_true']}"))
        lines.append(row("**all**", {k: sum(e[k] for e in summary.values()) for k in next(iter(summary.values()))}, ""))
        flipped = [r for r in self.rows if r.perturbed and r.flips()]
        if flipped:
            lines += ["", "Flipped trials: " + "; ".join(
                f"{r.method} {r.trial_id} base {r.base} -> " + ", ".join(f"{k} {v}" for k, v in r.perturbed.items())
                for r in flipped)]
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        return {"methods": list(self.methods), "trials": self.trials, "seed": self.seed, "wall_s": self.wall_s,
                "perturbations": list(self.perturbations),
                "summary": self.summary(), "rows": [asdict(r) for r in self.rows]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--methods", default=",".join(DEFAULT_METHODS))
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--start", type=int, default=0, help="skip the first START trials of the order")
    ap.add_argument("--json", action="store_true", help="print every trial as JSON")
    ap.add_argument("--out", help="also write the markdown table to this file")
    ap.add_argument("--perturbations", default=",".join(PERTURBATIONS),
                    help=f"comma-separated subset of {','.join(PERTURBATIONS)}")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)

    def progress(row: TrialFlips) -> None:
        sys.stderr.write(f"{row.method} {row.trial_id} base {row.base} {row.perturbed} {row.seconds:.0f} s\n")

    report = measure_flips(tuple(m for m in args.methods.split(",") if m), args.trials, args.seed, start=args.start,
                           progress=progress, perturbations=tuple(k for k in args.perturbations.split(",") if k))
    md = report.markdown()
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w") as fh:
            fh.write(md)
    sys.stdout.write(json.dumps(report.to_dict(), indent=1) + "\n" if args.json else md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
