"""``photohoi-v1`` and the paper's three ablations (paper Sec. "Hand Motion Synthesis" and
"Ablation Study").

For one trial (the recovered scene after support refinement, the parsed task, the planner's
object trajectory, the sampler seed):

1. the interaction object's geometry as the method sees it: ``NUM_POINTS`` area-uniform surface
   samples of its recovered mesh (canonical frame at the recovered scale), its signed distance
   grid and its convex hulls; the support plane in that frame;
2. **contact prior** (Eq. contact_prior): ``candidates`` contact maps C_k = Phi_contact(G, a)
   from latents z_k ~ N(0, I) (z_0 = 0, the prior's mode) drawn from the seed;
3. **grasp prior** (Eq. grasp_cvae): y_k = Phi_enc({(x_j, n_j, c_kj)}); the latent initialised at
   mu_p(y_k), the articulation D(z, y_k) and the wrist from the wrist-pose head;
4. **latent optimisation** (Eq. latent_optimization_energy, :mod:`.optimize`) of (z, wrist) over
   the K candidates at once, keeping the lowest energy; then the fingers are pressed onto the
   hulls (``optimize.complete_contact``);
5. **approach and manipulation** (:mod:`photohoi_bench.methods.motion`): a collision-checked
   approach from free space, the hand riding rigidly with the object along the planned
   trajectory, release and retreat.

Ablations (registered ids; everything else as in ``photohoi-v1``):

- ``photohoi-no-contact-prior``: no contact prior: the contact map is uniform (0.5 everywhere)
  in the grasp prior's condition and in E_contact (the hand is pulled onto the whole surface);
- ``photohoi-no-hand-prior``: no grasp prior: the articulation starts at the training set's mean,
  the wrist at a geometric placement facing the predicted contact region (palm 1 cm off its
  centroid, along its mean normal, a random roll), and (theta, wrist) are optimised directly;
- ``photohoi-no-latent-opt``: the grasp prior's decoded grasp, then direct optimisation of the
  45-D articulation (no E_prior) in place of the latent optimisation.

``photohoi-v2`` is the same method with priors trained on the first 500 shapes of the data
engine's larger ``out/grasps-v2`` (antipodal-pair candidates; ``weights/photohoi-v2.npz``);
``photohoi-v3`` on its first 800 (``weights/photohoi-v3.npz``, the dataset extended by 300
shapes). ``photohoi-v1`` and its ablations keep the weights their reports were made with
(``weights/photohoi-v1.npz``).

The method imports neither ``sim/`` nor ``metrics/``; the trained weights (each with its model
card, ``weights/<id>.md``) are all it knows of the data engine.
"""

from __future__ import annotations

import functools
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from photohoi_bench.core.types import ACTIONS, HOISequence, ObjectTrajectory, Scene, TaskSpec
from photohoi_bench.hand import default_rig
from photohoi_bench.geometry.convex import merged_halfspaces
from photohoi_bench.geometry.sampling import sample_surface
from photohoi_bench.methods.contract import Method, SynthesisError
from photohoi_bench.methods.motion import Grasp, MotionConfig, compose_sequence, object_hulls
from photohoi_bench.methods.photohoi.optimize import OptimConfig, complete_contact, optimise_grasp

logger = logging.getLogger(__name__)

__all__ = ["DEFAULT_WEIGHTS", "PhotoHOIMethod", "PhotoHOINoContactPrior", "PhotoHOINoHandPrior", "PhotoHOINoLatentOpt",
           "PhotoHOIV2", "PhotoHOIV3", "V2_WEIGHTS", "V3_WEIGHTS", "Variant", "object_inputs"]

DEFAULT_WEIGHTS = Path(__file__).parent / "weights" / "photohoi-v1.npz"
V2_WEIGHTS = Path(__file__).parent / "weights" / "photohoi-v2.npz"
V3_WEIGHTS = Path(__file__).parent / "weights" / "photohoi-v3.npz"
NUM_POINTS = 256
CANDIDATES = 6
UNIFORM_CONTACT = 0.5
#: hand-frame point of the palm surface put 1 cm off the contact centroid (no-hand-prior init)
PALM_POINT = np.array([0.07, -0.023, -0.015])


@dataclass(frozen=True)
class Variant:
    """Which of the method's parts are on."""

    contact_prior: bool = True
    hand_prior: bool = True
    latent_optimisation: bool = True


@functools.lru_cache(maxsize=4)
def _load(path: str):
    from photohoi_bench.methods.photohoi.weights_io import load_weights

    if not Path(path).exists():
        raise SynthesisError(f"PhotoHOI weights not found at {path}: run `photohoi-bench train` (see the model card)")
    return load_weights(path)


#: the canonical mesh's SDF grid: the pitch and padding of the measures' grids, so the disk cache is shared
SDF_PITCH_M = 0.002
SDF_PADDING_M = 0.01


@functools.lru_cache(maxsize=64)
def _canonical_sdf(object_id: str, params_key: tuple):
    import trimesh

    from photohoi_bench.geometry.sdf import build_sdf
    from photohoi_bench.objects import object_geometry

    m = object_geometry(object_id, dict(params_key)).mesh
    mesh = trimesh.Trimesh(np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces), process=False)
    return build_sdf(mesh, pitch=SDF_PITCH_M, padding=SDF_PADDING_M, name=object_id)


@functools.lru_cache(maxsize=64)
def object_inputs(object_id: str, params_key: tuple, scale: float) -> tuple[np.ndarray, np.ndarray, list]:
    """(points (NUM_POINTS, 3), normals, hull halfspaces) of an object in its canonical frame at
    ``scale`` (samples from a fixed generator: the same object always gives the same points; the
    hulls' facets merged by ``geometry.convex.merged_halfspaces`` for a fast E_pen)."""
    from photohoi_bench.core.types import SceneObject, SimilarityTransform
    from photohoi_bench.objects import object_geometry

    mesh = object_geometry(object_id, dict(params_key)).mesh
    pts, nrm, _ = sample_surface(mesh, NUM_POINTS, np.random.default_rng(0))
    obj = SceneObject("object", object_id, SimilarityTransform(scale=scale), dict(params_key))
    verts, faces = object_hulls(obj, np.eye(3), np.zeros(3))
    return pts * scale, nrm, [merged_halfspaces(v, f) for v, f in zip(verts, faces)]


def _frame_facing(normal: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A wrist rotation whose palm (hand -y) faces ``-normal``, fingers along a random tangent."""
    y = normal / max(np.linalg.norm(normal), 1e-9)
    x = rng.normal(size=3)
    x -= np.dot(x, y) * y
    x /= max(np.linalg.norm(x), 1e-9)
    return np.stack([x, y, np.cross(x, y)], axis=1)


class PhotoHOIMethod(Method):
    """PhotoHOI's hand synthesis (module docstring)."""

    name = "photohoi-v1"
    version = "1.0"
    plans_own_trajectory = False
    variant = Variant()
    default_weights = DEFAULT_WEIGHTS

    def __init__(self, weights: str | Path | None = None, candidates: int = CANDIDATES, optim: OptimConfig | None = None,
                 motion: MotionConfig | None = None, side: str = "right") -> None:
        self.weights = str(weights or self.default_weights)
        self.candidates = int(candidates)
        self.optim = optim or OptimConfig()
        self.motion = motion or MotionConfig()
        if side != "right":
            raise SynthesisError("PhotoHOI's priors are trained on the right hand")
        self.side = side

    def grasp_in_object_frame(self, object_id: str, params: dict, scale: float, action: str, support: tuple, seed: int
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """(euler (15, 3), wrist rotation (3, 3), wrist position (3,), figures) of the grasp in the
        object's canonical frame at ``scale``; ``support`` = (normal, offset) of the free side."""
        contact_net, grasp_net, meta = _load(self.weights)
        v = self.variant
        rng = np.random.default_rng(seed)
        gen = torch.Generator().manual_seed(int(rng.integers(0, 2**31 - 1)))
        pts, nrm, planes = object_inputs(object_id, tuple(sorted(params.items())), float(scale))
        k = self.candidates
        P = torch.as_tensor(pts, dtype=torch.float32)[None].expand(k, -1, -1)
        N = torch.as_tensor(nrm, dtype=torch.float32)[None].expand(k, -1, -1)
        a = torch.full((k,), ACTIONS.index(action), dtype=torch.long)
        with torch.no_grad():
            if v.contact_prior:
                zc = torch.randn(k, contact_net.latent, generator=gen)
                zc[0] = 0.0
                contact = contact_net.sample(P, N, a, zc)
            else:
                contact = torch.full((k, len(pts)), UNIFORM_CONTACT)
            y = grasp_net.encode(P, N, contact) if v.hand_prior else None
            if v.hand_prior:
                mu, _ = grasp_net.prior_stats(y)
                theta0 = grasp_net.decode(mu, y).numpy()
                r0, t0 = (x.numpy() for x in grasp_net.wrist_pose(y, P, contact))
            else:
                theta0 = np.repeat(np.asarray(meta["mean_theta"], dtype=np.float64)[None], k, 0)
                c = contact.numpy()
                r0, t0 = np.zeros((k, 3, 3)), np.zeros((k, 3))
                for i in range(k):
                    w = c[i] / max(c[i].sum(), 1e-9)
                    centroid, normal = w @ pts, w @ nrm
                    r0[i] = _frame_facing(normal, rng)
                    t0[i] = centroid + 0.01 * normal / max(np.linalg.norm(normal), 1e-9) - r0[i] @ PALM_POINT
        mode = "latent" if (v.hand_prior and v.latent_optimisation) else "direct"
        sdf = (_canonical_sdf(object_id, tuple(sorted(params.items()))), float(scale))
        res = optimise_grasp(default_rig(self.side), pts, contact.numpy(), sdf, support, theta0, r0, t0, mode=mode,
                             prior=grasp_net if mode == "latent" else None, y=y if mode == "latent" else None,
                             config=self.optim)
        support_halfspace = (np.asarray(support[0], dtype=np.float64)[None], np.array([float(support[1])]))
        euler = complete_contact(default_rig(self.side), res.euler, res.wrist_r, res.wrist_t, planes + [support_halfspace])
        figures = {"energy": float(res.energies[res.index]), "candidate": res.index, "terms": res.terms,
                   "initial_terms": res.initial_terms, "mode": mode}
        return euler, res.wrist_r, res.wrist_t, figures

    def synthesize(self, scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory | None, *, seed: int) -> HOISequence:
        if trajectory is None:
            raise SynthesisError(f"{self.name} needs the planner's object trajectory (got None)")
        if trajectory.instance_id != task.interaction_object:
            raise SynthesisError(f"trajectory of {trajectory.instance_id!r}, task object {task.interaction_object!r}")
        t0 = time.perf_counter()
        obj = scene.object(task.interaction_object)
        r0, p0 = trajectory.rotation_matrices[0], trajectory.positions[0]
        # the support z >= top in the object's canonical frame: (R0^T e_z) . x >= top - p0_z
        support = (r0.T @ np.array([0.0, 0.0, 1.0]), float(scene.support.top_height - p0[2]))
        euler, wr, wt, figures = self.grasp_in_object_frame(obj.object_id, dict(obj.params or {}), float(obj.pose.scale),
                                                            task.action, support, seed)
        grasp = Grasp(r0 @ wr, r0 @ wt + p0, euler)
        figures["grasp_seconds"] = time.perf_counter() - t0
        seq = compose_sequence(scene, task, trajectory, grasp, rig=default_rig(self.side), method=self.name, side=self.side,
                               config=self.motion, metadata={"method_version": self.version, "seed": int(seed), **figures})
        seq.metadata["synthesis_seconds"] = time.perf_counter() - t0
        return seq


class PhotoHOIV2(PhotoHOIMethod):
    """PhotoHOI with priors trained on ``out/grasps-v2`` (module docstring)."""

    name = "photohoi-v2"
    version = "2.0"
    default_weights = V2_WEIGHTS


class PhotoHOIV3(PhotoHOIMethod):
    """PhotoHOI with priors trained on ``out/grasps-v2``'s first 800 shapes (module docstring)."""

    name = "photohoi-v3"
    version = "3.0"
    default_weights = V3_WEIGHTS


class PhotoHOINoContactPrior(PhotoHOIMethod):
    """Ablation: a uniform contact map in place of the contact prior."""

    name = "photohoi-no-contact-prior"
    variant = Variant(contact_prior=False)


class PhotoHOINoHandPrior(PhotoHOIMethod):
    """Ablation: no grasp prior (mean articulation, geometric wrist, direct optimisation)."""

    name = "photohoi-no-hand-prior"
    variant = Variant(hand_prior=False, latent_optimisation=False)


class PhotoHOINoLatentOpt(PhotoHOIMethod):
    """Ablation: direct articulation optimisation from the decoded grasp in place of latent optimisation."""

    name = "photohoi-no-latent-opt"
    variant = Variant(latent_optimisation=False)
