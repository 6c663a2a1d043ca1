"""Open-loop equivalence on protocol trials (a check, not a test: it runs a method per trial).

    python -m photohoi_bench.envs.equivalence [--method photohoi-v2] [TRIAL_ID ...]

For each trial: the protocol trial of ``--method`` (its sequence, replay and verdict), then the
same sequence fed to the trial's :class:`~photohoi_bench.envs.trial_env.TrialEnv` as an open-loop
policy and judged from the episode; prints both verdicts, whether every condition agrees and how
far apart the object ends.
"""

from __future__ import annotations

import argparse
import logging

import numpy as np

logger = logging.getLogger(__name__)

DEFAULT_TRIALS = ("real-photo-v1/block/000", "real-photo-v1/can/000", "real-photo-v1/bottle/000",
                  "real-photo-v1/mug/000", "real-photo-v1/remote/000", "real-photo-v1/apple/000")


def check_trial(trial_id: str, method: str) -> dict:
    """{"trial_id", "replay": (tsr, scr, category), "env": (...), "conditions_agree", "final_distance_m"}
    (or {"trial_id", "skipped": reason} when the trial produced no replay)."""
    from photohoi_bench.envs import TrialEnv, run_episode
    from photohoi_bench.envs.open_loop import OpenLoopPolicy
    from photohoi_bench.protocol.spec import get_protocol, parse_trial_id
    from photohoi_bench.protocol.trial import _sim_conditions, execute_trial, judge_sequence

    spec = get_protocol(parse_trial_id(trial_id)[0]).spec_for(trial_id)
    out = execute_trial(spec, method, sim_displacement=False, verdict="single")  # the replay itself is compared
    if out.replay is None or out.evaluation is None:
        return {"trial_id": trial_id, "skipped": f"no replay ({out.result.failure_category})"}
    seq, true = out.sequence, out.true_scene
    policy = OpenLoopPolicy(seq)
    env = TrialEnv(true, seq.task, _sim_conditions(spec.conditions), policy.hand_start, trajectory=seq.object_trajectory,
                   duration_s=policy.duration_s, phases=seq.phases, trial_id=trial_id)
    try:
        run_episode(env, policy)
        ev, _ = judge_sequence(true, env.commanded_sequence(), env.recording())
        final = float(np.linalg.norm(env.recording().object_positions[-1] - out.replay.object_positions[-1]))
    finally:
        env.close()
    er = out.evaluation
    return {"trial_id": trial_id, "replay": (er.tsr, er.scr, er.failure_category), "env": (ev.tsr, ev.scr, ev.failure_category),
            "conditions_agree": [c.passed for c in ev.conditions] == [c.passed for c in er.conditions],
            "final_distance_m": final}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("trials", nargs="*", default=list(DEFAULT_TRIALS))
    ap.add_argument("--method", default="photohoi-v2")
    args = ap.parse_args()
    agree = 0
    for tid in args.trials:
        r = check_trial(tid, args.method)
        if "skipped" in r:
            logger.info("%s: skipped, %s", tid, r["skipped"])
            continue
        agree += r["replay"] == r["env"] and r["conditions_agree"]
        logger.info("%s: replay TSR/SCR/category %s | environment %s | every condition agrees: %s | objects end %.1f mm apart",
                    tid, r["replay"], r["env"], r["conditions_agree"], r["final_distance_m"] * 1000)
    logger.info("%d of %d trials: the same verdict and conditions", agree, len(args.trials))


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")  # the figures are the script's output
    main()
