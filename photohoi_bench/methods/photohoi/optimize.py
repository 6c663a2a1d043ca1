"""Contact-guided grasp optimisation (paper Eq. latent_optimization_energy) and its ablation twin.

Frame: the interaction object's canonical frame at its recovered scale (the support's plane
given as ``support`` = (normal (3,), offset): n . x >= offset is free space). K candidates are
optimised at once (torch, CPU) and the lowest-energy one is kept.

E = l_prior E_prior + l_contact E_contact + l_pen E_pen (+ l_table E_table + l_limit E_limit), with

- ``E_prior`` = mean_k |(z - mu_p(y)) / sigma_p(y)|^2 / L: the latent stays where the conditional
  prior p(z | y) puts mass (latent mode only);
- ``E_contact`` = sum_j c_j d_j / sum_j c_j (cm): d_j the distance from object point j to the
  nearest hand vertex, c_j the predicted contact probability: the hand surface is pulled onto
  the high-probability contact regions;
- ``E_pen`` = ``PEN_VERTEX_SCALE`` x the mean over hand vertices of max(0, -sdf)^2 plus the
  DEEPEST_WEIGHT x the deepest vertex's max(0, -sdf)^2 (cm^2) against the object's convex hulls (the cached CoACD
  pieces the method sees of the recovered object): the mean alone lets one finger sink 2 cm;
- ``E_table`` = the same (mean and deepest) for the support plane; ``E_limit`` = the rig's joint-limit violation
  (rad^2), for the direct mode (the decoder's output is not clamped in latent mode either).

Additions of photohoi-v4 (not in the paper; each 0 in :class:`OptimConfig` by default, so v1-v3
are unchanged; photohoi-v4's weights in ``method.V4_OPTIM``):

- ``E_opp`` (opposition, ``w_opp``), cm^2: relu(sdf(thumb pad))^2 + relu(softmin_f sdf(finger pad f))^2
  + relu(sdf(midpoint of the two) + ``BETWEEN_MARGIN_M``)^2: the thumb and a finger touch and the
  object lies between them (an antipodal pinch or wrap), so knuckles cannot satisfy E_contact alone;
- ``E_palm`` (palm contact, ``w_palm``), cm^2: relu(sdf(palm centre) - ``PALM_GAP_M``)^2, only for the
  candidates whose ``palm`` flag is set (those placed as a power grasp: where the object allows it);
- table clearance (``table_margin``, m): E_table measures the hand against the support raised by
  this margin, so that the closing fingers do not scrape the table;
- ``palmar_contact``: E_contact pulls only the palmar side of the hand (the thumb whole, the
  other vertices whose rest normal faces the palm), not the back of the hand or the knuckles.

Modes: ``latent`` optimises (z, wrist rot6d, wrist translation) with theta = D(z, y); ``direct``
optimises (theta, wrist) from an initial theta (the decoder's for ``photohoi-no-latent-opt``, the
training set's mean for ``photohoi-no-hand-prior``) without E_prior.

Afterwards :func:`complete_contact` presses every finger of the chosen grasp onto the hulls (all
bend joints of a finger flex together by the smallest extra angle that brings its capsules into
contact, at most ``MAX_PRESS`` rad): an optimised grasp ends millimetres off the surface, and a
position-servoed finger only squeezes if its target touches.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np
import torch

from photohoi_bench.geometry.sdf import sdf_query_torch
from photohoi_bench.hand.kinematics import blend_skinning_torch, forward_kinematics_torch, forward_rotations_torch
from photohoi_bench.hand.params import euler_to_local_rotations_torch
from photohoi_bench.hand.constants import FINGER_JOINTS
from photohoi_bench.hand.grasping import CAPSULE_SAMPLES, _radii, hull_sdf, posed_capsules
from photohoi_bench.methods.photohoi.networks import GraspCVAE, rot6d_to_matrix
from photohoi_bench.hand.constants import FINGER_JOINTS as _FINGERS

__all__ = ["OptimConfig", "OptimResult", "complete_contact", "complete_contact_batch", "nearest_distance", "optimise_grasp"]

PEN_VERTEX_SCALE = 10.0
DEEPEST_WEIGHT = 1.0
MAX_PRESS = 0.6  # rad of extra flexion per bend joint
PRESS_STEPS = 25
BETWEEN_MARGIN_M = 0.005  # the thumb-finger midpoint this deep inside the object
PALM_GAP_M = 0.002
SOFTMIN_CM = 0.5  # temperature of the soft minimum over the fingers' pads
PALMAR_COS = 0.2  # a vertex is palmar when its rest normal . (-y) exceeds this
THUMB_PADS = ("thumb_tip", "thumb3_pad")
FINGER_PADS = ("index3_pad", "middle3_pad", "ring3_pad", "pinky3_pad", "index2_pad", "middle2_pad")


@dataclass(frozen=True)
class OptimConfig:
    """Weights and schedule of the optimisation (module docstring)."""

    steps: int = 60
    lr_latent: float = 0.05
    lr_theta: float = 0.02
    lr_rot: float = 0.02
    lr_transl: float = 0.004
    w_prior: float = 0.5
    w_contact: float = 3.0
    w_pen: float = 20.0
    w_table: float = 20.0
    w_limit: float = 1.0
    vertex_stride: int = 4
    w_opp: float = 0.0
    w_palm: float = 0.0
    table_margin: float = 0.0
    palmar_contact: bool = False
    samples: int = 1  # the number of latents per condition y (z_0 = mu_p, then mu_p + sigma_p eps): see method.py
    sample_scale: float = 1.0  # eps ~ N(0, sample_scale^2)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class OptimResult:
    """The chosen candidate: euler (15, 3), wrist_r (3, 3), wrist_t (3,) (object frame), its
    index, the final energies of all K (K,), their terms at the chosen one, and the initial
    (step 0) terms of the chosen candidate; all K candidates: all_euler (K, 15, 3), all_r
    (K, 3, 3), all_t (K, 3), all_terms {name: (K,)} (for a selection other than by energy)."""

    euler: np.ndarray
    wrist_r: np.ndarray
    wrist_t: np.ndarray
    index: int
    energies: np.ndarray
    terms: dict
    initial_terms: dict
    all_euler: np.ndarray | None = None
    all_r: np.ndarray | None = None
    all_t: np.ndarray | None = None
    all_terms: dict | None = None


def nearest_distance(points: torch.Tensor, vertices: torch.Tensor) -> torch.Tensor:
    """(K, M) distance from each of points (M, 3) to its nearest of vertices (K, V, 3).

    The values are ``cdist(...).min(-1)``'s; the gradient flows through the nearest vertex
    alone, as min's subgradient does, but without cdist's backward over all K x M x V pairs
    (a quarter of the optimiser's time)."""
    with torch.no_grad():
        pair = torch.cdist(points[None].expand(vertices.shape[0], -1, -1), vertices)
        # min(dim=-1)'s values and first-minimum indices, from amin and numpy's argmin: the same
        # numbers at a tenth of the time of torch's indexed reduction over the last axis
        dist = pair.amin(dim=-1)
        idx = torch.from_numpy(pair.numpy().argmin(axis=-1))
    near = torch.gather(vertices, 1, idx[..., None].expand(-1, -1, 3))  # (K, M, 3)
    direct = (points[None] - near).norm(dim=-1)
    return dist + (direct - direct.detach())


def _palmar_mask(rig) -> np.ndarray:
    """(V,) the vertices E_contact may pull with ``palmar_contact`` (module docstring)."""
    import trimesh

    mesh = trimesh.Trimesh(np.asarray(rig.vertices), np.asarray(rig.faces), process=False)
    facing = mesh.vertex_normals @ np.array([0.0, -1.0, 0.0]) > PALMAR_COS
    thumb = np.isin(np.asarray(rig.weights).argmax(1), _FINGERS["thumb"])
    return facing | thumb


def _anchor(rig, names) -> list[int]:
    return [int(np.asarray(rig.anchors[n]).ravel()[0]) for n in names]


@functools.lru_cache(maxsize=8)
def _selection(rig, stride: int, palmar_contact: bool) -> dict:
    """The rest vertices skinned by the v4 energy: every ``stride``-th vertex (E_contact, E_pen,
    E_table, as v1-v3), then the pad anchors of E_opp and E_palm; and which of the strided
    vertices are palmar."""
    strided = np.arange(0, rig.num_vertices, stride)
    anchors = _anchor(rig, THUMB_PADS + FINGER_PADS + ("palm_centre",))
    index = np.concatenate([strided, anchors])
    f32 = lambda a: torch.as_tensor(np.array(a), dtype=torch.float32)
    palmar = np.flatnonzero(_palmar_mask(rig)[strided]) if palmar_contact else None
    return {"n": len(strided), "vertices": f32(np.asarray(rig.vertices)[index]), "weights": f32(np.asarray(rig.weights)[index]),
            "joints": f32(rig.joints), "palmar": None if palmar is None else torch.as_tensor(palmar)}


@functools.lru_cache(maxsize=8)
def _limits(rig, dtype: torch.dtype) -> torch.Tensor:
    """(15, 3, 2) the rig's joint limits as a tensor (built once, not at every step)."""
    return torch.as_tensor(np.array(rig.limits[1:]), dtype=dtype)


def _addition_terms(anchors, depth_fn, palm_flag) -> dict:
    """E_opp and E_palm (module docstring) from the anchors (K, 2 + F + 1, 3) (thumb pads,
    finger pads, palm centre) and their depths."""
    cm = 100.0
    d = depth_fn(anchors)  # (K, A)
    nt, nf = len(THUMB_PADS), len(FINGER_PADS)
    thumb = d[:, :nt].min(-1).values
    fd = d[:, nt:nt + nf]
    w = torch.softmax(-fd * cm / SOFTMIN_CM, dim=-1)
    finger = (w * fd).sum(-1)
    f_pt = (w[..., None] * anchors[:, nt:nt + nf]).sum(1)
    mid = depth_fn((0.5 * (anchors[:, 0] + f_pt))[:, None])[:, 0]
    e_opp = torch.relu(thumb * cm) ** 2 + torch.relu(finger * cm) ** 2 + torch.relu((mid + BETWEEN_MARGIN_M) * cm) ** 2
    e_palm = palm_flag * torch.relu((d[:, -1] - PALM_GAP_M) * cm) ** 2
    return {"opp": e_opp, "palm": e_palm}


def _energy(rig, theta, r, t, points, contact, depth_fn, support, config: OptimConfig, palm_flag=None, palmar=None):
    k = theta.shape[0]
    # pose from rotation matrices (no axis-angle round trip), skinning only the vertices used
    local = torch.cat([r[:, None], euler_to_local_rotations_torch(rig, theta.reshape(k, 15, 3))], 1)
    additions = config.w_opp > 0 or config.w_palm > 0 or config.palmar_contact
    anchors = None
    if additions:
        sel = _selection(rig, config.vertex_stride, config.palmar_contact)
        world_r, world_p = forward_kinematics_torch(local, sel["joints"])
        allv = blend_skinning_torch(sel["vertices"], sel["weights"], world_r, world_p, sel["joints"]) + t[:, None]
        v, anchors = allv[:, :sel["n"]], allv[:, sel["n"]:]
    else:
        v = forward_rotations_torch(rig, local, t, theta.new_ones(k), vertex_stride=config.vertex_stride).vertices
    if config.palmar_contact:
        d = nearest_distance(points, v[:, sel["palmar"]])  # (K, M)
    else:
        d = nearest_distance(points, v)  # (K, M)
    w = contact / contact.sum(-1, keepdim=True).clamp(min=1e-6)
    e_contact = 100.0 * (w * d).sum(-1)
    pen = torch.relu(-depth_fn(v)) * 100.0
    e_pen = PEN_VERTEX_SCALE * (pen ** 2).mean(-1) + DEEPEST_WEIGHT * pen.max(-1).values ** 2  # a mean hides one deep finger
    n, off = support
    below = torch.relu(off + config.table_margin - v @ n) * 100.0
    e_table = PEN_VERTEX_SCALE * (below ** 2).mean(-1) + DEEPEST_WEIGHT * below.max(-1).values ** 2
    lim = _limits(rig, theta.dtype)  # (15, 3, 2)
    eu = theta.reshape(k, 15, 3)
    e_limit = (torch.relu(lim[..., 0] - eu) ** 2 + torch.relu(eu - lim[..., 1]) ** 2).sum((-1, -2))
    terms = {"contact": e_contact, "pen": e_pen, "table": e_table, "limit": e_limit}
    if anchors is not None and (config.w_opp > 0 or config.w_palm > 0):
        terms.update(_addition_terms(anchors, depth_fn, palm_flag if palm_flag is not None else theta.new_zeros(k)))
    return terms


def optimise_grasp(rig, points: np.ndarray, contact: np.ndarray, sdf, support: tuple[np.ndarray, float],
                   init_theta: np.ndarray, init_r: np.ndarray, init_t: np.ndarray, *, mode: str,
                   prior: GraspCVAE | None = None, y: torch.Tensor | None = None,
                   config: OptimConfig = OptimConfig(), init_z: torch.Tensor | None = None,
                   palm: np.ndarray | None = None) -> OptimResult:
    """Optimise K candidates (module docstring).

    points (M, 3), contact (K, M) in [0, 1]; sdf: (SDFGrid of the canonical mesh, scale): the
    object's signed distance at scale s is s * sdf(x / s) (a union of convex hulls only bounds
    the depth inside by the distance to the nearest piece's face, which let a wrist sit 3 cm
    inside a can while the hulls said 8 mm); support:
    (normal (3,), offset); init_theta (K, 45), init_r (K, 3, 3), init_t (K, 3); mode ``"latent"``
    (needs ``prior`` and its features ``y`` (K, hidden)) or ``"direct"``; ``init_z`` (K, L) the
    latents to start from (default mu_p(y)); ``palm`` (K,) the candidates E_palm applies to.
    """
    if mode not in ("latent", "direct"):
        raise ValueError(f"mode: 'latent' or 'direct', got {mode!r}")
    f32 = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)
    pts, con = f32(points), f32(contact)
    grid, scale = sdf
    values, origin = grid.torch_buffers(dtype=torch.float32)
    depth_fn = lambda v: scale * sdf_query_torch(values, origin, grid.pitch, v / scale)
    sup = (f32(support[0]), float(support[1]))
    r6 = f32(np.asarray(init_r)[:, :, :2].transpose(0, 2, 1).reshape(-1, 6)).requires_grad_(True)
    tr = f32(init_t).clone().requires_grad_(True)
    if mode == "latent":
        if prior is None or y is None:
            raise ValueError("latent mode needs the grasp prior and its condition features y")
        with torch.no_grad():
            mu, logvar = prior.prior_stats(y)
        sigma = (0.5 * logvar).exp()
        z = (mu if init_z is None else f32(init_z)).clone().requires_grad_(True)
        groups = [{"params": [z], "lr": config.lr_latent}]
        theta_of = lambda: prior.decode(z, y)
    else:
        th = f32(init_theta).clone().requires_grad_(True)
        groups = [{"params": [th], "lr": config.lr_theta}]
        theta_of = lambda: th
    opt = torch.optim.Adam(groups + [{"params": [r6], "lr": config.lr_rot}, {"params": [tr], "lr": config.lr_transl}])

    def total(terms, z_term):
        c = config
        e = c.w_contact * terms["contact"] + c.w_pen * terms["pen"] + c.w_table * terms["table"] + c.w_limit * terms["limit"]
        if "opp" in terms:
            e = e + c.w_opp * terms["opp"] + c.w_palm * terms["palm"]
        return e + c.w_prior * z_term if z_term is not None else e

    palm_flag = f32(palm if palm is not None else np.zeros(len(init_t)))
    palmar = None
    initial = None
    for step in range(config.steps + 1):
        theta = theta_of()
        r = rot6d_to_matrix(r6.reshape(-1, 2, 3).transpose(1, 2).reshape(-1, 6))
        terms = _energy(rig, theta, r, tr, pts, con, depth_fn, sup, config, palm_flag, palmar)
        z_term = ((z - mu) / sigma).pow(2).mean(-1) if mode == "latent" else None
        if z_term is not None:
            terms["prior"] = z_term
        e = total(terms, z_term)
        if initial is None:
            initial = {k: v.detach().numpy().copy() for k, v in terms.items()}
        if step == config.steps:
            break
        opt.zero_grad(set_to_none=True)
        e.sum().backward()
        opt.step()
    with torch.no_grad():
        energies = e.detach().numpy().astype(np.float64)
        best = int(np.argmin(energies))
        theta = theta.detach().numpy().astype(np.float64)
        r = r.detach().numpy().astype(np.float64)
    t_all = tr.detach().numpy().astype(np.float64)
    return OptimResult(theta[best].reshape(15, 3), r[best], t_all[best], best, energies,
                       {k: float(v.detach()[best]) for k, v in terms.items()}, {k: float(v[best]) for k, v in initial.items()},
                       theta.reshape(-1, 15, 3), r, t_all, {k: v.detach().numpy().astype(np.float64) for k, v in terms.items()})


def complete_contact(rig, euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes: list,
                     margin: float = 0.0, max_press: float = MAX_PRESS, steps_n: int = PRESS_STEPS) -> np.ndarray:
    """euler (15, 3) with every finger pressed onto the hulls ``planes`` (module docstring);
    ``max_press`` rad of extra flexion at most, scanned in ``steps_n`` steps."""
    euler = np.array(euler, dtype=np.float64)
    cap_joint = np.array([c.joint for c in rig.capsules])
    radii = _radii(rig)
    lim = rig.limits[1:, 2]  # (15, 2) bend limits
    steps = np.linspace(0.0, max_press, steps_n)
    for finger, joints in FINGER_JOINTS.items():
        rows = np.array(joints) - 1
        mask = np.isin(cap_joint, joints)
        batch = np.repeat(euler[None], steps_n, 0)
        batch[:, rows, 2] = np.clip(batch[:, rows, 2] + steps[:, None], lim[rows, 0], lim[rows, 1])
        pts = posed_capsules(rig, batch)[:, mask] @ wrist_r.T + wrist_t  # (S, C, P, 3)
        s, c, p, _ = pts.shape
        d = (hull_sdf(pts.reshape(-1, 3), planes).reshape(s, c, p).min(2) - radii[mask][None]).min(1)
        if d[0] <= margin:
            continue  # already touching (or inside): leave it
        hit = np.flatnonzero(d <= margin)
        if len(hit):
            euler[rows] = batch[hit[0], rows]
    return euler


#: points per hull_sdf call of the batched queries: the (planes, points) buffer of a 30-50-plane
#: hull stays in cache (measured on the protocol's hulls: 512 points 2x faster per point than
#: 1,024, and 4,096 8x slower than 2,048; hull_sdf's own block is 16,384)
BATCH_SDF_POINTS = 512


def _blocks(n: int, size: int = BATCH_SDF_POINTS) -> list[slice]:
    """Slices of at most ``size`` covering range(n), none of a single point (unless n == 1)."""
    step = size - 1 if n > size and n % size == 1 else size
    return [slice(i, min(i + step, n)) for i in range(0, n, step)]


def _hull_sdf_gemm(points: np.ndarray, planes: list) -> np.ndarray:
    """``hull_sdf(points, planes)`` (no bounds) in blocks of ``BATCH_SDF_POINTS``, none of one
    point: a one-point block goes through BLAS's matrix-vector product, whose last bit can differ
    from the matrix-matrix product that every block of two or more points uses
    (tests/test_photohoi_v4_speed.py), so a batched call gives the same values as the per-grasp
    calls it replaces."""
    if len(points) <= 1:
        return hull_sdf(points, planes)
    return np.concatenate([hull_sdf(points[b], planes) for b in _blocks(len(points))])


def complete_contact_batch(rig, euler: np.ndarray, wrist_r: np.ndarray, wrist_t: np.ndarray, planes: list,
                           margin: float = 0.0, max_press: float = MAX_PRESS, steps_n: int = PRESS_STEPS) -> np.ndarray:
    """:func:`complete_contact` of K grasps at once: euler (K, 15, 3), wrist_r (K, 3, 3),
    wrist_t (K, 3) -> (K, 15, 3), the same values as K calls (photohoi-v4's fast path): one
    posing of every (grasp, finger, press step) and one distance query. A finger's capsules hang
    on its own joints only, so pressing the fingers in one batch instead of one after the other
    poses them identically."""
    euler = np.array(euler, dtype=np.float64)
    wrist_r, wrist_t = np.asarray(wrist_r, dtype=np.float64), np.asarray(wrist_t, dtype=np.float64)
    k = len(euler)
    fingers = list(FINGER_JOINTS.items())
    cap_joint = np.array([c.joint for c in rig.capsules])
    radii = _radii(rig)
    lim = rig.limits[1:, 2]  # (15, 2) bend limits
    steps = np.linspace(0.0, max_press, steps_n)
    batch = np.repeat(euler[:, None, None], len(fingers), 1).repeat(steps_n, 2)  # (K, F, S, 15, 3)
    masks, rows_of = [], []
    for f, (_, joints) in enumerate(fingers):
        rows = np.array(joints) - 1
        b = batch[:, f]
        b[:, :, rows, 2] = np.clip(b[:, :, rows, 2] + steps[None, :, None], lim[rows, 0], lim[rows, 1])
        masks.append(np.isin(cap_joint, joints))
        rows_of.append(rows)
    posed = posed_capsules(rig, batch.reshape(-1, *euler.shape[1:])).reshape(k, len(fingers), steps_n, -1,
                                                                              CAPSULE_SAMPLES, 3)
    # the per-(grasp, finger) points exactly as complete_contact forms them, then one query
    blocks = [posed[i, f][:, masks[f]] @ wrist_r[i].T + wrist_t[i] for i in range(k) for f in range(len(fingers))]
    dist = _hull_sdf_gemm(np.concatenate([b.reshape(-1, 3) for b in blocks]), planes)
    start = 0
    for n, blk in enumerate(blocks):
        i, f = divmod(n, len(fingers))
        s, c, p, _ = blk.shape
        d = (dist[start:start + s * c * p].reshape(s, c, p).min(2) - radii[masks[f]][None]).min(1)
        start += s * c * p
        if d[0] <= margin:
            continue  # already touching (or inside): leave it
        hit = np.flatnonzero(d <= margin)
        if len(hit):
            euler[i, rows_of[f]] = batch[i, f, hit[0], rows_of[f]]
    return euler
