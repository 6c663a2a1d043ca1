"""``graspd-ref``: a reference re-implementation of the core idea of Grasp'D (Turpin et al.,
"Grasp'D: Differentiable Contact-rich Grasp Synthesis for Multi-fingered Hands", ECCV 2022),
**not the published model** (no code or weights of it are used).

The core idea kept: a grasp is found by differentiable, contact-rich optimisation of the
articulation and the wrist against the object's geometry, with **no learned prior** and no
training (paper Sec. "Experiments: Comparison with SOTA Methods" compares it as a grasp
synthesiser). Here:

1. ``N_INITS`` random initialisations around the interaction object (at its first trajectory
   pose): a direction from the object's centre, azimuth uniform, elevation in
   ``INIT_ELEVATION_DEG`` (never from below the table); the palm faces the object ``INIT_GAP``
   off its extent along that direction, a random roll about it, fingers half open;
2. :func:`baselines.reference.optimise.refine_grasps` for ``STEPS`` Adam steps on all of them at
   once (contact attraction of all 21 anchors to the hull surface, capsule penetration of the
   object's hulls (signed distance) and of the support, self-penetration, joint limits);
3. the candidate with the lowest final energy is kept.

Grasp'D is a static grasp synthesiser that plans neither the object's motion nor the hand's
approach in the scene: the object follows the naive path (:mod:`.naive_path`) and the approach
is not collision-checked (``compose_sequence(check_collisions=False)``). Other scene objects are
not seen by the optimisation (only the interaction object and the support are).
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.geometry import rotations as rot
from photohoi_bench.methods.motion import Grasp, object_hulls

from baselines.reference.base import ReferenceMethod
from baselines.reference.optimise import RefineWeights, object_field, refine_grasps

__all__ = ["GraspDRef", "random_initial_grasps"]

N_INITS = 6
STEPS = 50
INIT_ELEVATION_DEG = (0.0, 60.0)
INIT_GAP = 0.015  # palm centre off the object's extent along the approach direction (m)
INIT_BEND = 0.3  # initial flexion of every finger joint (rad)


def random_initial_grasps(rig, hull_vertices: np.ndarray, support_top: float, n: int, rng: np.random.Generator
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n initial grasps around an object given by its world hull vertices (V, 3): euler (n, 15, 3),
    wrist rotations (n, 3, 3), wrist positions (n, 3) (module docstring, step 1)."""
    centre = 0.5 * (hull_vertices.min(0) + hull_vertices.max(0))
    az = rng.uniform(0.0, 2 * np.pi, n)
    el = np.deg2rad(rng.uniform(*INIT_ELEVATION_DEG, n))
    roll = rng.uniform(0.0, 2 * np.pi, n)
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)  # object -> hand
    palm = rig.vertices[int(rig.anchors["palm_centre"][0])] - rig.joints[0]
    rots, pos = [], []
    for k in range(n):
        y = d[k]  # hand +y points away from the palm: the palm (-y) faces the object
        tmp = np.array([0.0, 0.0, 1.0]) if abs(y[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        x = np.cross(y, tmp)
        x /= np.linalg.norm(x)
        x = rot.axis_angle_to_matrix(y * roll[k]) @ x
        r = np.stack([x, y, np.cross(x, y)], 1)
        extent = float(((hull_vertices - centre) @ y).max())
        target = centre + y * (extent + INIT_GAP)
        target[2] = max(target[2], support_top + 0.03)
        rots.append(r)
        pos.append(target - r @ palm)
    euler = np.zeros((n, 15, 3))
    euler[..., 2] = INIT_BEND
    lim = np.asarray(rig.limits[1:])
    euler = np.clip(euler, lim[None, ..., 0], lim[None, ..., 1])
    return euler, np.stack(rots), np.stack(pos)


class GraspDRef(ReferenceMethod):
    """Reference re-implementation of Grasp'D's core idea (module docstring); not the published model."""

    name = "graspd-ref"
    version = "1.0"
    plans_own_trajectory = True

    def __init__(self, n_inits: int = N_INITS, steps: int = STEPS, weights: RefineWeights | None = None) -> None:
        super().__init__()
        self.n_inits, self.steps, self.weights = n_inits, steps, weights or RefineWeights()

    def grasp(self, scene, task, r0, p0, rng, seed):
        obj = scene.object(task.interaction_object)
        verts, faces = object_hulls(obj, r0, p0)
        top = float(scene.support.top_height)
        euler, rots, pos = random_initial_grasps(self.rig, np.vstack(verts), top, self.n_inits, rng)
        res = refine_grasps(self.rig, euler, rots, pos, object_field(obj, r0, p0), top, steps=self.steps,
                            weights=self.weights)
        k = int(np.argmin(res.energy))
        info = {"graspd_inits": self.n_inits, "graspd_steps": self.steps, "graspd_energy": float(res.energy[k]),
                **{f"graspd_{t}": float(v[k]) for t, v in res.terms.items()}}
        return Grasp(res.wrist_rotation[k], res.wrist_position[k], res.euler[k]), info
