"""``diffh2o-ref``: a reference re-implementation of the core idea of DiffH2O (Christen et al.,
"DiffH2O: Diffusion-Based Synthesis of Hand-Object Interactions from Textual Descriptions",
SIGGRAPH Asia 2024), **not the published model** (no code or weights of it are used).

The core idea kept (paper Sec. "Related Work": DiffH2O "generates one- or two-handed
interactions from language and object geometry"): a denoising diffusion model over the hand's
grasp, conditioned on an encoding of the object's geometry and on the instruction. Here the
grasp is the 54-d vector of :mod:`.common` (articulation 45, wrist rot6d, wrist position in the
object's model frame), the geometry a PointNet code of 256 surface samples, the instruction its
parsed action (one-hot; the offline parser's action is what the text carries for a grasp); a
:class:`~.models.GraspDiffusion` trained on the project's grasp data (:mod:`.train`), sampled
with 10 deterministic DDIM steps from noise drawn from the trial's seed. DiffH2O's grasp and
motion stages are reduced to the grasp: the object motion is the naive path (:mod:`.naive_path`;
DiffH2O plans no scene-aware object motion) and the hand rides with the object
(``compose_sequence``, no approach collision check). The sample is used as it comes (joint
angles projected into the rig's limits): no physical refinement.
"""

from __future__ import annotations

import torch

from baselines.reference.base import ReferenceMethod
from baselines.reference.common import action_index, object_cloud, point_features, vector_to_world_grasp

__all__ = ["DiffH2ORef"]


class DiffH2ORef(ReferenceMethod):
    """Reference re-implementation of DiffH2O's core idea (module docstring); not the published model."""

    name = "diffh2o-ref"
    version = "1.0"
    plans_own_trajectory = True

    def __init__(self, weights_dir: str | None = None) -> None:
        super().__init__()
        self.weights_dir = weights_dir

    def grasp(self, scene, task, r0, p0, rng, seed):
        from baselines.reference.learned import load_diffusion

        model = load_diffusion("diffh2o", 0, self.weights_dir)
        cloud = object_cloud(scene.object(task.interaction_object))
        feats = point_features(cloud.points[None], cloud.normals[None])
        gen = torch.Generator().manual_seed(int(seed))
        x = model.sample(feats, torch.tensor([action_index(task.action)]), gen)[0].numpy()
        return vector_to_world_grasp(self.rig, x, cloud, r0, p0), {"diffusion_sample_steps": 10}
