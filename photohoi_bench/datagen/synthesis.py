"""Batched energy-based grasp optimisation of the rig on one shape (DexGraspNet-style).

One call of :func:`optimise_grasps` optimises B candidates at once (torch, CPU) from random
initialisations near the task's target surface:

- **initialisation**: a target point p with outward normal n is drawn from the action's TARGET
  samples (:mod:`~photohoi_bench.datagen.tasks`; not facing down); the palm faces the surface
  (palm normal = -n), the fingers point along a random tangent, and the palm-centre anchor is put
  ``init_distance`` (1-3 cm) off the surface; fingers start half-open (MCP/PIP/DIP bend uniform
  in ``init_bend``, thumb with random opposition) inside the joint limits;
- **contact set** per candidate: one of ``CONTACT_TEMPLATES`` (pinch, tripod, quad, five-finger
  and power grasps; push always uses the palm templates), drawn per candidate;
- **optimisation**: Adam on (wrist axis-angle, wrist translation, 15 x 3 joint Euler angles) for
  ``steps`` steps (the force-closure weight ramps linearly from 0 over the first ``fc_ramp``
  share of them, so contact is reached first), minimising the energy of :mod:`~photohoi_bench.datagen.energy`; after every step
  the Euler angles are projected into the rig's limit boxes. (DexGraspNet uses annealed MALA with
  contact-point switching; a fixed contact set per candidate with Adam is cheaper and the physics
  filter decides anyway.)

:func:`grasp_figures` then measures every candidate (max penetration, anchors in contact,
self-penetration, lowest point) for the geometric pre-filter (``passes_prefilter``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np
import torch

from photohoi_bench.datagen.energy import (
    EnergyWeights, avoid_energy, capsule_penetration_energy, contact_distance_energy, force_closure_energy, joint_limit_energy,
    nearest_distance, penetration_energy, self_penetration_energy, table_energy, total_energy,
)
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.geometry.sdf import SDFGrid
from photohoi_bench.hand import euler_to_hand_pose, euler_to_hand_pose_torch, forward_torch, make_params
from photohoi_bench.hand.collision import _capsule_tensors, self_penetration_torch
from photohoi_bench.hand.params import HandParams

__all__ = [
    "ANCHOR_NAMES", "CONTACT_TEMPLATES", "GraspProblem", "OptConfig", "OptResult", "grasp_figures",
    "optimise_grasps", "passes_prefilter",
]

ANCHOR_NAMES = (
    "thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip",
    "thumb2_pad", "thumb3_pad", "index2_pad", "index3_pad", "middle2_pad", "middle3_pad",
    "ring2_pad", "ring3_pad", "pinky2_pad", "pinky3_pad", "palm_centre",
)
#: contact sets (anchor names), drawn per candidate; "palm*" ones are the push templates
CONTACT_TEMPLATES: dict[str, tuple[str, ...]] = {
    "pinch": ("thumb_tip", "index_tip"),
    "tripod": ("thumb_tip", "index_tip", "middle_tip"),
    "quad": ("thumb_tip", "index_tip", "middle_tip", "ring_tip"),
    "five": ("thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip"),
    "power": ("thumb_tip", "thumb3_pad", "index_tip", "middle_tip", "ring_tip", "index3_pad", "middle3_pad",
              "ring3_pad", "palm_centre"),
    "palm": ("palm_centre", "index2_pad", "middle2_pad", "ring2_pad"),
    "palm_wrap": ("palm_centre", "thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip"),
}
GRASP_TEMPLATES = ("pinch", "tripod", "quad", "five", "power")
PUSH_TEMPLATES = ("palm", "palm_wrap")


@dataclass(frozen=True)
class OptConfig:
    """Settings of the optimiser and the geometric pre-filter (lengths m, angles rad)."""

    steps: int = 200
    fc_ramp: float = 0.5
    lr_transl: float = 2e-3
    lr_orient: float = 2e-2
    lr_pose: float = 4e-2
    weights: EnergyWeights = field(default_factory=EnergyWeights)
    init_distance: tuple[float, float] = (0.01, 0.03)
    init_bend: tuple[float, float] = (0.15, 0.6)
    table_clearance: float = 0.002
    avoid_margin: float = 0.01
    vertex_stride_avoid: int = 6
    max_target_points: int = 512
    max_avoid_points: int = 128
    # pre-filter
    max_penetration: float = 0.004
    contact_threshold: float = 0.005
    min_contacts: int = 2
    max_self_penetration: float = 0.002
    max_capsule_penetration: float = 0.003
    min_height: float = -0.002

    def to_dict(self) -> dict:
        d = asdict(self)
        d["weights"] = self.weights.to_dict()
        d["init_distance"], d["init_bend"] = list(self.init_distance), list(self.init_bend)
        return d


@dataclass(frozen=True, eq=False)
class GraspProblem:
    """One shape prepared for optimisation (canonical frame, metres).

    sdf: the object's grid; points (M, 3) / normals (M, 3): surface samples; centre (3,) and
    radius: bounding sphere of the mesh (force-closure normalisation); spacing: mean sample spacing.
    """

    sdf: SDFGrid
    points: np.ndarray
    normals: np.ndarray
    centre: np.ndarray
    radius: float
    spacing: float


@dataclass(frozen=True)
class OptResult:
    """B optimised candidates.

    params: numpy HandParams (B); euler (B, 15, 3); templates (B,) template names; history
    (steps + 1, B) total energy per step (row 0 = initial); terms: name -> (B,) final unweighted terms.
    """

    params: HandParams
    euler: np.ndarray
    templates: tuple[str, ...]
    history: np.ndarray
    terms: dict[str, np.ndarray]


def _frame_from(approach: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """Wrist rotation whose palm normal (hand -y) is ``approach`` and fingers (+x) ``tangent``."""
    y = -approach / np.linalg.norm(approach)
    x = tangent - np.dot(tangent, y) * y
    x /= np.linalg.norm(x)
    return np.stack([x, y, np.cross(x, y)], axis=1)


def _anchor_ids(rig) -> np.ndarray:
    return np.array([int(rig.anchors[n][0]) for n in ANCHOR_NAMES], dtype=np.int64)


def _initial(rig, problem: GraspProblem, target_mask: np.ndarray, n: int, rng: np.random.Generator,
             config: OptConfig):
    """(euler (n, 15, 3), global_orient (n, 3), transl (n, 3)) initial candidates."""
    ok = target_mask & (problem.normals[:, 2] > -0.5)
    if not ok.any():
        ok = target_mask
    idx = np.flatnonzero(ok)
    pick = idx[rng.integers(0, len(idx), size=n)]
    lim = rig.limits[1:]
    euler = np.zeros((n, 15, 3))
    bend = rng.uniform(*config.init_bend, size=(n, 15))
    euler[:, :, 2] = bend
    euler[:, :, 1] = rng.uniform(-0.1, 0.1, size=(n, 15))
    # thumb (MANO joints 13-15 -> rows 12-14): random opposition of the CMC joint
    euler[:, 12, 0] = rng.uniform(-0.6, 0.2, size=n)
    euler[:, 12, 1] = rng.uniform(-0.6, 0.0, size=n)
    euler[:, 12, 2] = rng.uniform(0.0, 0.5, size=n)
    euler = np.clip(euler, lim[..., 0], lim[..., 1])
    rots = np.empty((n, 3, 3))
    for i in range(n):
        nrm = problem.normals[pick[i]]
        t = rng.normal(size=3)
        t -= np.dot(t, nrm) * nrm
        if np.linalg.norm(t) < 1e-6:
            t = np.cross(nrm, [1.0, 0.0, 0.0]) if abs(nrm[0]) < 0.9 else np.cross(nrm, [0.0, 1.0, 0.0])
        rots[i] = _frame_from(-nrm, t)
    go = rot.matrix_to_axis_angle(rots)
    hp = euler_to_hand_pose(rig, euler)
    palm = int(rig.anchors["palm_centre"][0])
    with torch.no_grad():
        out = forward_torch(rig, make_params(torch.as_tensor(hp), torch.as_tensor(go)))
    palm0 = out.vertices[:, palm].numpy()
    dist = rng.uniform(*config.init_distance, size=n)
    target = problem.points[pick] + problem.normals[pick] * dist[:, None]
    return euler, go, target - palm0


CAPSULE_SAMPLES = 5


def capsule_points_torch(rig, out, scale: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Points along the axes of the rig's collision capsules (the geometry the simulator
    collides) and their radii: (B, C * CAPSULE_SAMPLES, 3), (B, C * CAPSULE_SAMPLES)."""
    joint, start, end, radius, rest, _ = _capsule_tensors(rig, out.joints.dtype, str(out.joints.device))
    rot_ = out.joint_transforms[:, joint, :3, :3]
    origin = out.joints[:, joint]
    s = scale[:, None, None]
    ps = origin + s * torch.einsum("bcik,ck->bci", rot_, start - rest)
    pe = origin + s * torch.einsum("bcik,ck->bci", rot_, end - rest)
    t = torch.linspace(0.0, 1.0, CAPSULE_SAMPLES, dtype=ps.dtype)
    pts = ps[:, :, None] + (pe - ps)[:, :, None] * t[None, None, :, None]
    rad = (radius[None, :, None] * s).expand(-1, -1, CAPSULE_SAMPLES)
    b = pts.shape[0]
    return pts.reshape(b, -1, 3), rad.reshape(b, -1)


def _subsample(points: np.ndarray, k: int) -> np.ndarray:
    """At most k of points (N, 3), evenly strided (deterministic)."""
    if len(points) <= k:
        return points
    return points[np.linspace(0, len(points) - 1, k).round().astype(np.int64)]


def _normals_fd(sdf: SDFGrid, points: torch.Tensor) -> torch.Tensor:
    """Unit SDF gradient at points (..., 3) by central differences of half a pitch (differentiable
    w.r.t. the points: the trilinear grid makes the difference quotient piecewise smooth)."""
    h = 0.5 * sdf.pitch
    g = []
    for k in range(3):
        e = torch.zeros(3, dtype=points.dtype)
        e[k] = h
        g.append(sdf.query_torch(points + e) - sdf.query_torch(points - e))
    g = torch.stack(g, -1)
    return g / (g.norm(dim=-1, keepdim=True) + 1e-9)


def optimise_grasps(rig, problem: GraspProblem, target_mask: np.ndarray, avoid_mask: np.ndarray, n: int,
                    rng: np.random.Generator, config: OptConfig = OptConfig(), *, push: bool = False,
                    dtype: torch.dtype = torch.float32) -> OptResult:
    """Optimise ``n`` candidates for one action (masks are over ``problem.points``)."""
    euler0, go0, tr0 = _initial(rig, problem, target_mask, n, rng, config)
    names = PUSH_TEMPLATES if push else GRASP_TEMPLATES
    templates = tuple(names[i] for i in rng.integers(0, len(names), size=n))
    active = np.zeros((n, len(ANCHOR_NAMES)), dtype=bool)
    for i, t in enumerate(templates):
        active[i, [ANCHOR_NAMES.index(a) for a in CONTACT_TEMPLATES[t]]] = True
    conv = lambda a: torch.as_tensor(np.array(a), dtype=dtype)
    euler = conv(euler0).requires_grad_(True)
    go = conv(go0).requires_grad_(True)
    tr = conv(tr0).requires_grad_(True)
    act = torch.as_tensor(active)
    ids = torch.as_tensor(_anchor_ids(rig))
    lim = conv(rig.limits[1:])
    tgt = conv(_subsample(problem.points[target_mask], config.max_target_points))
    avd = conv(_subsample(problem.points[avoid_mask], config.max_avoid_points))
    centre = conv(problem.centre)
    w = config.weights
    stride = max(1, int(config.vertex_stride_avoid))
    opt = torch.optim.Adam([{"params": [tr], "lr": config.lr_transl}, {"params": [go], "lr": config.lr_orient},
                            {"params": [euler], "lr": config.lr_pose}])

    def energy(fc_scale: float = 1.0):
        hp = euler_to_hand_pose_torch(rig, euler)
        params = HandParams(go, hp, tr, torch.ones(n, dtype=dtype))
        out = forward_torch(rig, params)
        v = out.vertices
        sdf_v = problem.sdf.query_torch(v)
        x = v[:, ids]
        cap_pts, cap_rad = capsule_points_torch(rig, out, params.scale)
        terms = {
            "dis": contact_distance_energy(sdf_v[:, ids], nearest_distance(x, tgt), act, problem.spacing),
            "pen": penetration_energy(sdf_v),
            "cpen": capsule_penetration_energy(problem.sdf.query_torch(cap_pts), cap_rad),
            "spen": self_penetration_energy(self_penetration_torch(rig, params)),
            "joint": joint_limit_energy(euler, lim),
            "fc": force_closure_energy(x, _normals_fd(problem.sdf, x), act, centre, problem.radius),
            "table": table_energy(v[..., 2], config.table_clearance),
        }
        if avd.shape[0]:
            terms["avoid"] = avoid_energy(nearest_distance(v[:, ::stride], avd), config.avoid_margin)
        weights = replace(w, fc=w.fc * fc_scale)
        return total_energy(terms, weights), terms

    history = []
    for step in range(config.steps):
        opt.zero_grad(set_to_none=True)
        e, _ = energy(min(1.0, step / max(1.0, config.fc_ramp * config.steps)))
        history.append(e.detach().numpy().astype(np.float64))
        e.sum().backward()
        opt.step()
        with torch.no_grad():
            euler.copy_(torch.maximum(torch.minimum(euler, lim[..., 1]), lim[..., 0]))
    with torch.no_grad():
        e, terms = energy()
    history.append(e.numpy().astype(np.float64))
    eu = euler.detach().numpy().astype(np.float64)
    params = make_params(euler_to_hand_pose(rig, eu), go.detach().numpy().astype(np.float64),
                         tr.detach().numpy().astype(np.float64))
    return OptResult(params, eu, templates, np.stack(history),
                     {k: v.numpy().astype(np.float64) for k, v in terms.items()})


def grasp_figures(rig, problem: GraspProblem, params: HandParams, sdf: SDFGrid | None = None,
                  contact_threshold: float = 0.005) -> dict[str, np.ndarray]:
    """Per-candidate figures (float64 numpy, evaluated on ``sdf`` or the problem's grid).

    max_penetration_m (B,) deepest hand-surface vertex, capsule_penetration_m (B,) deepest
    collision capsule (what the simulator collides), anchors_in_contact (B,) count of ANCHOR_NAMES within the threshold,
    tips_in_contact (B, 5) bool, palm_in_contact (B,) bool, self_penetration_m (B,) max pair
    depth, min_height_m (B,) lowest hand vertex.
    """
    sdf = sdf or problem.sdf
    from photohoi_bench.hand import forward, self_penetration

    out = forward(rig, params)
    v = out.vertices
    d = sdf.query(v.reshape(-1, 3)).reshape(v.shape[:2])
    ids = _anchor_ids(rig)
    near = np.abs(d[:, ids]) <= contact_threshold
    sp = self_penetration(rig, params)
    from photohoi_bench.hand.collision import posed_capsules

    cs, ce, cr = posed_capsules(rig, params)
    t = np.linspace(0.0, 1.0, 2 * CAPSULE_SAMPLES + 1)
    axis = cs[:, :, None] + (ce - cs)[:, :, None] * t[None, None, :, None]
    clear = sdf.query(axis.reshape(-1, 3)).reshape(axis.shape[:3]) - cr[:, :, None]
    return {
        "capsule_penetration_m": np.maximum(-clear.min(axis=(1, 2)), 0.0),
        "max_penetration_m": np.maximum(-d.min(axis=1), 0.0),
        "anchors_in_contact": near.sum(axis=1).astype(np.int64),
        "tips_in_contact": near[:, :5],
        "palm_in_contact": near[:, ANCHOR_NAMES.index("palm_centre")],
        "self_penetration_m": sp.max(axis=1) if sp.size else np.zeros(len(v)),
        "min_height_m": v[..., 2].min(axis=1),
    }


def passes_prefilter(figures: dict[str, np.ndarray], config: OptConfig = OptConfig()) -> np.ndarray:
    """(B,) bool: penetration, contacts, self-penetration and table clearance within the config.

    A grasp needs ``min_contacts`` anchors on the surface including the thumb tip or the palm
    (an opposing contact)."""
    opposing = figures["tips_in_contact"][:, 0] | figures["palm_in_contact"]
    return ((figures["max_penetration_m"] <= config.max_penetration)
            & (figures["anchors_in_contact"] >= config.min_contacts) & opposing
            & (figures["self_penetration_m"] <= config.max_self_penetration)
            & (figures["capsule_penetration_m"] <= config.max_capsule_penetration)
            & (figures["min_height_m"] >= config.min_height))
