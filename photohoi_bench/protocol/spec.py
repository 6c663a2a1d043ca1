"""Protocols: which trials a method faces, each derived deterministically from its seed.

``real-photo-v1`` (:data:`REAL_PHOTO_V1`): the 20 library objects x 100 trials = 2,000 trials per
method. Trial ``i`` of object ``o`` is ``real-photo-v1/<o>/<iii>`` (e.g. ``real-photo-v1/mug/007``)
and its :class:`~photohoi_bench.core.types.TrialSpec` is a pure function of
(protocol id, protocol seed, object, trial index): a numpy ``Generator`` seeded from a SHA-256 of
those four, never a global RNG. Any trial can therefore be derived (and re-run) alone, and a run
with any number of workers, or resumed after a crash, faces the same trials. The conditions do
not depend on the method: every method faces the same 2,000 trials (paired comparisons);
``TrialSpec.method`` only says whose trial it is.

Randomizations (per trial, drawn in this order from the trial's generator)
    - scene: uniformly among the protocol scenes in which the object (library id) is the
      interaction object of an instruction (every object is in at least two);
    - instruction variant: uniformly among that scene's instructions whose interaction object is
      an instance of the object;
    - object position jitter: uniform in [-POSITION_JITTER_M, POSITION_JITTER_M] (5 mm) along x
      and y, 0 along z (the object stays on the table); TRUE world, seen by the simulator and,
      through the recovered scene, by the method;
    - object yaw jitter: uniform in +-YAW_JITTER_DEG (5 deg) about the vertical (true world);
    - scale factor: uniformly one of SCALE_FACTORS (0.95, 1.0, 1.05) (true world). A small set on
      purpose: the judge's derived geometry of a scaled object (SDF grid, convex hulls) is cached
      on disk per distinct mesh, so a continuous scale would rebuild it in every trial (minutes
      for a cereal box);
    - mass factor: uniform in MASS_RANGE (0.8-1.25) (simulator only: the method sees no mass);
    - friction: uniform in FRICTION_RANGE (0.7-1.2), the sliding coefficient of every geom
      (simulator only);
    - recovery position noise: normal, sd RECOVERY_POSITION_SD_M (3 mm) per axis x, y, z,
      clipped at RECOVERY_CLIP_SD sd: the error of the recovered object position that the
      METHOD sees and the simulator does not (the z part is what support refinement removes);
    - recovery scale noise: normal around 1 with sd RECOVERY_SCALE_SD (2 %), clipped at
      RECOVERY_CLIP_SD sd (method only);
    - sampler seed: uniform 31-bit integer, the method's ``seed`` and the planner's RRT seed.

    Only the interaction object is randomised; the other scene objects stay where the scene file
    puts them. How the conditions are applied: :mod:`photohoi_bench.protocol.trial`.

Success Conditions
    TSR and SCR are judged by :func:`photohoi_bench.metrics.task.evaluate_task` on the physics
    replay of the TRUE scene; its module docstring lists every condition and threshold.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.registry import Registry
from photohoi_bench.core.types import TrialConditions, TrialSpec

__all__ = [
    "PROTOCOLS", "Protocol", "Randomization", "REAL_PHOTO_V1", "get_protocol", "parse_trial_id", "scene_pool",
]

#: the protocol seed of real-photo-v1 (fixed: changing it makes another protocol)
REAL_PHOTO_V1_SEED = 20_240_607
TRIALS_PER_OBJECT = 100
PROTOCOL_OBJECTS = ('mug', 'cup', 'bowl', 'plate', 'tray', 'bin', 'bottle', 'can', 'jar', 'cereal_box', 'banana',
                    'apple', 'orange', 'knife', 'spoon', 'spatula', 'sponge', 'remote', 'block', 'marker')
#: trial index width in trial ids (000-999)
TRIAL_INDEX_DIGITS = 3
SEED_BITS = 63  # trial seeds fit a signed 64-bit integer (SQLite)
SAMPLER_SEED_MAX = 2**31

_TRIAL_ID = re.compile(r"^(?P<protocol>[a-z0-9][a-z0-9._-]*)/(?P<object>[a-z0-9_]+)/(?P<index>\d+)$")


@dataclass(frozen=True)
class Randomization:
    """Ranges of the per-trial randomisation (see the module's "Randomizations"). SI units."""

    position_jitter_m: float = 0.005
    yaw_jitter_deg: float = 5.0
    scale_factors: tuple[float, ...] = (0.95, 1.0, 1.05)
    mass_range: tuple[float, float] = (0.8, 1.25)
    friction_range: tuple[float, float] = (0.7, 1.2)
    recovery_position_sd_m: float = 0.003
    recovery_scale_sd: float = 0.02
    recovery_clip_sd: float = 3.0

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.__dict__.items()}

    def draw(self, rng: np.random.Generator, sampler_seed_max: int = SAMPLER_SEED_MAX) -> TrialConditions:
        """One draw of the conditions from ``rng`` (order fixed; see the module docstring)."""
        j = self.position_jitter_m
        jitter = np.array([rng.uniform(-j, j), rng.uniform(-j, j), 0.0])
        yaw = float(np.radians(rng.uniform(-self.yaw_jitter_deg, self.yaw_jitter_deg)))
        scale = float(self.scale_factors[int(rng.integers(len(self.scale_factors)))])
        mass = float(rng.uniform(*self.mass_range))
        friction = float(rng.uniform(*self.friction_range))
        c = self.recovery_clip_sd
        noise = np.clip(rng.normal(0.0, 1.0, 3), -c, c) * self.recovery_position_sd_m
        scale_noise = float(1.0 + np.clip(rng.normal(0.0, 1.0), -c, c) * self.recovery_scale_sd)
        sampler_seed = int(rng.integers(0, sampler_seed_max))
        return TrialConditions(
            object_position_jitter=jitter,
            object_yaw_jitter=yaw,
            scale_factor=scale,
            mass_factor=mass,
            friction=friction,
            recovery_position_noise=noise,
            recovery_scale_noise=scale_noise,
            sampler_seed=sampler_seed,
        )


@functools.lru_cache(maxsize=8)
def _scene_pool(scenes_dir: str | None) -> dict[str, tuple[tuple[str, tuple[str, ...]], ...]]:
    from photohoi_bench.recover.scene_files import load_scene, scene_paths

    pool: dict[str, dict[str, list[str]]] = {}
    for sid in scene_paths(scenes_dir):
        scene = load_scene(sid, scenes_dir)
        for ins in scene.instructions:
            oid = scene.object(ins.task.interaction_object).object_id
            pool.setdefault(oid, {}).setdefault(sid, []).append(ins.instruction_id)
    return {oid: tuple((sid, tuple(sorted(ins))) for sid, ins in sorted(scenes.items())) for oid, scenes in pool.items()}


def scene_pool(scenes_dir: str | os.PathLike | None = None) -> dict[str, tuple[tuple[str, tuple[str, ...]], ...]]:
    """Object id -> sorted ((scene id, sorted instruction ids), ...) where it is the interaction object."""
    return _scene_pool(None if scenes_dir is None else str(scenes_dir))


def trial_seed(protocol_id: str, protocol_seed: int, object_id: str, trial_index: int) -> int:
    """The trial's 63-bit seed: SHA-256 of ``"<protocol>|<seed>|<object>|<index>"``."""
    digest = hashlib.sha256(f"{protocol_id}|{protocol_seed}|{object_id}|{trial_index}".encode()).digest()
    return int.from_bytes(digest[:8], "big") >> (64 - SEED_BITS)


def parse_trial_id(trial_id: str) -> tuple[str, str, int]:
    """``"real-photo-v1/mug/007"`` -> ("real-photo-v1", "mug", 7)."""
    m = _TRIAL_ID.match(trial_id or "")
    if m is None:
        raise SchemaError(f"trial id {trial_id!r}: expected '<protocol>/<object>/<index>', e.g. 'real-photo-v1/mug/007'")
    return m["protocol"], m["object"], int(m["index"])


@dataclass(frozen=True)
class Protocol:
    """A versioned set of trials: objects x trials_per_object, each from (seed, object, index)."""

    protocol_id: str
    seed: int
    objects: tuple[str, ...]
    trials_per_object: int = TRIALS_PER_OBJECT
    randomization: Randomization = field(default_factory=Randomization)
    description: str = ""
    scenes_dir: str | None = None

    def trial_id(self, object_id: str, trial_index: int) -> str:
        return f"{self.protocol_id}/{object_id}/{trial_index:0{TRIAL_INDEX_DIGITS}d}"

    def _check(self, object_id: str, trial_index: int) -> None:
        if object_id not in self.objects:
            raise SchemaError(f"{self.protocol_id}: object {object_id!r} is not in the protocol (objects: {', '.join(self.objects)})")
        if not 0 <= int(trial_index) < 10**TRIAL_INDEX_DIGITS:
            raise SchemaError(f"{self.protocol_id}: trial index {trial_index} out of range [0, {10**TRIAL_INDEX_DIGITS})")

    def trial_spec(self, object_id: str, trial_index: int, method: str = "") -> TrialSpec:
        """The spec of trial ``trial_index`` of ``object_id`` (a pure function of its arguments)."""
        self._check(object_id, trial_index)
        seed = trial_seed(self.protocol_id, self.seed, object_id, int(trial_index))
        rng = np.random.default_rng(np.random.SeedSequence(seed))
        pool = scene_pool(self.scenes_dir).get(object_id)
        if not pool:
            raise SchemaError(f"{self.protocol_id}: no scene has {object_id!r} as an interaction object")
        scene_id, instructions = pool[int(rng.integers(len(pool)))]
        instruction_id = instructions[int(rng.integers(len(instructions)))]
        conditions = self.randomization.draw(rng)
        return TrialSpec(protocol=self.protocol_id, trial_id=self.trial_id(object_id, trial_index), method=method,
                         object_id=object_id, trial_index=int(trial_index), scene_id=scene_id,
                         instruction_id=instruction_id, seed=seed, conditions=conditions)

    def spec_for(self, trial_id: str, method: str = "") -> TrialSpec:
        """The spec of ``trial_id`` (``"<protocol>/<object>/<index>"``)."""
        protocol_id, object_id, index = parse_trial_id(trial_id)
        if protocol_id != self.protocol_id:
            raise SchemaError(f"trial id {trial_id!r} belongs to protocol {protocol_id!r}, not {self.protocol_id!r}")
        return self.trial_spec(object_id, index, method)

    def trial_specs(self, trials_per_object: int | None = None, method: str = "",
                    objects: tuple[str, ...] | None = None) -> Iterator[TrialSpec]:
        """Every trial, object-major in protocol order (``trials_per_object`` default: the protocol's)."""
        n = self.trials_per_object if trials_per_object is None else int(trials_per_object)
        if n < 1:
            raise SchemaError(f"trials_per_object: expected >= 1, got {n}")
        for oid in objects or self.objects:
            for i in range(n):
                yield self.trial_spec(oid, i, method)

    def first_trials(self, n: int, start: int = 0) -> list[TrialSpec]:
        """Trials ``start`` .. ``start + n - 1`` of the runner's order (trial index 0 of every
        object, then index 1, ...): a prefix that samples every object evenly."""
        if n < 0 or start < 0:
            raise SchemaError(f"first_trials: expected n, start >= 0, got {n}, {start}")
        k = len(self.objects)
        return [self.trial_spec(self.objects[j % k], j // k) for j in range(start, start + n)]

    def to_dict(self) -> dict:
        return {"protocol_id": self.protocol_id, "seed": self.seed, "objects": list(self.objects),
                "trials_per_object": self.trials_per_object, "randomization": self.randomization.to_dict(),
                "description": self.description}


REAL_PHOTO_V1 = Protocol(
    protocol_id="real-photo-v1",
    seed=REAL_PHOTO_V1_SEED,
    objects=PROTOCOL_OBJECTS,
    trials_per_object=TRIALS_PER_OBJECT,
    description="20 objects x 100 trials in the 30 recovered real-photo scenes, randomised per trial",
)

#: protocol id -> Protocol
PROTOCOLS: Registry[Protocol] = Registry("protocol")
PROTOCOLS.register(REAL_PHOTO_V1.protocol_id, REAL_PHOTO_V1, objects=len(PROTOCOL_OBJECTS),
                   trials_per_object=TRIALS_PER_OBJECT, description=REAL_PHOTO_V1.description)


def get_protocol(protocol_id: str) -> Protocol:
    """The protocol registered as ``protocol_id`` (did-you-mean error if unknown)."""
    return PROTOCOLS.get(protocol_id)
