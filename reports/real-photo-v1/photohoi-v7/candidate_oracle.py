"""Judge every one of photohoi-v7's candidates on some protocol trials, not only the one it keeps.

Is the limit on an object the candidates (none would hold) or the selection (one would, another
was kept)? For each trial the method's candidates are built once; each is then composed into a
sequence (the method's own approach, carry and release) and judged like a protocol trial. One
JSON line per candidate: its kind, the method's own tests (path feasibility, depth in the hulls,
opposition, closure epsilon) and the judge's verdict.

    python reports/real-photo-v1/photohoi-v7/candidate_oracle.py real-photo-v1/banana/007 ... --out FILE.jsonl

``--starts-only``: an exploration, not a method: the power placements (hence the wraps) are
removed, so that v7's starts round the object join the head's candidates everywhere, and only the
starts are judged (would the starts help the thin objects, where v7 has wraps and no starts?).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
from unittest import mock

import numpy as np

from photohoi_bench.methods.photohoi import method as photohoi_method
from photohoi_bench.methods.photohoi.method import PhotoHOIV7, select_candidate
from photohoi_bench.protocol.spec import get_protocol
from photohoi_bench.protocol.trial import execute_trial

logger = logging.getLogger("candidate_oracle")


class PhotoHOIV7Forced(PhotoHOIV7):
    """photohoi-v7 whose kept candidate is ``force`` (None: v7's own choice); the candidates of
    the last trial are memoised, so that judging each costs a composition and a replay."""

    force: int | None = None

    def __init__(self) -> None:
        super().__init__()
        self._memo: dict = {}
        self.last = None

    def candidates_in_object_frame(self, *args):
        key = repr(args)
        if key not in self._memo:
            self._memo = {key: super().candidates_in_object_frame(*args)}
        return self._memo[key]

    def grasp_in_object_frame(self, object_id, params, scale, action, support, seed, feasible=None):
        c = self.candidates_in_object_frame(object_id, params, scale, action, support, seed)
        ok = np.asarray(feasible(c["euler"], c["wrist_r"], c["wrist_t"]), bool)
        self.last = (c, ok)
        best = select_candidate(c, ok, prefer_wraps=self.palm_wraps) if self.force is None else self.force
        return c["euler"][best], c["wrist_r"][best], c["wrist_t"][best], {"candidate": int(best),
                                                                          "candidate_kind": str(c["kind"][best])}


def _no_power_placements(rig, hull_vertices, support):
    return np.zeros((0, 3, 3)), np.zeros((0, 3))


def candidate_rows(trial_id: str, protocol_id: str = "real-photo-v1", starts_only: bool = False):
    """Yield one dict per candidate of ``trial_id``: the method's tests and the judge's verdict
    (``starts_only``: see the module docstring)."""
    patch = mock.patch.object(photohoi_method, "power_placements", _no_power_placements) if starts_only \
        else contextlib.nullcontext()
    with patch:
        yield from _candidate_rows(trial_id, protocol_id, starts_only)


def _candidate_rows(trial_id: str, protocol_id: str, starts_only: bool):
    spec = get_protocol(protocol_id).spec_for(trial_id)
    method = PhotoHOIV7Forced()
    kept = execute_trial(spec, method.name, method=method)
    if kept.sequence is None:  # the plan failed: no candidates
        return
    c, ok = method.last
    chosen = kept.sequence.metadata["candidate"]
    for i in range(len(c["euler"])):
        if starts_only and c["kind"][i] != "start":
            continue
        if i == chosen:
            r = kept.result
        else:
            method.force = i
            r = execute_trial(spec, method.name, method=method).result
        cl = c["closures"][i]
        e = float(c["energies"][i])
        yield {"trial": trial_id, "candidate": i, "kept": i == chosen, "kind": str(c["kind"][i]),
               "feasible": bool(ok[i]), "depth_mm": round(1000 * float(c["depth"][i]), 1), "opposed": bool(cl.opposed),
               "epsilon": round(float(cl.epsilon), 3), "digits": list(cl.digits),
               "energy": round(e, 3) if np.isfinite(e) else None,
               "tsr": bool(r.tsr), "scr": bool(r.scr), "failure_category": r.failure_category}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trials", nargs="+", help="trial ids, e.g. real-photo-v1/banana/007")
    ap.add_argument("--out", required=True, help="JSON lines, appended")
    ap.add_argument("--starts-only", action="store_true", help="no power placements; judge only the starts")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    logger.setLevel(logging.INFO)
    with open(args.out, "a") as f:
        for tid in args.trials:
            rows = list(candidate_rows(tid, starts_only=args.starts_only))
            for row in rows:
                f.write(json.dumps(row) + "\n")
            f.flush()
            logger.info("%s: %d candidates, %d hold (TSR), kept %s", tid, len(rows), sum(r["tsr"] for r in rows),
                        [r["candidate"] for r in rows if r["kept"]])


if __name__ == "__main__":
    main()
