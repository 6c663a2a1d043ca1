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

The same three switches at ``photohoi-v4`` (:class:`PhotoHOIV4`'s additions kept):
``photohoi-v4-no-contact-prior``, ``photohoi-v4-no-hand-prior`` (v4's power placements stay:
they are geometric, not learned) and ``photohoi-v4-no-latent-opt``; and at ``photohoi-v6``
(:class:`PhotoHOIV6`, the palm wraps kept): ``photohoi-v6-no-contact-prior``,
``photohoi-v6-no-hand-prior`` and ``photohoi-v6-no-latent-opt``; and at ``photohoi-v7``
(:class:`PhotoHOIV7`, the wraps and the starts round the object kept): ``photohoi-v7-no-contact-prior``,
``photohoi-v7-no-hand-prior`` and ``photohoi-v7-no-latent-opt``; and at ``photohoi-v8``
(:class:`PhotoHOIV8`, the wraps that stop on the hand): ``photohoi-v8-no-contact-prior``,
``photohoi-v8-no-hand-prior`` and ``photohoi-v8-no-latent-opt``.

``photohoi-v2`` is the same method with priors trained on the first 500 shapes of the data
engine's larger ``out/grasps-v2`` (antipodal-pair candidates; ``weights/photohoi-v2.npz``);
``photohoi-v3`` on its first 800 (``weights/photohoi-v3.npz``, the dataset extended by 300
shapes). ``photohoi-v1`` and its ablations keep the weights their reports were made with
(``weights/photohoi-v1.npz``).

The method imports neither ``sim/`` nor ``metrics/``; the trained weights (each with its model
card, ``weights/<id>.md``) are all it knows of the data engine.
"""

from __future__ import annotations

import contextlib
import dataclasses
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
from photohoi_bench.methods.photohoi.optimize import OptimConfig, complete_contact, complete_contact_batch, optimise_grasp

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

    @property
    def mode(self) -> str:
        """The optimiser's mode: ``"latent"`` needs the grasp prior; else ``"direct"``."""
        return "latent" if self.hand_prior and self.latent_optimisation else "direct"


@functools.lru_cache(maxsize=4)
def _load(path: str):
    from photohoi_bench.methods.photohoi.weights_io import load_weights

    if not Path(path).exists():
        raise SynthesisError(f"PhotoHOI weights not found at {path}: run `photohoi-bench train` (see the model card)")
    contact, grasp, meta = load_weights(path)
    # the method never trains them: no weight gradients in the latent optimisation's backward
    # passes (the gradients of z, and so the results, are the same)
    contact.requires_grad_(False)
    grasp.requires_grad_(False)
    return contact, grasp, meta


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


def _geometric_wrists(pts: np.ndarray, nrm: np.ndarray, maps: np.ndarray, rng: np.random.Generator
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Wrist rotations (m, 3, 3) and positions (m, 3) of the no-hand-prior ablations: the
    palm 1 cm off each contact map's (m, M) weighted centroid, along its mean normal, facing it,
    with a random roll."""
    r, t = np.zeros((len(maps), 3, 3)), np.zeros((len(maps), 3))
    for i, c in enumerate(maps):
        w = c / max(c.sum(), 1e-9)
        centroid, normal = w @ pts, w @ nrm
        r[i] = _frame_facing(normal, rng)
        t[i] = centroid + 0.01 * normal / max(np.linalg.norm(normal), 1e-9) - r[i] @ PALM_POINT
    return r, t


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
                r0, t0 = _geometric_wrists(pts, nrm, contact.numpy(), rng)
        mode = v.mode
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
        support = support_in_object_frame(scene, trajectory)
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


# --- photohoi-v4 ------------------------------------------------------------------------------
#: v4's energy additions (optimize.py's docstring) and their weights
V4_OPTIM = OptimConfig(w_opp=2.0, w_palm=1.0, table_margin=0.006, palmar_contact=True)
#: v4's approach: the hand arrives open (no pre-shape) along the palm normal and the digits close
#: so that they touch at once (motion.py's docstring)
V4_MOTION = MotionConfig(preshape_fraction=0.0, synchronous_close=True)
V4_CONTACT_MAPS = 3  # contact maps drawn (z_c = 0, then z_c ~ N(0, I))
V4_LATENTS = 2  # grasp latents per map with the wrist head's wrist (z = mu_p, then mu_p + sigma_p eps)
V4_POWER_LATENTS = 1  # grasp latents per power placement
V4_MAX_PRESS = 1.2  # rad: the fingers may wrap further onto the object than v1-v3's 0.6
V4_MAX_PENETRATION_M = 0.004  # capsules sunk deeper into the hulls rank by depth before closure
PENETRATION_BUCKET_M = 0.002
V4_PATH_FRAMES = 8  # trajectory frames at which a candidate's hand is checked against the scene
V4_POWER_DEPTH_M = 0.09  # the thickest object a power placement wraps (heuristic-grasp-v1's 9 cm)
V7_MULTISTARTS = 6  # wrists around the object (photohoi-v7, :func:`multistart_wrists`)
V7_ELEVATION_DEG = (0.0, 60.0)  # above the support's horizon, never from below the table
V7_GAP_M = 0.015  # the palm this far off the object's extent along the approach
V7_MIN_HEIGHT_M = 0.03  # the palm at least this far above the support
#: v5: how deep a closing digit may sweep into the object before it stops on the surface: the
#: protocol's published bound on hand-object penetration (5 mm, docs/judge.md), read as a number
V5_SURFACE_TOLERANCE_M = 0.005
#: v5's approach: v4's, with the release planned against the scene and every digit stopped on the
#: object's surface (motion.py's docstring, step 5)
V5_MOTION = dataclasses.replace(V4_MOTION, plan_release=True, surface_tolerance=V5_SURFACE_TOLERANCE_M)


#: torch threads during photohoi-v4's synthesis: those of the protocol's workers
#: (``protocol.executors.init_worker``), so that a trial synthesised in any process gives the
#: protocol's sequence (intra-op threads split reductions and change the last bits), and because a
#: second thread on 2 shared cores made the optimiser 5-10x slower, not faster
SYNTHESIS_THREADS = 1


@contextlib.contextmanager
def torch_threads(n: int):
    """Run the block with ``n`` torch intra-op threads (then restore the caller's setting)."""
    prev = torch.get_num_threads()
    if prev != n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if prev != n:
            torch.set_num_threads(prev)


def support_in_object_frame(scene: Scene, trajectory: ObjectTrajectory) -> tuple[np.ndarray, float]:
    """The support plane (normal (3,), offset) in the object's canonical frame at the trajectory's
    first pose, the ``support`` every PhotoHOI grasp is synthesised against: world z >= top there
    is (R0^T e_z) . x >= top - p0_z."""
    r0, p0 = trajectory.rotation_matrices[0], trajectory.positions[0]
    return r0.T @ np.array([0.0, 0.0, 1.0]), float(scene.support.top_height - p0[2])


def scaled_hull_vertices(object_id: str, params_key: tuple, scale: float) -> np.ndarray:
    """All the object's convex-hull vertices (N, 3), canonical frame at ``scale``: what the power
    placements and v7's starts are placed round."""
    from photohoi_bench.methods.motion import canonical_hulls

    verts, _ = canonical_hulls(object_id, params_key)
    return np.vstack(verts) * float(scale)


def _gravity_frame(normal: np.ndarray) -> np.ndarray:
    """A rotation Q with Q @ normal = e_z (the support's up direction in the object frame)."""
    n = np.asarray(normal, dtype=np.float64) / max(np.linalg.norm(normal), 1e-12)
    x = np.cross([0.0, 1.0, 0.0], n) if abs(n[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], n)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(n, x), n])


def power_placements(rig, hull_vertices: np.ndarray, support: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Wrist rotations (P, 3, 3) and positions (P, 3) (object frame) of side power grasps, palm
    on the object and fingers round it, approached along the two principal horizontal axes of
    ``hull_vertices`` (N, 3), both ways; placements where the object is thicker than
    ``V4_POWER_DEPTH_M`` along the approach are left out (P may be 0)."""
    from photohoi_bench.core.errors import SchemaError
    from photohoi_bench.hand.grasping import place_power_grasp

    q = _gravity_frame(support[0])
    v = hull_vertices @ q.T
    xy = v[:, :2] - v[:, :2].mean(0)
    _, vecs = np.linalg.eigh(xy.T @ xy)
    rs, ts = [], []
    for axis in vecs.T:
        for sign in (1.0, -1.0):
            a = np.array([sign * axis[0], sign * axis[1], 0.0])
            try:
                wr, wt = place_power_grasp(rig, v, a, float(support[1]), max_depth=V4_POWER_DEPTH_M)
            except SchemaError:
                continue
            rs.append(q.T @ wr)
            ts.append(q.T @ wt)
    return np.asarray(rs).reshape(-1, 3, 3), np.asarray(ts).reshape(-1, 3)


def multistart_wrists(hull_vertices: np.ndarray, support: tuple, n: int, rng: np.random.Generator
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Wrist rotations (n, 3, 3) and positions (n, 3) (object frame) spread round the object
    given by ``hull_vertices`` (N, 3): a direction from its centre with a uniform azimuth about
    the support normal and an elevation in ``V7_ELEVATION_DEG``, the palm (``PALM_POINT``) facing
    the centre ``V7_GAP_M`` off the object's extent along it (at least ``V7_MIN_HEIGHT_M`` over
    the support), a uniform roll about it. Starts for the latent optimisation that the wrist
    head's do not give: from above and from every side (photohoi-v7)."""
    q = _gravity_frame(support[0])
    v = hull_vertices @ q.T  # support normal = +z
    centre = 0.5 * (v.min(0) + v.max(0))
    az = rng.uniform(0.0, 2 * np.pi, n)
    el = np.deg2rad(rng.uniform(*V7_ELEVATION_DEG, n))
    roll = rng.uniform(0.0, 2 * np.pi, n)
    rs, ts = np.zeros((n, 3, 3)), np.zeros((n, 3))
    for k in range(n):
        d = np.array([np.cos(el[k]) * np.cos(az[k]), np.cos(el[k]) * np.sin(az[k]), np.sin(el[k])])  # object -> hand
        x = np.cross(d, [0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.cross(d, [1.0, 0.0, 0.0])
        x /= np.linalg.norm(x)
        c, s_ = np.cos(roll[k]), np.sin(roll[k])
        x = c * x + s_ * np.cross(d, x)  # roll about d (x is perpendicular to d)
        r = np.stack([x, d, np.cross(x, d)], 1)  # hand +y = d: the palm (-y) faces the object
        target = centre + d * (float(((v - centre) @ d).max()) + V7_GAP_M)
        target[2] = max(target[2], float(support[1]) + V7_MIN_HEIGHT_M)
        rs[k] = q.T @ r
        ts[k] = q.T @ (target - r @ PALM_POINT)
    return rs, ts


def palm_wraps(rig, wrist_r: np.ndarray, wrist_t: np.ndarray, planes, self_contact: bool = False) -> np.ndarray:
    """Euler angles (P, 15, 3) of the hand at each power placement (wrist_r (P, 3, 3), wrist_t
    (P, 3), object frame, P >= 1) closed round the object: every digit bends joint by joint,
    proximal first, until it touches the hulls ``planes`` (``hand.grasping.close_fingers``, the
    closing of the judge's scripted good control), with ``self_contact`` (photohoi-v8) or the
    hand itself. A geometric wrap, not a sample of the priors."""
    from photohoi_bench.hand.grasping import close_fingers

    return np.stack([close_fingers(rig, r, t, planes, self_contact=self_contact) for r, t in zip(wrist_r, wrist_t)])


def select_candidate(c: dict, feasible: np.ndarray, *, prefer_wraps: bool = False) -> int:
    """The index of the candidate :meth:`PhotoHOIV4.grasp_in_object_frame` keeps, from the
    candidates ``c`` (:meth:`PhotoHOIV4.candidates_in_object_frame`) and their path test
    ``feasible`` (K,) bool. Ranked by, in order: feasible; penetration beyond
    ``V4_MAX_PENETRATION_M`` in ``PENETRATION_BUCKET_M`` buckets (a hand sunk into the object
    "holds" by interlocking, which physics undoes); a palm wrap, with ``prefer_wraps`` (v6); thumb
    or palm opposing a finger; force closure, then its epsilon; the lowest energy (an unoptimised
    wrap has none and ties last)."""
    closures = c["closures"]
    excess = np.floor(np.maximum(c["depth"] - V4_MAX_PENETRATION_M, 0.0) / PENETRATION_BUCKET_M)
    wrap = (c["kind"] == "wrap") if prefer_wraps else np.zeros(len(excess), bool)
    energy = np.where(np.isfinite(c["energies"]), c["energies"], np.inf)
    # the keys in two stages, the same first maximum as one lexicographic max over all of them:
    # a candidate outside the best tier of the cheap keys loses whatever its epsilon, which is
    # then never computed (Closure.epsilon: a 6-D hull per candidate)
    head = [(bool(feasible[i]), -float(excess[i]), bool(wrap[i]), closures[i].opposed) for i in range(len(excess))]
    top = max(head)
    tier = [i for i, h in enumerate(head) if h == top]
    return max(tier, key=lambda i: (closures[i].epsilon > 0, closures[i].epsilon, -float(energy[i])))


class PhotoHOIV4(PhotoHOIMethod):
    """PhotoHOI with a grasp the physics can keep (photohoi-v3's priors; additions to the paper,
    each named here and in ``docs/photohoi-v4.md``):

    1. diverse samples of the priors: ``V4_CONTACT_MAPS`` contact maps, ``V4_LATENTS`` latents of
       p(z | y) per map (mu_p, then mu_p + sigma_p eps) with the wrist head's wrist, and power
       placements (:func:`power_placements`, palm on the object where it is thin enough to wrap)
       with the first map's mode;
    2. the latent optimisation of Eq. latent_optimization_energy with the additions E_opp, E_palm
       (power placements only), table clearance and a palmar E_contact (``V4_OPTIM``);
    3. the fingers pressed onto the hulls (up to ``V4_MAX_PRESS``);
    4. selection by closure, not energy: a candidate the caller's ``feasible`` test rejects (the
       hand along the planned path, at the goal and at the pre-grasp against the scene) comes
       last; then the shallower penetration (beyond ``V4_MAX_PENETRATION_M``, in 2 mm buckets);
       then those whose thumb or palm opposes a finger; then force closure and the Ferrari-Canny
       epsilon (:mod:`.closure`); the energy breaks ties;
    5. the approach ``V4_MOTION``: open hand along the palm normal, digits touching at once.
    """

    name = "photohoi-v4"
    version = "4.0"
    default_weights = V3_WEIGHTS
    #: the open hand at the grasp is checked against the scene (photohoi-v5, :func:`path_feasibility`)
    open_hand_at_grasp = False
    #: geometric palm wraps join the candidates and rank first where feasible (photohoi-v6, :func:`palm_wraps`)
    palm_wraps = False
    #: wrists round the object join the wrist head's as starts of the optimisation (photohoi-v7, :func:`multistart_wrists`)
    multistarts = 0
    #: a wrap's digits stop on the hand itself too (photohoi-v8, ``close_fingers(self_contact=True)``)
    wrap_self_contact = False

    def __init__(self, weights=None, candidates: int = CANDIDATES, optim: OptimConfig | None = None,
                 motion: MotionConfig | None = None, side: str = "right") -> None:
        super().__init__(weights, candidates, optim or V4_OPTIM, motion or V4_MOTION, side)

    def candidates_in_object_frame(self, object_id: str, params: dict, scale: float, action: str, support: tuple,
                                   seed: int) -> dict:
        """All candidates of steps 1-3 (class docstring), object frame: euler (K, 15, 3),
        wrist_r (K, 3, 3), wrist_t (K, 3), energies (K,), terms {name: (K,)}, kind (K,) ``head`` or
        ``power``, closures [Closure], depth (K,) m (deepest capsule in the hulls)."""
        from photohoi_bench.methods.motion import hand_clearance
        from photohoi_bench.methods.photohoi.closure import closures

        contact_net, grasp_net, meta = _load(self.weights)
        v = self.variant
        rig = default_rig(self.side)
        rng = np.random.default_rng(seed)
        gen = torch.Generator().manual_seed(int(rng.integers(0, 2**31 - 1)))
        key = tuple(sorted(params.items()))
        pts, nrm, planes = object_inputs(object_id, key, float(scale))
        m = V4_CONTACT_MAPS
        P = torch.as_tensor(pts, dtype=torch.float32)[None].expand(m, -1, -1)
        N = torch.as_tensor(nrm, dtype=torch.float32)[None].expand(m, -1, -1)
        with torch.no_grad():
            zc = torch.randn(m, contact_net.latent, generator=gen)
            zc[0] = 0.0
            if v.contact_prior:
                maps = contact_net.sample(P, N, torch.full((m,), ACTIONS.index(action), dtype=torch.long), zc)
            else:  # ablation: the hand is pulled onto the whole surface
                maps = torch.full((m, len(pts)), UNIFORM_CONTACT)
            y_maps = grasp_net.encode(P, N, maps)
            if v.hand_prior:  # (m, H, ...): every wrist of a multi-hypothesis head (H = 1 for the shipped weights)
                r_head, t_head = (x.numpy().astype(np.float64) for x in grasp_net.wrist_poses(y_maps, P, maps))
            else:  # ablation: v1's geometric wrist facing each map's contact region
                r_head, t_head = (x[:, None] for x in _geometric_wrists(pts, nrm, maps.numpy(), rng))
        hull_vertices = scaled_hull_vertices(object_id, key, scale)
        r_pow, t_pow = power_placements(rig, hull_vertices, support)
        # candidate rows: (map, wrist rotation, wrist position, latent sample index, palm flag)
        rows = [(i, r_head[i, h], t_head[i, h], j, 0.0) for i in range(m) for h in range(r_head.shape[1])
                for j in range(V4_LATENTS)]
        rows += [(0, r, t, j, 1.0) for r, t in zip(r_pow, t_pow) for j in range(V4_POWER_LATENTS)]
        latent = v.mode == "latent"
        sdf = (_canonical_sdf(object_id, key), float(scale))

        def optimise(batch: list, draw):
            """optimise_grasp of the candidate rows ``batch``; ``draw(shape)``: their latents' noise."""
            idx = torch.as_tensor([r[0] for r in batch])
            y = y_maps[idx]
            with torch.no_grad():
                mu, logvar = grasp_net.prior_stats(y)
                eps = draw(mu.shape)
                eps[torch.as_tensor([r[3] == 0 for r in batch])] = 0.0
                z0 = mu + (0.5 * logvar).exp() * eps * self.optim.sample_scale
                theta0 = grasp_net.decode(z0, y).numpy()
            if not v.hand_prior:  # ablation: every candidate starts at the training set's mean articulation
                theta0 = np.repeat(np.asarray(meta["mean_theta"], dtype=theta0.dtype)[None], len(batch), 0)
            return optimise_grasp(rig, pts, maps[idx].numpy(), sdf, support, theta0, np.stack([r[1] for r in batch]),
                                  np.stack([r[2] for r in batch]), mode=v.mode,
                                  prior=grasp_net if latent else None, y=y if latent else None, config=self.optim,
                                  init_z=z0 if latent else None, palm=np.array([r[4] for r in batch]))

        kind = np.array(["power" if r[4] else "head" for r in rows])
        starts = []
        if self.multistarts and not len(r_pow):  # v7, where nothing can be wrapped: starts round the object with
            # the first map's mode and no latent noise
            r_ms, t_ms = multistart_wrists(hull_vertices, support, self.multistarts, rng)
            starts = [(0, r, t, 0, 0.0) for r, t in zip(r_ms, t_ms)]
            kind = np.concatenate([kind, np.full(len(starts), "start")])
        # one optimisation for the head's rows and the starts (each candidate's optimisation is
        # its own, whatever its batch: v7's two runs bit for bit, tests/test_photohoi_v8_speed.py)
        res = optimise(rows + starts, lambda shape: torch.cat([torch.randn((len(rows),) + tuple(shape[1:]), generator=gen),
                                                              torch.zeros((len(starts),) + tuple(shape[1:]))]))
        all_euler, wrist_r, wrist_t, energies, terms = res.all_euler, res.all_r, res.all_t, res.energies, res.all_terms
        support_halfspace = (np.asarray(support[0], dtype=np.float64)[None], np.array([float(support[1])]))
        hull_set = planes + [support_halfspace]
        # all K at once: the same values as one call per candidate (tests/test_photohoi_v4_speed.py)
        euler = complete_contact_batch(rig, all_euler, wrist_r, wrist_t, hull_set, max_press=V4_MAX_PRESS)
        if self.palm_wraps and len(r_pow):  # v6: one unoptimised wrap (no energy) per power placement
            nan = np.full(len(r_pow), np.nan)
            euler = np.concatenate([euler, palm_wraps(rig, r_pow, t_pow, planes, self_contact=self.wrap_self_contact)])
            wrist_r, wrist_t = np.concatenate([wrist_r, r_pow]), np.concatenate([wrist_t, t_pow])
            energies = np.concatenate([energies, nan])
            terms = {n: np.concatenate([t, nan]) for n, t in terms.items()}
            kind = np.concatenate([kind, np.full(len(r_pow), "wrap")])
        return {"euler": euler, "wrist_r": wrist_r, "wrist_t": wrist_t, "energies": energies, "terms": terms,
                "kind": kind, "closures": closures(rig, euler, wrist_r, wrist_t, planes),
                "depth": -hand_clearance(rig, euler, wrist_r, wrist_t, planes), "power_placements": int(len(r_pow))}

    def grasp_in_object_frame(self, object_id: str, params: dict, scale: float, action: str, support: tuple, seed: int,
                              feasible=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """As :meth:`PhotoHOIMethod.grasp_in_object_frame`; ``feasible``: an optional callable
        (euler (K, 15, 3), wrist_r (K, 3, 3), wrist_t (K, 3)) -> (K,) bool (object frame)."""
        c = self.candidates_in_object_frame(object_id, params, scale, action, support, seed)
        k = len(c["euler"])
        closures = c["closures"]
        ok = np.ones(k, bool) if feasible is None else np.asarray(feasible(c["euler"], c["wrist_r"], c["wrist_t"]), bool)
        best = select_candidate(c, ok, prefer_wraps=self.palm_wraps)
        cl = closures[best]
        e_best = float(c["energies"][best])
        figures = {"energy": e_best if np.isfinite(e_best) else None, "candidate": int(best), "candidates": k,
                   "candidate_kind": str(c["kind"][best]), "power_placements": c["power_placements"],
                   "closure_epsilon": float(cl.epsilon), "closure_digits": list(cl.digits),
                   "feasible_candidates": int(ok.sum()),
                   "terms": {n: float(t[best]) for n, t in c["terms"].items() if np.isfinite(t[best])},
                   "mode": self.variant.mode}
        return c["euler"][best], c["wrist_r"][best], c["wrist_t"][best], figures

    def synthesize(self, scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory | None, *, seed: int) -> HOISequence:
        with torch_threads(SYNTHESIS_THREADS):
            return self._synthesize(scene, task, trajectory, seed=seed)

    def _synthesize(self, scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory | None, *, seed: int) -> HOISequence:
        if trajectory is None:
            raise SynthesisError(f"{self.name} needs the planner's object trajectory (got None)")
        if trajectory.instance_id != task.interaction_object:
            raise SynthesisError(f"trajectory of {trajectory.instance_id!r}, task object {task.interaction_object!r}")
        t0 = time.perf_counter()
        obj = scene.object(task.interaction_object)
        r0, p0 = trajectory.rotation_matrices[0], trajectory.positions[0]
        support = support_in_object_frame(scene, trajectory)
        feasible = path_feasibility(scene, task, trajectory, default_rig(self.side), self.motion,
                                    open_hand_at_grasp=self.open_hand_at_grasp)
        euler, wr, wt, figures = self.grasp_in_object_frame(obj.object_id, dict(obj.params or {}), float(obj.pose.scale),
                                                            task.action, support, seed, feasible=feasible)
        grasp = Grasp(r0 @ wr, r0 @ wt + p0, euler)
        figures["grasp_seconds"] = time.perf_counter() - t0
        seq = compose_sequence(scene, task, trajectory, grasp, rig=default_rig(self.side), method=self.name, side=self.side,
                               config=self.motion, metadata={"method_version": self.version, "seed": int(seed), **figures})
        seq.metadata["synthesis_seconds"] = time.perf_counter() - t0
        return seq


class PhotoHOIV5(PhotoHOIV4):
    """photohoi-v4 with a release and an approach that avoid the neighbours (additions to the paper):

    1. the open hand at the grasp, where the digits start to close, must be clear of the scene for
       a candidate to be feasible (:func:`path_feasibility`);
    2. the release is planned like the approach (``plan_release``, :func:`..motion.plan_release`):
       the fingers open less and the wrist leaves another way where v4's release would pass
       through a neighbour;
    3. a digit whose closure would sweep deeper than ``V5_SURFACE_TOLERANCE_M`` into the object
       (and deeper than where it starts and ends) stops on its surface (``surface_tolerance``,
       :func:`..motion.stop_on_surface`).

    Everything else is v4's: where v4's grasp, closing, release and retreat were already clear of
    the scene the method sees, the sequence is v4's bit for bit.
    """

    name = "photohoi-v5"
    version = "5.0"
    open_hand_at_grasp = True

    def __init__(self, weights=None, candidates: int = CANDIDATES, optim: OptimConfig | None = None,
                 motion: MotionConfig | None = None, side: str = "right") -> None:
        super().__init__(weights, candidates, optim, motion or V5_MOTION, side)


class PhotoHOIV6(PhotoHOIV5):
    """photohoi-v5 with palm wraps (an addition to the paper): at every power placement a
    geometric wrap (:func:`palm_wraps`: palm on the object, each digit closed until it touches)
    joins the priors' candidates, and a wrap that passes v5's tests (feasible along the path and
    at the grasp, no deeper than ``V4_MAX_PENETRATION_M``) ranks before them. What a hand can wrap,
    a person wraps (issue 19's grasp taxonomy); the priors' candidates serve everything else:
    objects too thick to wrap, placements blocked by the scene. The ranking among wraps, and among
    the priors' candidates, is v5's closure criterion.

    Where no power placement exists (P = 0) the candidates and the sequence are v5's.
    """

    name = "photohoi-v6"
    version = "6.0"
    palm_wraps = True


class PhotoHOIV7(PhotoHOIV6):
    """photohoi-v6 with more starts where nothing can be wrapped (an addition to the paper): where
    an object has no power placement (wide containers: bin, bowl, plate, tray) ``V7_MULTISTARTS``
    wrists spread round it, from every side and from above (:func:`multistart_wrists`), start the
    same latent optimisation as the wrist head's, with the first contact map's mode. The wrist
    head puts the palm near its predicted contact; on a wide container that is often a side the
    hand cannot hold from, and no wrap stands in. v6's candidates are unchanged (drawn and
    optimised first, the starts apart); the selection is v6's. Where a power placement exists,
    v7 is v6 bit for bit."""

    name = "photohoi-v7"
    version = "7.0"
    multistarts = V7_MULTISTARTS


class PhotoHOIV8(PhotoHOIV7):
    """photohoi-v7 whose palm wraps do not pass through the hand (an addition to the paper): each
    digit of a wrap stops where it touches the object or the hand itself (a finger the palm; the
    thumb, closed last, the palm or a finger; ``close_fingers(self_contact=True)``). v7's wraps
    curl a digit that misses the object to its limit, the fingertips into the palm and the thumb
    through the index and middle fingers, 10-17 mm of capsule overlap that the SP measure counts
    (v7 6.64 mm on the 400 trials of its ablations, against 0.84 mm for v5, which has no wraps).
    Nothing else changes: where no power placement exists (no wrap), v8 is v7 bit for bit."""

    name = "photohoi-v8"
    version = "8.0"
    wrap_self_contact = True


class PhotoHOIV8NoContactPrior(PhotoHOIV8):
    """photohoi-v8's ablation: uniform contact maps in place of the contact prior (the rest of v8 as
    is: the wraps that stop on the hand, the starts round the object where nothing can be wrapped)."""

    name = "photohoi-v8-no-contact-prior"
    variant = Variant(contact_prior=False)


class PhotoHOIV8NoHandPrior(PhotoHOIV8):
    """photohoi-v8's ablation: no grasp prior (the mean articulation for every candidate, v1's
    geometric wrist for the head's; the power placements, palm wraps and starts round the object
    as in v8; direct optimisation)."""

    name = "photohoi-v8-no-hand-prior"
    variant = Variant(hand_prior=False, latent_optimisation=False)


class PhotoHOIV8NoLatentOpt(PhotoHOIV8):
    """photohoi-v8's ablation: the decoded grasps (the head's and the starts') optimised directly in
    articulation space (no E_prior)."""

    name = "photohoi-v8-no-latent-opt"
    variant = Variant(latent_optimisation=False)


class PhotoHOIV7NoContactPrior(PhotoHOIV7):
    """photohoi-v7's ablation: uniform contact maps in place of the contact prior (the rest of v7 as
    is: the wraps, and the starts round the object where nothing can be wrapped)."""

    name = "photohoi-v7-no-contact-prior"
    variant = Variant(contact_prior=False)


class PhotoHOIV7NoHandPrior(PhotoHOIV7):
    """photohoi-v7's ablation: no grasp prior (the mean articulation for every candidate, v1's
    geometric wrist for the head's; the power placements, palm wraps and starts round the object
    as in v7; direct optimisation)."""

    name = "photohoi-v7-no-hand-prior"
    variant = Variant(hand_prior=False, latent_optimisation=False)


class PhotoHOIV7NoLatentOpt(PhotoHOIV7):
    """photohoi-v7's ablation: the decoded grasps (the head's and the starts') optimised directly in
    articulation space (no E_prior)."""

    name = "photohoi-v7-no-latent-opt"
    variant = Variant(latent_optimisation=False)


class PhotoHOIV6NoContactPrior(PhotoHOIV6):
    """photohoi-v6's ablation: uniform contact maps in place of the contact prior (the rest of v6 as is)."""

    name = "photohoi-v6-no-contact-prior"
    variant = Variant(contact_prior=False)


class PhotoHOIV6NoHandPrior(PhotoHOIV6):
    """photohoi-v6's ablation: no grasp prior (the mean articulation, v1's geometric wrist for the
    head's candidates; the power placements and palm wraps as in v6; direct optimisation)."""

    name = "photohoi-v6-no-hand-prior"
    variant = Variant(hand_prior=False, latent_optimisation=False)


class PhotoHOIV6NoLatentOpt(PhotoHOIV6):
    """photohoi-v6's ablation: the decoded grasps optimised directly in articulation space (no E_prior)."""

    name = "photohoi-v6-no-latent-opt"
    variant = Variant(latent_optimisation=False)


class PhotoHOIV4NoContactPrior(PhotoHOIV4):
    """photohoi-v4's ablation: uniform contact maps in place of the contact prior (the rest of v4 as is)."""

    name = "photohoi-v4-no-contact-prior"
    variant = Variant(contact_prior=False)


class PhotoHOIV4NoHandPrior(PhotoHOIV4):
    """photohoi-v4's ablation: no grasp prior (the mean articulation, v1's geometric wrist for the
    head's candidates, the power placements as in v4; direct optimisation)."""

    name = "photohoi-v4-no-hand-prior"
    variant = Variant(hand_prior=False, latent_optimisation=False)


class PhotoHOIV4NoLatentOpt(PhotoHOIV4):
    """photohoi-v4's ablation: the decoded grasps optimised directly in articulation space (no E_prior)."""

    name = "photohoi-v4-no-latent-opt"
    variant = Variant(latent_optimisation=False)


def hand_clearance_min(rig, euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes) -> float:
    """The smallest signed distance (m) of one grasp's capsules to the halfspace union ``planes``."""
    from photohoi_bench.methods.motion import hand_clearance

    return float(hand_clearance(rig, np.asarray(euler)[None], np.asarray(wrist_r)[None], np.asarray(wrist_t)[None], planes)[0])


def path_feasibility(scene: Scene, task: TaskSpec, trajectory: ObjectTrajectory, rig, motion: MotionConfig,
                     open_hand_at_grasp: bool = False):
    """A ``feasible`` test for :meth:`PhotoHOIV4.grasp_in_object_frame`: a candidate grasp
    (object frame) passes when its hand, riding with the object, stays clear of the rest of the
    scene (other objects, the goal, the support) at ``V4_PATH_FRAMES`` frames of the planned
    trajectory (the last included: it must not block the placement), and its open hand at the
    pre-grasp (``motion.pregrasp_distance`` back along the palm normal) is clear of the scene
    and of the object (it reaches the grasp from free space). With ``open_hand_at_grasp``
    (photohoi-v5) the open hand at the grasp itself, where the digits start to close, must be
    clear of the scene too (v4's open hand reached into a neighbour there)."""
    from photohoi_bench.methods.motion import _object_planes, hand_clearance, scene_obstacles

    obstacles = scene_obstacles(scene, task.interaction_object)
    frames = np.unique(np.linspace(0, trajectory.num_frames - 1, V4_PATH_FRAMES).round().astype(int))
    rots, poss = trajectory.rotation_matrices[frames], trajectory.positions[frames]
    obj_planes = _object_planes(scene.object(task.interaction_object), rots[0], poss[0])
    tol = motion.clearance

    def feasible(euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray) -> np.ndarray:
        out = np.ones(len(euler), bool)
        for i in range(len(euler)):
            f = len(frames)
            wr = np.einsum("fij,jk->fik", rots, wrist_r[i])
            wt = np.einsum("fij,j->fi", rots, wrist_t[i]) + poss
            d = hand_clearance(rig, np.repeat(euler[i][None], f, 0), wr, wt, *obstacles)
            normal = -wr[0][:, 1]
            pre_t = (wt[0] - motion.pregrasp_distance * normal)[None]
            pre_e = (euler[i] * motion.preshape_fraction)[None]
            d_pre = min(hand_clearance(rig, pre_e, wr[:1], pre_t, *obstacles)[0],
                        hand_clearance(rig, pre_e, wr[:1], pre_t, *obj_planes)[0])
            if open_hand_at_grasp:
                d_pre = min(d_pre, hand_clearance(rig, pre_e, wr[:1], wt[:1], *obstacles)[0])
            out[i] = bool(d.min() >= -tol and d_pre >= -tol)
        return out

    return feasible
