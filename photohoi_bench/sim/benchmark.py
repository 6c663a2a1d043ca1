"""Benchmark of the physics replay (not a test): steps per second, seconds per replay, and the
ratio of replay stepping to raw ``mj_step`` on the same compiled model.

    python -m photohoi_bench.sim.benchmark [--repeats 3]
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time

import numpy as np

from photohoi_bench.core.types import TrialConditions
from photohoi_bench.objects import build_object
from photohoi_bench.sim import SimConfig, replay
from photohoi_bench.sim.controls import control_scene as tabletop_scene
from photohoi_bench.sim.controls import scripted_grasp_and_carry, write_box_mesh
from photohoi_bench.sim.mujoco_backend import MujocoBackend

logger = logging.getLogger(__name__)


def raw_mj_step_rate(scene, seq, cond, config: SimConfig) -> tuple[float, int]:
    """Steps per second of bare ``mj_step(nstep=...)`` on the replay's model, driven along the
    same targets (held per recording interval, no recording, no Python per step)."""
    import mujoco

    from photohoi_bench.hand import default_rig
    from photohoi_bench.sim.replay import step_targets

    sim = MujocoBackend.build(scene, seq, cond, config)
    targets, _ = step_targets(seq, default_rig(seq.hand.side), sim.hinge_names, config)
    every = int(round(config.record_dt / config.timestep))
    m, d, k = sim.model, sim.data, sim.mocap_index
    t0 = time.perf_counter()
    for i in range(0, len(targets), every):
        j = min(len(targets), i + every) - 1
        d.mocap_pos[k], d.mocap_quat[k], d.ctrl[:] = targets.wrist_pos[j], targets.wrist_quat[j], targets.fingers[j]
        mujoco.mj_step(m, d, nstep=j - i + 1)
    return len(targets) / (time.perf_counter() - t0), len(targets)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    box = "mesh:" + write_box_mesh(tempfile.mkdtemp(prefix="photohoi_bench_"))
    config = SimConfig()
    for oid in ("can", box):
        scene = tabletop_scene(oid)
        seq = scripted_grasp_and_carry(scene, "obj", np.array([0.3, 0.0, 0.75]), obstacle_id="obstacle")
        cond = TrialConditions(mass_factor=0.5 / build_object(oid).mass_kg if not oid.startswith("mesh:") else 2.0)
        for backend in ("mujoco", "pybullet"):
            walls, rates = [], []
            for _ in range(args.repeats):
                res = replay(scene, seq, backend=backend, conditions=cond, config=config)
                t = res.config["timing"]
                walls.append(t["wall_s"])
                rates.append(t["steps"] / t["step_s"])
            line = (f"{oid.split('/')[-1]:>24s} {backend:8s} sequence {seq.num_frames / seq.hand.fps:.2f} s + settle "
                    f"{config.settle_time:.1f} s: {np.median(walls):.3f} s per replay, {np.median(rates):,.0f} steps/s")
            if backend == "mujoco":
                raw = np.median([raw_mj_step_rate(scene, seq, cond, config)[0] for _ in range(args.repeats)])
                line += (f", raw mj_step {raw:,.0f} steps/s; replay stepping / raw: {raw / np.median(rates):.2f}x, "
                         f"whole replay incl. build / raw: {np.median(walls) * raw / t['steps']:.2f}x")
            logger.info(line)


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the figures are the script's output
    main()
