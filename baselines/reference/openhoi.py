"""``openhoi-ref``: a reference re-implementation of the core idea of OpenHOI (Zhang et al.,
"OpenHOI: Open-World Hand-Object Interaction Synthesis with Multimodal Large Language Model",
2025), **not the published model** (no code, MLLM or weights of it are used).

The core idea kept (paper Sec. "Related Work": OpenHOI "supports free-form instructions and
unseen objects"; PhotoHOI's contact prior is "inspired by" its task-conditioned contact,
Sec. "Hand Motion Synthesis"): affordance-grounded contact, a diffusion grasp sampler
conditioned on it, and a physical refinement step. Here:

1. **affordance**: the coarse affordance labels of the interaction object for the parsed action
   (``objects.affordance.affordance_classes``: part-based TARGET / NEUTRAL / AVOID, the labels the
   data engine conditions on), the TARGET mask as a per-point channel; this stands in for
   OpenHOI's MLLM affordance grounding;
2. **diffusion**: a :class:`~.models.GraspDiffusion` with that channel (trained on the project's
   grasp data, :mod:`.train`), ``N_SAMPLES`` samples from the trial's seed (10 DDIM steps);
3. **physical refinement**: ``REFINE_STEPS`` Adam steps of the contact / penetration energy of
   :mod:`.optimise` on every sample (object hulls and the support), the lowest energy kept.

Object motion: OpenHOI plans the interaction (its MLLM decomposes the task), so the method takes
the project's planned trajectory (``plans_own_trajectory = False``: the planner's collision-
checked path to the target pose) — it gets the same recovered, support-refined scene as every
method; what it lacks against PhotoHOI is the learned grasp manifold with latent optimisation and
the scene-aware approach (``compose_sequence(check_collisions=False)``).
"""

from __future__ import annotations

import numpy as np
import torch

from photohoi_bench.methods.motion import Grasp

from baselines.reference.base import ReferenceMethod
from baselines.reference.common import action_index, object_cloud, point_features, vector_to_world_grasp
from baselines.reference.optimise import RefineWeights, object_field, refine_grasps

__all__ = ["OpenHOIRef"]

N_SAMPLES = 4
REFINE_STEPS = 25
_TARGET = 2


class OpenHOIRef(ReferenceMethod):
    """Reference re-implementation of OpenHOI's core idea (module docstring); not the published model."""

    name = "openhoi-ref"
    version = "1.0"
    plans_own_trajectory = False

    def __init__(self, weights_dir: str | None = None, n_samples: int = N_SAMPLES, refine_steps: int = REFINE_STEPS) -> None:
        super().__init__()
        self.weights_dir, self.n_samples, self.refine_steps = weights_dir, n_samples, refine_steps

    def grasp(self, scene, task, r0, p0, rng, seed):
        from baselines.reference.learned import load_diffusion

        model = load_diffusion("openhoi", 1, self.weights_dir)
        obj = scene.object(task.interaction_object)
        cloud = object_cloud(obj)
        target = (cloud.affordance[action_index(task.action)] == _TARGET).astype(np.float32)
        k = self.n_samples
        feats = point_features(np.repeat(cloud.points[None], k, 0), np.repeat(cloud.normals[None], k, 0),
                               np.repeat(target[None], k, 0))
        gen = torch.Generator().manual_seed(int(seed))
        xs = model.sample(feats, torch.full((k,), action_index(task.action)), gen).numpy()
        grasps = [vector_to_world_grasp(self.rig, x, cloud, r0, p0) for x in xs]
        res = refine_grasps(self.rig, np.stack([g.euler for g in grasps]), np.stack([g.wrist_rotation for g in grasps]),
                            np.stack([g.wrist_position for g in grasps]), object_field(obj, r0, p0),
                            float(scene.support.top_height), steps=self.refine_steps, weights=RefineWeights())
        best = int(np.argmin(res.energy))
        info = {"openhoi_samples": k, "openhoi_refine_steps": self.refine_steps, "openhoi_energy": float(res.energy[best]),
                "openhoi_affordance_points": int(target.sum())}
        return Grasp(res.wrist_rotation[best], res.wrist_position[best], res.euler[best]), info
