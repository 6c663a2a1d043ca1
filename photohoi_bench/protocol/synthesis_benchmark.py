"""Benchmark (not a test): per-trial synthesis time of kinematic methods on protocol trials.

    python -m photohoi_bench.protocol.synthesis_benchmark --methods photohoi-v4,heuristic-grasp-v1 \\
        [--trials 20] [--start 0] [--protocol real-photo-v1]

Each trial runs as the protocol runs it (:func:`~photohoi_bench.protocol.trial.execute_trial`:
scene, parse, support optimisation, plan, synthesis, replay, judge), and only the method's
``synthesize`` call is timed: the per-trial synthesis time of issue #19 (goal: median <= 1 s
on the 2-core machine). The first trial of each method also pays its one-off loading (weights,
hull and SDF caches) and is reported apart as ``cold``; the median and the 10th/90th
percentiles are of the remaining, warm trials. The machine's load average is printed with the
figures: a second job on a 2-core machine inflates them.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["SynthesisTimes", "time_synthesis"]


@dataclass(frozen=True)
class SynthesisTimes:
    """Seconds per ``synthesize`` call of one method, in trial order (the first one cold)."""

    method: str
    trial_ids: tuple[str, ...]
    seconds: tuple[float, ...]

    @property
    def warm(self) -> np.ndarray:
        return np.asarray(self.seconds[1:] if len(self.seconds) > 1 else self.seconds)

    def row(self) -> str:
        w = self.warm
        p10, med, p90 = np.percentile(w, [10, 50, 90])
        return f"| {self.method} | {len(w)} | {med:.2f} | {p10:.2f} | {p90:.2f} | {self.seconds[0]:.2f} |"


class _Timed:
    """A kinematic method whose ``synthesize`` calls are timed; everything else is the method's."""

    def __init__(self, method) -> None:
        self._method = method
        self.seconds: list[float] = []

    def __getattr__(self, name):
        return getattr(self._method, name)

    def synthesize(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return self._method.synthesize(*args, **kwargs)
        finally:
            self.seconds.append(time.perf_counter() - t0)


def time_synthesis(method_name: str, trials: int = 20, start: int = 0, protocol_id: str = "real-photo-v1"
                   ) -> SynthesisTimes:
    """Run ``trials`` protocol trials (from the ``start``-th of the runner's order) with the
    registered kinematic method ``method_name`` and time its ``synthesize`` calls."""
    from photohoi_bench.methods.contract import get_method
    from photohoi_bench.methods.policy import is_policy_method
    from photohoi_bench.protocol.spec import get_protocol
    from photohoi_bench.protocol.trial import execute_trial

    method = get_method(method_name)
    if is_policy_method(method):
        raise ValueError(f"{method_name} is a policy method: it synthesises no sequence to time")
    timed = _Timed(method)
    ids = []
    for spec in get_protocol(protocol_id).first_trials(trials, start):
        before = len(timed.seconds)
        execute_trial(spec, method=timed, sim_displacement=False)
        if len(timed.seconds) > before:  # a trial that failed before synthesis (parse, plan) has no time
            ids.append(spec.trial_id)
    return SynthesisTimes(method_name, tuple(ids), tuple(timed.seconds))


def markdown(results: list[SynthesisTimes]) -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    head = ["| method | warm trials | median s | p10 s | p90 s | cold (first) s |", "| :--- | ---: | ---: | ---: | ---: | ---: |"]
    return "\n".join(head + [r.row() for r in results]) + f"\n\nload average (1 min) at the end: {load:.2f}\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--methods", default="photohoi-v4")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--start", type=int, default=0, help="skip the first START trials of the order")
    ap.add_argument("--protocol", default="real-photo-v1")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    results = [time_synthesis(m, args.trials, args.start, args.protocol) for m in args.methods.split(",") if m]
    sys.stdout.write(markdown(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
