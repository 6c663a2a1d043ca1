"""The Method contract (dm_control ``rl/control.py`` style: small).

A method under test turns the recovered scene, the parsed task and (optionally) the planner's
object trajectory into an :class:`~photohoi_bench.core.types.HOISequence`::

    class MyMethod(Method):
        name = "my-method-v1"
        version = "1"

        def synthesize(self, scene, task, trajectory, *, seed):
            ...
            return HOISequence(...)

    METHODS.register("my-method-v1", "my_package.my_module:MyMethod")

Rules the protocol relies on:

- ``synthesize`` is deterministic given its arguments; all randomness comes from ``seed`` (the
  trial's sampler seed, see the protocol's "Randomizations"), e.g.
  ``np.random.default_rng(seed)``, never a global RNG.
- ``trajectory`` is the planned :class:`~photohoi_bench.core.types.ObjectTrajectory` of the
  interaction object (``photohoi_bench.plan``), or None when the method sets
  ``plans_own_trajectory = True`` (it then plans the object motion itself).
- **The method never consults the judge**: nothing in ``methods/`` (or ``baselines/``) imports
  ``sim/`` or ``metrics/``. A method that peeks at the physics it is judged by makes the
  benchmark meaningless.
- It raises any exception (ideally :class:`SynthesisError`) when it cannot produce a sequence;
  the protocol records the trial as failed with category ``synthesis`` and goes on.
"""

from __future__ import annotations

import abc

from photohoi_bench.core.errors import PhotoHOIError
from photohoi_bench.core.types import HOISequence, ObjectTrajectory, Scene, TaskSpec

__all__ = ["Method", "SynthesisError", "get_method"]


class SynthesisError(PhotoHOIError, RuntimeError):
    """A method could not synthesise a sequence for this scene and task."""


class Method(abc.ABC):
    """A hand-object interaction synthesis method under test.

    Attributes:
        name: the registry id, versioned where results depend on it (``photohoi-v1``).
        version: the implementation's version string (recorded with every run).
        plans_own_trajectory: True if the method wants ``trajectory=None`` (it plans itself).
    """

    name: str = ""
    version: str = ""
    plans_own_trajectory: bool = False

    @abc.abstractmethod
    def synthesize(self, scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory | None, *, seed: int) -> HOISequence:
        """The HOISequence doing ``task`` in ``scene`` (the recovered scene, as the method sees it).

        Args:
            scene: the recovered scene after support refinement (recovery noise included).
            task: the parsed task (scene instance ids).
            trajectory: the planned object trajectory, or None for methods that plan their own.
            seed: the trial's sampler seed; the only source of randomness.
        """


def get_method(name: str) -> Method:
    """An instance of the method registered as ``name`` (did-you-mean error if unknown): a
    :class:`Method`, or a :class:`~photohoi_bench.methods.policy.PolicyMethod`."""
    from photohoi_bench.methods.policy import PolicyMethod
    from photohoi_bench.methods.registry import METHODS

    entry = METHODS.get(name)
    method = entry() if isinstance(entry, type) else entry
    if not isinstance(method, (Method, PolicyMethod)):
        raise TypeError(f"method {name!r}: the registry entry is {type(method).__name__}, not a photohoi_bench Method")
    return method
