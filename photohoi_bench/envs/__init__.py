"""Protocol trials as ``dm_env`` environments, for physics-based policies (issue #21).

- :mod:`~photohoi_bench.envs.trial_env`: :class:`TrialEnv`, one trial's true scene with the
  replay's physics, observations and actions at a documented control rate;
- :mod:`~photohoi_bench.envs.open_loop`: a kinematic sequence as an open-loop policy (the replay
  through the environment);
- :func:`run_episode`: drive an environment with a policy to the end of the episode.

This stage sits above ``sim/``: a policy method never imports it, it only sees observations.
"""

from __future__ import annotations

from photohoi_bench.envs.trial_env import DEFAULT_CONTROL_HZ, DEFAULT_DURATION_S, HandStart, TrialEnv, home_hand_start
from photohoi_bench.methods.policy import make_action, split_action

__all__ = ["DEFAULT_CONTROL_HZ", "DEFAULT_DURATION_S", "HandStart", "TrialEnv", "home_hand_start", "make_action",
           "run_episode", "split_action"]


def run_episode(env: TrialEnv, policy, max_steps: int | None = None):
    """Reset ``env`` and step it with ``policy(timestep) -> action`` until the episode ends;
    returns the last TimeStep."""
    ts = env.reset()
    n = 0
    while not ts.last():
        ts = env.step(policy(ts))
        n += 1
        if max_steps is not None and n >= max_steps:
            break
    return ts
