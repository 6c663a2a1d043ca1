"""Is graspd-ref's success on the thin objects its grasp, or its object path and approach?

For each trial, graspd-ref is run as the protocol runs it; then its grasp (the same call, the same
seed, at the first pose of the planner's trajectory, which is the recovered object's pose as for
its own naive path) is composed into photohoi-v7's sequence (the planner's path, v5's approach
and release, ``compose_sequence`` with v7's motion settings) and judged. One JSON line per trial.

    python reports/real-photo-v1/photohoi-v7/graspd_grasp_in_v7.py real-photo-v1/spatula/004 ... --out FILE.jsonl
"""

from __future__ import annotations

import argparse
import json
import logging

import numpy as np

from photohoi_bench.hand import default_rig
from photohoi_bench.methods.contract import get_method
from photohoi_bench.methods.motion import compose_sequence
from photohoi_bench.methods.photohoi.method import PhotoHOIV7
from photohoi_bench.protocol.spec import get_protocol
from photohoi_bench.protocol.trial import execute_trial

logger = logging.getLogger("graspd_grasp_in_v7")


class V7WithGraspDGrasp(PhotoHOIV7):
    """photohoi-v7's sequence around graspd-ref's grasp (an exploration, not a method)."""

    def _synthesize(self, scene, task, trajectory, *, seed):
        r0, p0 = trajectory.rotation_matrices[0], trajectory.positions[0]
        grasp, _ = get_method("graspd-ref").grasp(scene, task, r0, p0, np.random.default_rng(int(seed)), int(seed))
        return compose_sequence(scene, task, trajectory, grasp, rig=default_rig(self.side), method=self.name,
                                side=self.side, config=self.motion, metadata={"seed": int(seed)})


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trials", nargs="+", help="trial ids, e.g. real-photo-v1/spatula/004")
    ap.add_argument("--out", required=True, help="JSON lines, appended")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    logger.setLevel(logging.INFO)
    protocol = get_protocol("real-photo-v1")
    with open(args.out, "a") as f:
        for tid in args.trials:
            spec = protocol.spec_for(tid)
            own = execute_trial(spec, "graspd-ref").result
            composed = execute_trial(spec, "photohoi-v7", method=V7WithGraspDGrasp()).result
            row = {"trial": tid, "graspd": [bool(own.tsr), own.failure_category],
                   "graspd_grasp_v7_path": [bool(composed.tsr), composed.failure_category]}
            f.write(json.dumps(row) + "\n")
            f.flush()
            logger.info("%s", row)


if __name__ == "__main__":
    main()
