"""Batched energy-based grasp optimisation of the rig on one shape (DexGraspNet-style).

One call of :func:`optimise_grasps` optimises B candidates at once (torch, CPU) from random
initialisations near the task's target surface:

- **initialisation** (DexGraspNet-style): a target point p with outward normal n is drawn from
  the action's TARGET samples (:mod:`~photohoi_bench.objects.affordance`; not facing down); the palm
  normal (hand -y) is the mean of -n and the direction from p to the object's centre
  (``init_centre_weight``), jittered (``init_jitter``); the fingers point along a random
  tangent; the hand's grasp point (on the palm surface, ``init_grasp_x`` along the fingers and
  ``init_grasp_z`` towards the thumb: between the thumb's closing path and the MCP line) is put
  ``init_distance`` (1-3 cm) off p along the approach; fingers start half-open (bend uniform in
  ``init_bend``) and the thumb *opposed*: CMC spread in ``init_thumb_spread`` (-45 to -20 deg,
  which swings it in front of the palm), twist and bend in ``init_thumb_twist`` /
  ``init_thumb_bend``;
- **contact set** per candidate: one of ``CONTACT_TEMPLATES`` (pinch, tripod, quad, five-finger
  and power grasps; push always uses the palm templates), drawn per candidate;
- **optimisation**: Adam on (wrist axis-angle, wrist translation, 15 x 3 joint Euler angles) for
  ``steps`` steps (the force-closure weight ramps linearly from 0 over the first ``fc_ramp``
  share of them, so contact is reached first), minimising the energy of :mod:`~photohoi_bench.datagen.energy`; after every step
  the Euler angles are projected into the rig's limit boxes. (DexGraspNet uses annealed MALA with
  contact-point switching; a fixed contact set per candidate with Adam is cheaper and the physics
  filter decides anyway.)

:func:`close_grasps` then finishes every candidate on the simulator's geometry
(:mod:`~photohoi_bench.datagen.closing`: open until clear, palm to 1 mm for palm templates,
fingers closed until contact against the CoACD hulls, as the judge's scripted power grasp does),
and :func:`candidate_figures` measures it (skin and capsule penetration, anchors in contact,
self-penetration, lowest point; capsule contacts with the hulls and the opposition of their
normals) for the pre-filter (:func:`passes_prefilter`). With ``hulls`` given to the optimiser,
E_cpen is measured against the collision hulls instead of the mesh's SDF (a cup's CoACD hull
fills its cavity; the skin may be inside it, the capsules may not).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np
import torch

from photohoi_bench.datagen.closing import CloseConfig, HullSet, close_onto_hulls, contact_figures
from photohoi_bench.datagen.pairs import PAIR_ANCHORS, PairConfig, antipodal_pairs, pair_initial
from photohoi_bench.datagen.energy import (
    EnergyWeights, avoid_energy, capsule_penetration_energy, contact_distance_energy, force_closure_energy, joint_limit_energy,
    nearest_distance, penetration_energy, self_penetration_energy, table_energy, total_energy,
)
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.geometry.sdf import SDFGrid
from photohoi_bench.hand import euler_to_hand_pose, euler_to_hand_pose_torch, forward_torch, make_params
from photohoi_bench.hand.collision import AXIS_SAMPLES, capsule_points_torch, self_penetration_torch
from photohoi_bench.hand.params import HandParams

__all__ = [
    "ANCHOR_NAMES", "CONTACT_TEMPLATES", "GraspProblem", "OptConfig", "OptResult", "PAIR_TEMPLATES", "candidate_figures",
    "close_grasps", "grasp_figures", "optimise_grasp_groups", "optimise_grasps", "optimise_pair_groups", "passes_prefilter", "prefilter_failures",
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
    # across an antipodal pair (datagen.pairs): thumb and index tips assigned to the pair's points
    "pinch_pair": ("thumb_tip", "index_tip"),
    "tripod_pair": ("thumb_tip", "index_tip", "middle_tip"),
}
GRASP_TEMPLATES = ("pinch", "tripod", "quad", "five", "power")
PUSH_TEMPLATES = ("palm", "palm_wrap")
PAIR_TEMPLATES = ("pinch_pair", "tripod_pair")


@dataclass(frozen=True)
class OptConfig:
    """Settings of the optimiser and the geometric pre-filter (lengths m, angles rad)."""

    steps: int = 100
    fc_ramp: float = 0.5
    lr_transl: float = 2e-3
    lr_orient: float = 2e-2
    lr_pose: float = 4e-2
    weights: EnergyWeights = field(default_factory=EnergyWeights)
    close: CloseConfig = field(default_factory=CloseConfig)
    init_distance: tuple[float, float] = (0.01, 0.03)
    init_bend: tuple[float, float] = (0.15, 0.6)
    init_thumb_twist: tuple[float, float] = (-0.6, 0.2)
    init_thumb_spread: tuple[float, float] = (-0.78, -0.35)
    init_thumb_bend: tuple[float, float] = (0.0, 0.5)
    init_grasp_x: tuple[float, float] = (0.06, 0.09)
    init_grasp_z: tuple[float, float] = (-0.03, 0.0)
    init_centre_weight: float = 0.5
    init_jitter: float = 0.15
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
    hull_contact_distance: float = 0.0015
    max_hull_penetration: float = 0.002
    min_capsule_contacts: int = 2
    max_opposition: float = 0.5

    def to_dict(self) -> dict:
        d = asdict(self)
        d["weights"] = self.weights.to_dict()
        for k in ("init_distance", "init_bend", "init_thumb_twist", "init_thumb_spread", "init_thumb_bend", "init_grasp_x",
                  "init_grasp_z"):
            d[k] = list(getattr(self, k))
        d["close"] = self.close.to_dict()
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
    (steps + 1, B) full-weight total energy per step (row 0 = initial; :func:`close_grasps` appends
    the closed pose's row); terms: name -> (B,) final unweighted terms.
    """

    params: HandParams
    euler: np.ndarray
    templates: tuple[str, ...]
    history: np.ndarray
    terms: dict[str, np.ndarray]
    targets: np.ndarray | None = None  # (B, A, 3) assigned anchor targets (NaN: none), pair candidates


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
    """(euler (n, 15, 3), global_orient (n, 3), transl (n, 3)) initial candidates (module doc)."""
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
    # thumb (MANO joints 13-15 -> rows 12-14): the CMC opposed, in front of the palm (spread
    # towards -45 deg swings the thumb under the palm, twist turns its pad towards the fingers)
    euler[:, 12, 0] = rng.uniform(*config.init_thumb_twist, size=n)
    euler[:, 12, 1] = rng.uniform(*config.init_thumb_spread, size=n)
    euler[:, 12, 2] = rng.uniform(*config.init_thumb_bend, size=n)
    euler = np.clip(euler, lim[..., 0], lim[..., 1])
    rots = np.empty((n, 3, 3))
    centre = np.asarray(problem.centre, dtype=np.float64)
    for i in range(n):
        p, nrm = problem.points[pick[i]], problem.normals[pick[i]]
        # palm normal: between the inward surface normal and the direction to the centre, jittered
        inward = centre - p
        inward = inward / max(np.linalg.norm(inward), 1e-9)
        a = (1.0 - config.init_centre_weight) * -nrm + config.init_centre_weight * inward
        a = a / max(np.linalg.norm(a), 1e-9) + rng.normal(scale=config.init_jitter, size=3)
        if np.dot(a, -nrm) < 0.2:  # never approach from inside the surface
            a = -nrm
        a /= np.linalg.norm(a)
        t = rng.normal(size=3)
        t -= np.dot(t, a) * a
        if np.linalg.norm(t) < 1e-6:
            t = np.cross(a, [1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.cross(a, [0.0, 1.0, 0.0])
        rots[i] = _frame_from(a, t)
    go = rot.matrix_to_axis_angle(rots)
    dist = rng.uniform(*config.init_distance, size=n)
    # the hand's grasp point (on the palm surface, between the thumb's closing path and the
    # fingers' MCP line, so that the object ends up between thumb and fingers) on the line
    # through the target point along the approach, init_distance off the surface
    scale = float(rig.scale)
    grasp = np.stack([rng.uniform(*config.init_grasp_x, size=n) * rig.mirror_sign * scale,
                      np.full(n, -0.013 * scale), rng.uniform(*config.init_grasp_z, size=n) * scale], 1)
    approach = rots[:, :, 1] * -1.0
    target = problem.points[pick] - approach * dist[:, None]
    return euler, go, target - np.einsum("nij,nj->ni", rots, grasp)


CAPSULE_SAMPLES = AXIS_SAMPLES  # points per capsule axis in E_cpen (the figures use 2x + 1)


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


def _templates_and_active(names, n, rng):
    templates = tuple(names[i] for i in rng.integers(0, len(names), size=n))
    active = np.zeros((n, len(ANCHOR_NAMES)), dtype=bool)
    for i, t in enumerate(templates):
        active[i, [ANCHOR_NAMES.index(a) for a in CONTACT_TEMPLATES[t]]] = True
    return templates, active


def _grouped_nearest(points: torch.Tensor, targets: list[torch.Tensor], bounds: list[tuple[int, int]]) -> torch.Tensor:
    """Distance (B, N) of points (B, N, 3) to the nearest of their own group's targets: the
    candidates ``bounds[g]`` = (start, stop) belong to group g, whose targets are ``targets[g]``
    (T_g, 3); +inf where a group has none. One small cdist per group instead of a masked one
    over every group's targets (5x less work with 5 actions, and no (B, N, T) mask)."""
    return torch.cat([nearest_distance(points[s:e], t) for (s, e), t in zip(bounds, targets) if e > s])


def _group_points(points: np.ndarray, masks: list[np.ndarray], k: int) -> list[np.ndarray]:
    """Each group's masked points, subsampled to at most k."""
    return [_subsample(points[m], k) for m in masks]


def _group_bounds(group_of: np.ndarray, n_groups: int) -> list[tuple[int, int]]:
    """(start, stop) of each group's candidates; candidates are listed group by group."""
    group_of = np.asarray(group_of)
    if np.any(np.diff(group_of) < 0):
        raise ValueError("candidates must be listed group by group (group_of non-decreasing)")
    stops = np.searchsorted(group_of, np.arange(n_groups), side="right")
    starts = np.searchsorted(group_of, np.arange(n_groups), side="left")
    return [(int(a), int(b)) for a, b in zip(starts, stops)]


def hull_sdf_torch(points: torch.Tensor, planes: torch.Tensor) -> torch.Tensor:
    """Halfspace distance (..., ) of points (..., 3) to a union of convex hulls given as padded
    planes (H, K, 4) = (normal, offset); the torch twin of ``hand.grasping.hull_sdf``.

    Differentiable w.r.t. the points only. The (N, H, K) plane distances are computed without
    autograd and the gradient is routed to the one plane that decides each point, the plane
    ``min_h max_k`` picks (which is what autograd through max and min does): the same values and
    gradients, without keeping and back-propagating the (N, H, K) tensor."""
    p = points.reshape(-1, 3)
    with torch.no_grad():
        d = torch.einsum("nj,hkj->nhk", p, planes[..., :3]) - planes[None, ..., 3]
        per_hull, plane = d.max(dim=-1)
        value, hull = per_hull.min(dim=-1)
    if p.requires_grad:
        normal = planes[hull, plane.gather(1, hull[:, None])[:, 0], :3]
        linear = (p * normal).sum(-1)
        value = value + (linear - linear.detach())  # the value unchanged, the gradient d/dp = normal
    return value.reshape(points.shape[:-1])


def _padded_planes(hulls: HullSet, dtype: torch.dtype) -> torch.Tensor:
    planes = hulls.object_planes
    k = max(len(o) for _, o in planes)
    out = np.zeros((len(planes), k, 4))
    out[..., 3] = 1e3  # padding: 0 . x - 1e3, never the max
    for h, (n, o) in enumerate(planes):
        out[h, :len(o), :3], out[h, :len(o), 3] = n, o
    return torch.as_tensor(out, dtype=dtype)


def _energy_model(rig, problem: GraspProblem, groups: list[tuple[np.ndarray, np.ndarray]], group_of: np.ndarray,
                  active: np.ndarray, config: OptConfig, dtype: torch.dtype, hulls: HullSet | None = None,
                  targets: np.ndarray | None = None):
    """energy(euler, go, tr, fc_scale) -> (total (B,), terms) for candidates with contact sets
    ``active`` (B, A); candidate b belongs to ``groups[group_of[b]]`` = (target mask, avoid mask).
    With ``hulls``, E_cpen measures the capsules against the collision hulls (what the simulator
    collides) instead of the mesh's SDF grid. ``targets`` (B, A, 3), NaN where none, assigns
    anchors their contact points (E_dis measures the distance to them)."""
    planes = _padded_planes(hulls, dtype) if hulls is not None else None
    conv = lambda a: torch.as_tensor(np.array(a), dtype=dtype)
    act = torch.as_tensor(active)
    ids = torch.as_tensor(_anchor_ids(rig))
    lim = conv(rig.limits[1:])
    bounds = _group_bounds(group_of, len(groups))
    tgt = [conv(p).reshape(-1, 3) for p in _group_points(problem.points, [g[0] for g in groups], config.max_target_points)]
    avd = [conv(p).reshape(-1, 3) for p in _group_points(problem.points, [g[1] for g in groups], config.max_avoid_points)]
    centre = conv(problem.centre)
    w = config.weights
    stride = max(1, int(config.vertex_stride_avoid))
    assigned = None if targets is None else torch.as_tensor(~np.isnan(targets).any(-1))
    tpoints = None if targets is None else conv(np.nan_to_num(targets))

    def energy(euler, go, tr, fc_scale: float = 1.0):
        n = euler.shape[0]
        hp = euler_to_hand_pose_torch(rig, euler)
        params = HandParams(go, hp, tr, torch.ones(n, dtype=dtype))
        out = forward_torch(rig, params)
        v = out.vertices
        sdf_v = problem.sdf.query_torch(v)
        x = v[:, ids]
        cap_pts, cap_rad = capsule_points_torch(rig, out, params.scale)
        terms = {
            "dis": contact_distance_energy(sdf_v[:, ids], _grouped_nearest(x, tgt, bounds), act, problem.spacing,
                                           None if tpoints is None else (x - tpoints).norm(dim=-1), assigned),
            "pen": penetration_energy(sdf_v),
            "cpen": capsule_penetration_energy(problem.sdf.query_torch(cap_pts) if planes is None
                                               else hull_sdf_torch(cap_pts, planes), cap_rad),
            "spen": self_penetration_energy(self_penetration_torch(rig, params)),
            "joint": joint_limit_energy(euler, lim),
            "fc": force_closure_energy(x, _normals_fd(problem.sdf, x), act, centre, problem.radius),
            "table": table_energy(v[..., 2], config.table_clearance),
        }
        if any(a.shape[0] for a in avd):
            terms["avoid"] = avoid_energy(_grouped_nearest(v[:, ::stride], avd, bounds), config.avoid_margin)
        weights = replace(w, fc=w.fc * fc_scale)
        return total_energy(terms, weights), terms

    return energy, lim


#: one group of candidates: (target mask (M,), avoid mask (M,), count, push)
Group = tuple


def optimise_grasp_groups(rig, problem: GraspProblem, groups: list[Group], rng: np.random.Generator,
                          config: OptConfig = OptConfig(), dtype: torch.dtype = torch.float32,
                          hulls: HullSet | None = None,
                          group_templates: list[tuple[str, ...] | None] | None = None) -> OptResult:
    """Optimise several groups of candidates (one per action: target and avoid masks over
    ``problem.points``, a count, push or not) in one batch; the result lists them group by group.
    Each group draws its initialisations and then its templates from ``rng``, in group order:
    from ``group_templates[g]`` where given (names of ``CONTACT_TEMPLATES``), else from the push
    or grasp templates."""
    inits, templates, actives, gof = [], [], [], []
    for g, (target, avoid, n, push) in enumerate(groups):
        inits.append(_initial(rig, problem, target, n, rng, config))
        names = group_templates[g] if group_templates is not None and group_templates[g] else None
        t, a = _templates_and_active(names or (PUSH_TEMPLATES if push else GRASP_TEMPLATES), n, rng)
        templates.extend(t)
        actives.append(a)
        gof.append(np.full(n, g, dtype=np.int64))
    euler0, go0, tr0 = (np.concatenate([x[k] for x in inits]) for k in range(3))
    return _descend(rig, problem, groups, np.concatenate(gof), np.concatenate(actives), tuple(templates),
                    euler0, go0, tr0, config, dtype, hulls)


def optimise_pair_groups(rig, problem: GraspProblem, groups: list[Group], rng: np.random.Generator,
                         config: OptConfig = OptConfig(), pair_config: PairConfig | None = None,
                         dtype: torch.dtype = torch.float32, hulls: HullSet | None = None
                         ) -> tuple[OptResult | None, list[Group], dict[str, int]]:
    """Candidates placed across antipodal pairs (:mod:`~photohoi_bench.datagen.pairs`), one group
    per action as :func:`optimise_grasp_groups` (the finger point avoids the group's avoid mask;
    push groups get none), optimised with the thumb and index tips assigned to the pair.

    Returns (result or None when no pair
    was found; the groups in their order, push ones included, with the counts actually made;
    dropped reason -> count: ``no_pair`` requested pairs without a partner point, ``unplaced``
    placed without a roll that clears the support or a pre-shape wide enough, which are still
    optimised)."""
    pair_config = pair_config or PairConfig()
    anchor_cols = [ANCHOR_NAMES.index(a) for a in PAIR_ANCHORS]
    made, templates, actives, gof, inits, targets = [], [], [], [], [], []
    dropped = {"no_pair": 0, "unplaced": 0}
    for g, (target, avoid, n, push) in enumerate(groups):
        if push:
            made.append((target, avoid, 0, push))
            continue
        i1, i2, missing = antipodal_pairs(problem.points, problem.normals, target, ~avoid, n, rng, pair_config)
        dropped["no_pair"] += missing
        k = len(i1)
        made.append((target, avoid, k, push))
        if k == 0:
            continue
        # the free candidates' initial pose (fingers half open, thumb opposed); its wrist draws are
        # discarded but stay in the shape's random stream, which the shards are made from
        euler0, _, _ = _initial(rig, problem, target, k, rng, config)
        p1, p2 = problem.points[i1], problem.points[i2]
        e, go, tr, placed = pair_initial(rig, p1, p2, euler0, rng, pair_config)
        dropped["unplaced"] += int((~placed).sum())
        t, a = _templates_and_active(PAIR_TEMPLATES, k, rng)
        tg = np.full((k, len(ANCHOR_NAMES), 3), np.nan)
        tg[:, anchor_cols[0]], tg[:, anchor_cols[1]] = p1, p2
        gof.append(np.full(k, g, dtype=np.int64))
        templates.extend(t)
        actives.append(a)
        inits.append((e, go, tr))
        targets.append(tg)
    if not inits:
        return None, made, dropped
    euler0, go0, tr0 = (np.concatenate([x[k] for x in inits]) for k in range(3))
    res = _descend(rig, problem, made, np.concatenate(gof), np.concatenate(actives), tuple(templates),
                   euler0, go0, tr0, replace(config, steps=pair_config.steps), dtype, hulls, np.concatenate(targets))
    return res, made, dropped


def _descend(rig, problem: GraspProblem, groups: list[Group], group_of: np.ndarray, active: np.ndarray,
             templates: tuple[str, ...], euler0: np.ndarray, go0: np.ndarray, tr0: np.ndarray, config: OptConfig,
             dtype: torch.dtype, hulls: HullSet | None, targets: np.ndarray | None = None) -> OptResult:
    """Adam on the energy from the given initial candidates (module docstring)."""
    conv = lambda a: torch.as_tensor(np.array(a), dtype=dtype)
    euler = conv(euler0).requires_grad_(True)
    go = conv(go0).requires_grad_(True)
    tr = conv(tr0).requires_grad_(True)
    energy, lim = _energy_model(rig, problem, [(g[0], g[1]) for g in groups], group_of, active, config, dtype, hulls,
                                targets)
    opt = torch.optim.Adam([{"params": [tr], "lr": config.lr_transl}, {"params": [go], "lr": config.lr_orient},
                            {"params": [euler], "lr": config.lr_pose}])
    history = []
    for step in range(config.steps):
        opt.zero_grad(set_to_none=True)
        e, terms = energy(euler, go, tr, min(1.0, step / max(1.0, config.fc_ramp * config.steps)))
        # the history is the full-weight energy (the ramped one is not comparable across steps)
        history.append(total_energy({k: v.detach() for k, v in terms.items()}, config.weights).numpy().astype(np.float64))
        e.sum().backward()
        opt.step()
        with torch.no_grad():
            euler.copy_(torch.maximum(torch.minimum(euler, lim[..., 1]), lim[..., 0]))
    with torch.no_grad():
        e, terms = energy(euler, go, tr)
    history.append(e.numpy().astype(np.float64))
    eu = euler.detach().numpy().astype(np.float64)
    params = make_params(euler_to_hand_pose(rig, eu), go.detach().numpy().astype(np.float64),
                         tr.detach().numpy().astype(np.float64))
    return OptResult(params, eu, templates, np.stack(history),
                     {k: v.numpy().astype(np.float64) for k, v in terms.items()}, targets)


def optimise_grasps(rig, problem: GraspProblem, target_mask: np.ndarray, avoid_mask: np.ndarray, n: int,
                    rng: np.random.Generator, config: OptConfig = OptConfig(), *, push: bool = False,
                    dtype: torch.dtype = torch.float32) -> OptResult:
    """Optimise ``n`` candidates for one action (masks are over ``problem.points``)."""
    return optimise_grasp_groups(rig, problem, [(target_mask, avoid_mask, n, push)], rng, config, dtype)


def close_grasps(rig, problem: GraspProblem, result: OptResult, groups: list[Group], hulls: HullSet,
                 config: OptConfig = OptConfig(), dtype: torch.dtype = torch.float32) -> OptResult:
    """The optimised candidates (of ``groups``, as :func:`optimise_grasp_groups`) closed onto the
    collision hulls (:mod:`~photohoi_bench.datagen.closing`), with their energy terms re-evaluated
    at the closed pose (``history`` keeps the optimisation's rows and gets the closed pose's
    energy appended)."""
    if not config.close.enabled:
        return result
    n = len(result.templates)
    go = np.asarray(result.params.global_orient, dtype=np.float64)
    rots = rot.axis_angle_to_matrix(go)
    palm = np.array(["palm_centre" in CONTACT_TEMPLATES[t] for t in result.templates])
    eu, tr = close_onto_hulls(rig, result.euler, rots, np.asarray(result.params.transl, dtype=np.float64), palm, hulls,
                              config.close)
    active = np.zeros((n, len(ANCHOR_NAMES)), dtype=bool)
    for i, t in enumerate(result.templates):
        active[i, [ANCHOR_NAMES.index(a) for a in CONTACT_TEMPLATES[t]]] = True
    group_of = np.concatenate([np.full(g[2], k, dtype=np.int64) for k, g in enumerate(groups)])
    energy, _ = _energy_model(rig, problem, [(g[0], g[1]) for g in groups], group_of, active, config, dtype, hulls,
                              result.targets)
    conv = lambda a: torch.as_tensor(np.array(a), dtype=dtype)
    with torch.no_grad():
        e, terms = energy(conv(eu), conv(go), conv(tr))
    params = make_params(euler_to_hand_pose(rig, eu), go, tr)
    history = np.concatenate([result.history, e.numpy().astype(np.float64)[None]])
    return OptResult(params, eu, result.templates, history, {k: v.numpy().astype(np.float64) for k, v in terms.items()},
                     result.targets)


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


def candidate_figures(rig, problem: GraspProblem, result: OptResult, hulls: HullSet | None,
                      config: OptConfig = OptConfig()) -> dict[str, np.ndarray]:
    """:func:`grasp_figures` plus, with ``hulls``, the simulator-side figures of
    :func:`~photohoi_bench.datagen.closing.contact_figures` (capsules against the collision hulls)."""
    fig = grasp_figures(rig, problem, result.params, contact_threshold=config.contact_threshold)
    if hulls is not None:
        rots = rot.axis_angle_to_matrix(np.asarray(result.params.global_orient, dtype=np.float64))
        cf = contact_figures(rig, result.euler, rots, np.asarray(result.params.transl, dtype=np.float64), hulls,
                             config.hull_contact_distance)
        cf.pop("capsule_clearance_m")
        fig.update(cf)
    return fig


def prefilter_failures(figures: dict[str, np.ndarray], config: OptConfig = OptConfig()) -> dict[str, np.ndarray]:
    """criterion -> (B,) bool, the candidates that fail it (:func:`passes_prefilter`; one candidate
    may fail several; a NaN figure fails). Criteria: ``penetration``, ``self_penetration``, ``capsule_penetration``,
    ``below_table`` and, with the simulator-side figures, ``hull_penetration``,
    ``capsule_contacts``, ``opposition``; without them ``anchor_contacts`` and ``no_opposing_contact``."""
    fails = {
        "penetration": ~(figures["max_penetration_m"] <= config.max_penetration),
        "self_penetration": ~(figures["self_penetration_m"] <= config.max_self_penetration),
        "capsule_penetration": ~(figures["capsule_penetration_m"] <= config.max_capsule_penetration),
        "below_table": ~(figures["min_height_m"] >= config.min_height),
    }
    if "opposition" in figures:
        fails["hull_penetration"] = ~(figures["hull_penetration_m"] <= config.max_hull_penetration)
        fails["capsule_contacts"] = ~(figures["capsule_contacts"] >= config.min_capsule_contacts)
        fails["opposition"] = ~(figures["opposition"] <= config.max_opposition)
    else:
        fails["anchor_contacts"] = ~(figures["anchors_in_contact"] >= config.min_contacts)
        fails["no_opposing_contact"] = ~(figures["tips_in_contact"][:, 0] | figures["palm_in_contact"])
    return fails


def passes_prefilter(figures: dict[str, np.ndarray], config: OptConfig = OptConfig()) -> np.ndarray:
    """(B,) bool: the geometric pre-filter that decides which candidates are replayed in physics.

    Always: skin penetration <= ``max_penetration``, collision-capsule penetration of the SDF
    <= ``max_capsule_penetration``, self-penetration <= ``max_self_penetration``, lowest hand
    point >= ``min_height``. With the simulator-side figures (:func:`candidate_figures` with
    hulls): capsule penetration of the collision hulls <= ``max_hull_penetration``, at least
    ``min_capsule_contacts`` capsules touching the hulls, and contact normals that can balance each other (``opposition`` <= ``max_opposition``; measured
    on a labelled batch, this predicts the hold test best, see the datagen report). Without them
    (figures of :func:`grasp_figures` only): ``min_contacts`` anchors on the surface including the
    thumb tip or the palm. The failing criteria of each candidate: :func:`prefilter_failures`."""
    return ~np.logical_or.reduce(list(prefilter_failures(figures, config).values()))
