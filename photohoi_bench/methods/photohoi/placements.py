"""Which protocol trials have power placements: where photohoi-v7 differs from photohoi-v6.

v7 adds its starts only where an object has no power placement
(:func:`~photohoi_bench.methods.photohoi.method.power_placements`, P = 0); everywhere else its
sequence is v6's bit for bit. This script computes P on every trial as the method sees it (the
recovered scene after support refinement and the planner's first object pose:
:func:`.benchmark.trial_inputs`), so that a reader can check on which trials a run of v7 can differ from v6's.
Trials whose plan fails are reported as ``"plan"`` (no method synthesises there).

    python -m photohoi_bench.methods.photohoi.placements --objects mug,tray --out counts.json

A census script, not a test; like :mod:`.benchmark` it imports the protocol (a later stage).
"""

from __future__ import annotations

import argparse
import json
import logging
from collections import Counter

logger = logging.getLogger(__name__)


def placement_census(objects=None, trials_per_object: int | None = None, protocol_id: str = "real-photo-v1"
                     ) -> dict[str, int | str]:
    """{trial_id: P (the number of power placements) or "plan" (the plan failed)} of the protocol's
    trials of ``objects`` (default all), trial indices ``0 .. trials_per_object - 1`` (default the
    protocol's)."""
    from photohoi_bench.core.errors import PlanningError
    from photohoi_bench.hand import default_rig
    from photohoi_bench.methods.photohoi.benchmark import trial_inputs
    from photohoi_bench.methods.photohoi.method import (power_placements, scaled_hull_vertices,
                                                           support_in_object_frame)
    from photohoi_bench.protocol.spec import get_protocol

    protocol = get_protocol(protocol_id)
    rig = default_rig("right")
    out: dict[str, int | str] = {}
    for spec in protocol.trial_specs(trials_per_object or protocol.trials_per_object, objects=objects):
        try:
            refined, task, trajectory, _ = trial_inputs(spec)
        except PlanningError:
            out[spec.trial_id] = "plan"
            continue
        obj = refined.object(task.interaction_object)
        hull_vertices = scaled_hull_vertices(obj.object_id, tuple(sorted(dict(obj.params or {}).items())), obj.pose.scale)
        out[spec.trial_id] = len(power_placements(rig, hull_vertices, support_in_object_frame(refined, trajectory))[0])
    return out


def main(argv=None) -> None:  # pragma: no cover - a census script
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", default=None, help="comma-separated protocol objects (default all)")
    p.add_argument("--trials-per-object", type=int, default=None)
    p.add_argument("--out", default=None, help="write {trial_id: P} to this JSON file")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    logger.setLevel(logging.INFO)  # this script's lines, not every stage's log
    counts = placement_census(args.objects.split(",") if args.objects else None, args.trials_per_object)
    by_object: dict[str, Counter] = {}
    for trial_id, p_count in counts.items():
        by_object.setdefault(trial_id.split("/")[1], Counter())[str(p_count)] += 1
    for obj, c in by_object.items():
        logger.info("%-12s %s", obj, ", ".join(f"P={k}: {v}" for k, v in sorted(c.items())))
    logger.info("trials with P = 0 (v7 differs from v6 there): %d of %d", sum(v == 0 for v in counts.values()), len(counts))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(counts, f, indent=0, sort_keys=True)


if __name__ == "__main__":  # pragma: no cover
    main()
