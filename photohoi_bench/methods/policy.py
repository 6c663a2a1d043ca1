"""The PolicyMethod contract: methods that act in physics rather than hand in a sequence.

A kinematic :class:`~photohoi_bench.methods.contract.Method` returns a finished HOISequence that
the judge replays. A policy method returns a :class:`Policy`, which the protocol runs in the
trial's environment (:class:`photohoi_bench.envs.trial_env.TrialEnv`: the TRUE scene, the
replay's physics) as a closed loop: each control tick (``DEFAULT_CONTROL_HZ``, 30 Hz) it gets
the observation (a dict of arrays: hand, objects, contact flags, task) and returns an action
(:func:`make_action`: wrist target pose, finger servo targets in the rig's hinge order, grip
engagement of the judge's grip controller)::

    class MyPolicyMethod(PolicyMethod):
        name = "my-policy-v1"

        def make_policy(self, scene, task, trajectory, *, seed):
            return MyPolicy(...)      # a Policy: hand_start, duration_s, reset(), __call__(timestep)

    METHODS.register("my-policy-v1", "my_package.my_module:MyPolicyMethod", kind="policy")

The rules of kinematic methods hold: deterministic given ``seed``; ``scene`` is the method's
view (recovery noise included), ``trajectory`` the planner's object path (None with
``plans_own_trajectory``); **no import of the judge**: nothing here imports ``sim/``,
``envs/`` or ``metrics.task``, a policy sees the physics only through observations. The
episode is judged like a replay (:mod:`photohoi_bench.protocol.policy_trial`): the commanded
hand at every tick is the episode's kinematic sequence (IV/ID/CR and the kinematic conditions
are measured on it), ``Policy.trajectory`` (default: the plan) is the object path the tracking
conditions compare the simulated object with, ``Policy.phases`` (optional, over the ticks)
mark the grasp and manipulation windows.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.types import ObjectTrajectory, Phase, Scene, TaskSpec

__all__ = ["DEFAULT_CONTROL_HZ", "HandStart", "Policy", "PolicyMethod", "is_policy_method", "make_action",
           "normalise_action", "split_action"]

#: the environment's control rate (Hz): the frame rate of sequences
DEFAULT_CONTROL_HZ = 30.0
WRIST_POS, WRIST_QUAT, GRIP = slice(0, 3), slice(3, 7), -1


@dataclass(frozen=True)
class HandStart:
    """The hand at reset: wrist_pos (3,) m, wrist_quat (4,) wxyz, fingers (J,) hinge angles (rad,
    order of ``photohoi_bench.hand.hinge_names``); side and scale of the rig."""

    wrist_pos: np.ndarray
    wrist_quat: np.ndarray
    fingers: np.ndarray
    side: str = "right"
    scale: float = 1.0


def make_action(wrist_pos, wrist_quat, fingers, grip: float = 0.0) -> np.ndarray:
    """The flat action ``(3 + 4 + J + 1,)``: wrist_pos (3,) m and wrist_quat (4,) wxyz (the wrist
    target at the end of the control period), fingers (J,) rad (servo targets, hinge order),
    grip in [0, 1] (engagement of the judge's grip controller on top of the finger targets)."""
    return np.concatenate([np.asarray(wrist_pos, np.float64), np.asarray(wrist_quat, np.float64),
                           np.asarray(fingers, np.float64), [float(grip)]])


def split_action(action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(wrist_pos (3,), wrist_quat (4,) unit wxyz, fingers (J,), grip clipped to [0, 1]), views
    of a normalised copy of ``action``."""
    return normalise_action(np.array(action, np.float64))


def normalise_action(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """:func:`split_action` in place: the quaternion of the action ``a`` (float64) made unit
    (identity when zero) and its grip clipped to [0, 1], written into ``a``; returns the views
    (wrist_pos, wrist_quat, fingers) and the grip."""
    q = a[WRIST_QUAT]
    n = math.sqrt(float(q.dot(q)))  # np.linalg.norm's value, without its dispatch (a control period's cost)
    if n > 0:
        q /= n
    else:
        q[:] = (1.0, 0.0, 0.0, 0.0)
    grip = min(max(float(a[GRIP]), 0.0), 1.0)
    a[GRIP] = grip
    return a[WRIST_POS], q, a[7:GRIP], grip


class Policy(abc.ABC):
    """What a policy method returns: where the hand starts, how long it acts, and the map from
    observations to actions.

    Attributes:
        hand_start: the hand at reset (None: the environment's home pose above the object).
        duration_s: the controlled time of the episode (the judge's settle follows).
        trajectory: the object path the policy carries out (None: the planner's); read again
            after the episode, so a policy that adapts its path to what it observed declares it.
        phases: phases over the control ticks (``duration_s * control_hz + 1`` frames), or ().
    """

    hand_start: HandStart | None = None
    duration_s: float = 6.0
    trajectory: ObjectTrajectory | None = None
    phases: tuple[Phase, ...] = ()

    def reset(self) -> None:
        """Called before the first step of an episode."""

    @abc.abstractmethod
    def __call__(self, timestep) -> np.ndarray:
        """The action (:func:`make_action`) for a ``dm_env.TimeStep`` (its ``observation``)."""


class PolicyMethod(abc.ABC):
    """A method under test that returns a :class:`Policy` (module docstring).

    Attributes:
        name / version / plans_own_trajectory: as :class:`~photohoi_bench.methods.contract.Method`.
    """

    name: str = ""
    version: str = ""
    plans_own_trajectory: bool = False
    kind = "policy"

    @abc.abstractmethod
    def make_policy(self, scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory | None, *, seed: int) -> Policy:
        """The policy doing ``task`` in ``scene`` (the method's view of the recovered scene)."""


def is_policy_method(method) -> bool:
    """Whether the protocol runs ``method`` as a policy (it has ``make_policy``)."""
    return isinstance(method, PolicyMethod) or callable(getattr(method, "make_policy", None))
