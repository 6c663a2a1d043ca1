"""Benchmark of the trial environment (not a test): the cost of ``TrialEnv.step`` against raw
``mj_step`` of the same compiled model (issue #21's goal: <= 1.3x).

    python -m photohoi_bench.envs.benchmark [--repeats 3]

Both drive the same model through a scripted grasp-and-carry (the open-loop policy of the
sequence), the same physics steps:

- raw: one ``mj_step`` per physics step with the per-step targets the environment applied
  (logged during its episode) written to the mocap body and the servos: the same physics, with
  no interpolation, grip controller, recording or observation;
- env: ``TrialEnv.step`` per control period (per-step interpolation of the targets, the judge's
  grip controller, event detection and recording on the replay's schedule, the observation);
  the policy's own time is not counted. Reported for the grip engaged as the replay engages it
  (the grip controller runs every physics step) and with the grip action held at 0.
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time

import numpy as np

from photohoi_bench.core.types import TrialConditions
from photohoi_bench.envs import TrialEnv
from photohoi_bench.envs.open_loop import OpenLoopPolicy
from photohoi_bench.objects import build_object
from photohoi_bench.sim import SimConfig
from photohoi_bench.sim.controls import control_scene, scripted_grasp_and_carry, write_box_mesh

logger = logging.getLogger(__name__)
GRIP = -1  # the grip entry of the action vector


def _episode(scene, seq, cond, config, grip: bool) -> tuple[float, float, int]:
    """(env stepping s, raw mj_step s, physics steps) of one episode and of the raw loop that
    applies the very per-step targets the environment applied (so that both compute the same
    physics: the same contacts, the same solver work)."""
    import mujoco

    policy = OpenLoopPolicy(seq, config)
    env = TrialEnv(scene, seq.task, cond, policy.hand_start, trajectory=seq.object_trajectory,
                   duration_s=policy.duration_s, phases=seq.phases, config=config)
    ts = env.reset()
    applied = []
    backend_step = env.sim.step_rows

    def logged(wrist_pos, wrist_quat, fingers):  # what the environment hands MuJoCo, logged outside the timed region
        t1 = time.perf_counter()
        applied.append((wrist_pos, wrist_quat, fingers))
        logged.cost += time.perf_counter() - t1
        return backend_step(wrist_pos, wrist_quat, fingers)

    logged.cost = 0.0
    env.sim.step_rows = logged
    env_s = 0.0
    while not ts.last():
        a = policy(ts)
        if not grip:
            a[GRIP] = 0.0
        t0 = time.perf_counter()
        ts = env.step(a)
        env_s += time.perf_counter() - t0
    env_s -= logged.cost
    steps = env._steps
    env.reset()  # a fresh model and data for the raw loop
    m, d, k = env.sim.model, env.sim.data, env.sim.mocap_index
    mj_step = mujoco.mj_step
    wp, wq, fg = (np.concatenate(rows) for rows in zip(*applied))
    t0 = time.perf_counter()
    for i in range(len(wp)):
        d.mocap_pos[k] = wp[i]
        d.mocap_quat[k] = wq[i]
        d.ctrl[:] = fg[i]
        mj_step(m, d)
    raw_s = time.perf_counter() - t0
    env.close()
    return env_s, raw_s, steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    box = "mesh:" + write_box_mesh(tempfile.mkdtemp(prefix="photohoi_bench_"))
    config = SimConfig()
    target = np.array([0.3, 0.0, 0.75])
    for oid in ("can", box):
        scene = control_scene(oid)
        seq = scripted_grasp_and_carry(scene, "obj", target, obstacle_id="obstacle")
        cond = TrialConditions(mass_factor=0.5 / build_object(oid).mass_kg if not oid.startswith("mesh:") else 2.0)
        for grip in (True, False):
            runs = [_episode(scene, seq, cond, config, grip) for _ in range(args.repeats)]
            env_s = float(np.min([r[0] for r in runs]))  # the least disturbed run of each (a shared CPU)
            raw_s = float(np.min([r[1] for r in runs]))
            steps = runs[0][2]
            logger.info(f"{oid.split('/')[-1]:>24s} grip {'on ' if grip else 'off'}: {steps} physics steps, "
                        f"env {steps / env_s:,.0f} steps/s, raw mj_step {steps / raw_s:,.0f} steps/s; "
                        f"env / raw {env_s / raw_s:.2f}x")


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the figures are the script's output
    main()
