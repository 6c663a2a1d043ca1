"""``text2hoi-ref``: a reference re-implementation of the core idea of Text2HOI (Cha et al.,
"Text2HOI: Text-guided 3D Motion Generation for Hand-Object Interaction", CVPR 2024), **not the
published model** (no code or weights of it are used).

The core idea kept (paper Sec. "Related Work": Text2HOI "decomposes text-conditioned HOI
synthesis into contact and motion generation"): first an instruction-conditioned contact map on
the object's surface, then the hand regressed from the object and that contact map, in one
forward pass and **without latent optimisation** (what PhotoHOI adds, Sec. "Hand Motion
Synthesis"). Here: :class:`~.models.ContactNet` predicts per-point contact probabilities on 256
surface samples from the geometry and the parsed action; :class:`~.models.HandRegressor` maps
(points, normals, predicted contact scaled to a maximum of 1, action) to the 54-d grasp (:mod:`.common`). Both are trained
on the project's grasp data (:mod:`.train`). The regression is deterministic (the seed is
unused). Text2HOI's motion stage is reduced to the grasp: the object follows the naive path
(:mod:`.naive_path`; no scene-aware planning) and the hand rides with it (``compose_sequence``,
no approach collision check). Text2HOI's published hand refiner is not re-implemented.
"""

from __future__ import annotations

import torch

from baselines.reference.base import ReferenceMethod
from baselines.reference.common import (
    action_index, contact_channel, object_cloud, point_features, vector_to_world_grasp,
)

__all__ = ["Text2HOIRef"]


class Text2HOIRef(ReferenceMethod):
    """Reference re-implementation of Text2HOI's core idea (module docstring); not the published model."""

    name = "text2hoi-ref"
    version = "1.0"
    plans_own_trajectory = True

    def __init__(self, weights_dir: str | None = None) -> None:
        super().__init__()
        self.weights_dir = weights_dir

    def grasp(self, scene, task, r0, p0, rng, seed):
        from baselines.reference.learned import load_text2hoi

        contact_net, regressor = load_text2hoi(self.weights_dir)
        cloud = object_cloud(scene.object(task.interaction_object))
        a = torch.tensor([action_index(task.action)])
        with torch.no_grad():
            contact = torch.sigmoid(contact_net(point_features(cloud.points[None], cloud.normals[None]), a))
            x = regressor(point_features(cloud.points[None], cloud.normals[None], contact_channel(contact)), a)[0].numpy()
        info = {"text2hoi_contact_max": float(contact.max())}
        return vector_to_world_grasp(self.rig, x, cloud, r0, p0), info
