"""Planning time and replanning rate over every scene instruction (the issue's benchmark figures).

``python -m photohoi_bench.plan.benchmark`` logs one line per instruction and the summary;
:func:`benchmark_scene_instructions` returns it. The ground-truth TaskSpecs are planned (the
parser is measured separately); planning scenes (hulls) are built outside the timed region, and
one untimed warm-up plan absorbs first-call costs (imports, ray-engine set-up).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from photohoi_bench.core.errors import PlanningError

logger = logging.getLogger(__name__)


def benchmark_scene_instructions(scenes_dir=None) -> dict:
    """{"n", "planned", "failures": [(scene, instruction, reason)], "median_ms", "p95_ms", "max_ms", "replanned", "replanning_rate"}."""
    from photohoi_bench.plan.collision import PlanningScene
    from photohoi_bench.plan.planner import plan_object_trajectory
    from photohoi_bench.recover.scene_files import load_scene, scene_paths

    times, replanned, failures, n = [], 0, [], 0
    warmed = False
    for sid in scene_paths(scenes_dir):
        scene = load_scene(sid, scenes_dir)
        ps = PlanningScene.from_scene(scene)
        if not warmed:
            try:
                plan_object_trajectory(ps, scene.instructions[0].task, scene.camera)
            except PlanningError:
                pass
            warmed = True
        for ins in scene.instructions:
            n += 1
            t = time.perf_counter()
            try:
                res = plan_object_trajectory(ps, ins.task, scene.camera)
            except PlanningError as exc:
                failures.append((sid, ins.instruction_id, exc.reason))
                logger.info("%s %s: %s", sid, ins.text, exc)
                continue
            dt = time.perf_counter() - t
            times.append(dt)
            replanned += res.replanned
            logger.info("%s %-48s %7.1f ms  %s", sid, ins.text, 1e3 * dt, res.strategy)
    t_ms = 1e3 * np.asarray(times)
    return {
        "n": n,
        "planned": len(times),
        "failures": failures,
        "median_ms": float(np.median(t_ms)),
        "p95_ms": float(np.percentile(t_ms, 95)),
        "max_ms": float(t_ms.max()),
        "replanned": int(replanned),
        "replanning_rate": replanned / max(len(times), 1),
    }


if __name__ == "__main__":  # pragma: no cover
    import json

    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logger.info(json.dumps(benchmark_scene_instructions(), indent=1))
