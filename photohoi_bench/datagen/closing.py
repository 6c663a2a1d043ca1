"""Geometric closing of optimised grasps onto the simulator's collision geometry (auto-grasp).

The energy optimisation (:mod:`~photohoi_bench.datagen.synthesis`) works on the object's SDF grid
and the rig's skin; the simulator collides the rig's *capsules* with the object's *CoACD hulls*.
A pose that is optimal for the first can start the physics with a capsule a few millimetres
inside a hull (the solver then ejects the object) or a finger hovering 3 mm off the surface
(the 0.12 rad pre-squeeze then never builds a grip). :func:`close_onto_hulls` therefore finishes
every candidate the way the judge's scripted power grasp does (``hand/grasping.py``: palm 1 mm
from the near face, fingers closed until contact against the hull halfspaces), starting from the
optimised pose instead of a fixed frame:

1. **open**: every finger (and the thumb) opens along its bend joints (all three by the same
   angle, at most ``open_range``) until its capsules clear the hulls by ``finger_gap`` and the
   rest of the hand by ``self_tolerance``; spread
   and twist (and so the thumb's opposition) are kept;
2. **approach**: with the fingers opened to ``approach_open`` of their bend, the wrist moves along
   the palm normal until the first capsule comes within ``palm_gap`` of the hulls (palm
   templates: forward or back, within ``approach_range``; other templates only back off when the
   palm capsules are closer than ``palm_gap``);
3. **close**: joint by joint, proximal first (all fingers at once), each bend joint closes from
   its current angle towards its closing limit until the capsules from that joint outwards come
   within ``finger_gap`` of the hulls, or a capsule pair of the hand overlaps by more than
   ``self_tolerance`` (coarse scan, then bisection to ~0.1 degree).

The support (z = 0 in the canonical frame) counts as an obstacle too (``table_clearance``), so
closed fingers never curl under the object. Fingers that closed into a neighbour are opened
again until the hand is free of self-overlap (``self_tolerance``, step 4). A candidate left with a
capsule inside a hull gets a second pass (back off along the palm normal until clear, open,
close). Everything is batched numpy over candidates.

Distances are the hulls' halfspace distance (as ``hand.grasping.hull_sdf``: exact inside, a lower
bound near edges outside, so closure stops a little early there rather than late), with each
hull's near-parallel facets merged into one plane at the hull's exact support (``hull_set``,
``NORMAL_QUANTUM``): 3-4x fewer planes on CoACD pieces of curved objects, and within 0.42 mm of
the unmerged distance wherever that is under 1 cm (measured on a mug, bowl, can, sphere, box).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from photohoi_bench.hand.constants import FINGER_JOINTS
from photohoi_bench.hand.grasping import _BEND_MAX, _THUMB_BEND_MAX, HullBounds, hull_bounds, hull_sdf, posed_capsules

__all__ = ["CloseConfig", "DIGITS", "HullSet", "capsule_clearance", "close_onto_hulls", "contact_figures", "hull_set"]

FINGERS = tuple(FINGER_JOINTS)  # index, middle, pinky, ring, thumb (MANO order)
#: digit order of ``contact_figures``'s ``digit_contacts``: the keypoints' (thumb first)
DIGITS = ("thumb", "index", "middle", "ring", "pinky")
#: facet normals are clustered on this grid of their components (hull_set)
NORMAL_QUANTUM = 0.05
_DIRS = np.random.default_rng(0).normal(size=(256, 3))
_DIRS /= np.linalg.norm(_DIRS, axis=1, keepdims=True)


@dataclass(frozen=True)
class CloseConfig:
    """Settings of the closing (m, rad)."""

    enabled: bool = True
    palm_gap: float = 0.001
    finger_gap: float = 0.0005
    approach_range: float = 0.03
    approach_steps: int = 31
    approach_open: float = 0.3
    open_range: float = 1.2
    coarse_steps: int = 12
    bisect_steps: int = 7
    table_clearance: float = 0.002
    self_tolerance: float = 0.001

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class HullSet:
    """Halfspaces of the object's collision hulls (object frame) plus the support plane;
    ``spheres`` (H, 4) bounding sphere (centre, radius) per hull (inf radius: the support)."""

    planes: list  # [(normals (K, 3), offsets (K,))]
    n_object: int = -1  # the first n_object entries are the object's hulls (the rest: the support)
    spheres: np.ndarray | None = None
    padded: tuple | None = None  # all planes packed: (normals (3, P), offsets (P,), first plane of each hull (H,))
    bounds: HullBounds | None = None  # exact lower bounds of each entry's distance, for culling (hand.grasping)

    @property
    def object_planes(self) -> list:
        return self.planes if self.n_object < 0 else self.planes[:self.n_object]


def hull_set(hull_vertices, hull_faces, table_clearance: float = 0.002, table: bool = True) -> HullSet:
    """The hulls' (de-duplicated) halfspaces, and the support ``z <= table_clearance`` as one more."""
    import trimesh

    from photohoi_bench.geometry.convex import hull_halfspaces

    planes, spheres = [], []
    for v, f in zip(hull_vertices, hull_faces):
        v = np.asarray(v, dtype=np.float64)
        c = 0.5 * (v.min(0) + v.max(0))
        spheres.append(np.r_[c, np.linalg.norm(v - c, axis=1).max(), 0.0])
        n, d = hull_halfspaces(trimesh.Trimesh(np.asarray(v), np.asarray(f), process=False))
        # merge near-parallel facets (curved hulls have hundreds): one plane per cluster of normals
        # (components quantised to NORMAL_QUANTUM), its offset the hull's exact support along the
        # cluster's mean normal, so the merged polytope contains the hull and its distance errs
        # low by at most ~ r * angle^2 / 2 (< 0.3 mm here): the closing stops a hair early
        _, inv = np.unique(np.round(n / NORMAL_QUANTUM), axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        rep = np.zeros((inv.max() + 1, 3))
        np.add.at(rep, inv, n)
        rep /= np.linalg.norm(rep, axis=1, keepdims=True)
        sup = (v @ rep.T).max(axis=0)
        idx = np.arange(len(rep))
        n, d = rep, sup
        planes.append((n[idx], d[idx]))
        # kappa = min over directions u of max_k n_k . u (sampled, with 10 % slack): outside the
        # hull its halfspace distance is >= kappa |p - c| - r (o_k <= n_k . c + r)
        spheres[-1][4] = 0.9 * float((_DIRS @ n[idx].T).max(axis=1).min())
    if table:
        planes.append((np.array([[0.0, 0.0, 1.0]]), np.array([float(table_clearance)])))
        spheres.append(np.array([0.0, 0.0, 0.0, np.inf, 0.0]))
    sizes = np.array([len(o) for _, o in planes])
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    packed = (np.ascontiguousarray(np.concatenate([n for n, _ in planes]).T), np.concatenate([o for _, o in planes]), starts)
    centres = [sp[:3] for sp in spheres[:len(hull_vertices)]] + [None] * (len(planes) - len(hull_vertices))
    return HullSet(planes, len(hull_vertices), np.array(spheres), packed, hull_bounds(planes, centres))


def _hull_sdf(points: np.ndarray, hulls: HullSet, chunk: int = 4096) -> np.ndarray:
    """``hand.grasping.hull_sdf`` (max over a hull's planes, min over hulls): with the set's
    exact bounds, hulls that cannot be the nearest are skipped per point (the same values); without
    them, vectorised over all hulls at once (one matrix product per chunk of points, a segmented
    max over each hull's planes)."""
    if hulls.bounds is not None:
        return hull_sdf(points, hulls.planes, hulls.bounds)
    if hulls.padded is None:
        return hull_sdf(points, hulls.planes)
    nk, off, starts = hulls.padded
    out = np.empty(len(points))
    for i in range(0, len(points), chunk):
        d = points[i:i + chunk] @ nk - off  # (n, P) all planes of all hulls
        out[i:i + chunk] = np.maximum.reduceat(d, starts, axis=1).min(axis=1)
    return out


#: distances beyond this (m) need not be exact (the closing and the figures look at mm)
CULL_SLACK = 0.05


def _cap_meta(rig):
    joint = np.array([c.joint for c in rig.capsules])
    radii = np.array([c.radius for c in rig.capsules])
    return joint, radii


def capsule_clearance(rig, euler: np.ndarray, rot: np.ndarray, transl: np.ndarray, hulls: HullSet) -> np.ndarray:
    """Clearance (m) of every collision capsule from the hulls: euler (..., 15, 3), rot (..., 3, 3),
    transl (..., 3) -> (..., C); negative = inside."""
    lead = euler.shape[:-2]
    e = euler.reshape(-1, 15, 3)
    r = np.broadcast_to(rot, lead + (3, 3)).reshape(-1, 3, 3)
    t = np.broadcast_to(transl, lead + (3,)).reshape(-1, 3)
    pts = posed_capsules(rig, e)  # (N, C, S, 3) hand frame
    world = np.einsum("nij,ncsj->ncsi", r, pts) + t[:, None, None, :]
    n, c, s, _ = world.shape
    _, radii = _cap_meta(rig)
    d = _hull_sdf(world.reshape(-1, 3), hulls).reshape(n, c, s).min(-1) - radii[None]
    return d.reshape(lead + (c,))


def _finger_masks(rig) -> dict[str, list[np.ndarray]]:
    """finger -> [capsule mask of joints[k:] for k = 0, 1, 2]."""
    joint, _ = _cap_meta(rig)
    return {f: [np.isin(joint, js[k:]) for k in range(3)] for f, js in FINGER_JOINTS.items()}


def _per_finger_min(clear: np.ndarray, masks: list[np.ndarray]) -> np.ndarray:
    """clear (..., C) -> (..., F) min over each mask."""
    return np.stack([np.where(m, clear, np.inf).min(-1) for m in masks], -1)


def _self_depth(rig, euler: np.ndarray, masks: list[np.ndarray]) -> np.ndarray:
    """Deepest self-collision (m) of a pair involving each mask's capsules: euler (..., 15, 3) -> (..., F)."""
    from photohoi_bench.hand import euler_to_hand_pose, make_params, self_penetration
    from photohoi_bench.hand.collision import collision_pairs

    lead = euler.shape[:-2]
    e = euler.reshape(-1, 15, 3)
    depth = self_penetration(rig, make_params(euler_to_hand_pose(rig, e)))  # (N, P)
    pairs = collision_pairs(rig)
    out = []
    for m in masks:
        sel = m[pairs[:, 0]] | m[pairs[:, 1]]
        out.append(depth[:, sel].max(-1) if sel.any() else np.zeros(len(e)))
    return np.stack(out, -1).reshape(lead + (len(masks),))


def _bend_bounds(rig) -> tuple[np.ndarray, np.ndarray]:
    """(lo (15,), hi (15,)) bend range used by the closing (rows = joint id - 1)."""
    lo = rig.limits[1:, 2, 0].copy()
    hi = rig.limits[1:, 2, 1].copy()
    for f, js in FINGER_JOINTS.items():
        caps = _THUMB_BEND_MAX if f == "thumb" else tuple(_BEND_MAX[k] for k in range(3))
        for k, j in enumerate(js):
            hi[j - 1] = min(hi[j - 1], caps[k])
    return lo, hi


def _first_crossing(values: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Index of the first False along the last axis of ok (..., S); S where all True."""
    bad = ~ok
    first = np.argmax(bad, axis=-1)
    return np.where(bad.any(-1), first, ok.shape[-1])


def _open(rig, euler, rot, transl, hulls, config):
    """Step 1: every finger opens (its three bends by the same angle) until it clears the hulls
    and the rest of the hand."""
    lo, hi = _bend_bounds(rig)
    masks = _finger_masks(rig)
    taus = np.linspace(0.0, -config.open_range, config.coarse_steps + 1)
    batch = np.repeat(euler[:, None], len(taus), 1)  # (B, S, 15, 3)
    batch[..., 2] = np.clip(batch[..., 2] + taus[None, :, None], lo, np.maximum(hi, euler[:, None, :, 2]))
    clear = capsule_clearance(rig, batch, rot[:, None], transl[:, None], hulls)  # (B, S, C)
    fmask = [masks[f][0] for f in FINGERS]
    per = _per_finger_min(clear, fmask)
    free = per >= config.finger_gap
    ok = free & (_self_depth(rig, batch, fmask) <= config.self_tolerance)
    for fi, f in enumerate(FINGERS):
        # the least opening that clears object and hand; else the least that clears the object;
        # else the opening with the most clearance
        good, clr = ok[:, :, fi], free[:, :, fi]
        first_ok = np.where(good.any(1), np.argmax(good, axis=1),
                            np.where(clr.any(1), np.argmax(clr, axis=1), np.argmax(per[:, :, fi], axis=1)))
        rows = np.array(FINGER_JOINTS[f]) - 1
        euler[:, rows, 2] = np.clip(euler[:, rows, 2] + taus[first_ok][:, None], lo[rows],
                                    np.maximum(hi[rows], euler[:, rows, 2]))
    return euler


def _approach(rig, euler, rot, transl, palm_template, hulls, config, back_only_all=False):
    """Step 2: the wrist along the palm normal (module docstring). ``back_only_all``: every
    candidate only backs off, until no capsule is closer than ``palm_gap`` (the second pass)."""
    lo, _ = _bend_bounds(rig)
    normal = -rot[:, :, 1]  # palm normal (hand -y) in the world
    app = euler.copy()
    app[..., 2] = np.maximum(lo, app[..., 2] * config.approach_open)
    shifts = np.linspace(-config.approach_range, config.approach_range, config.approach_steps)
    tb = transl[:, None] + shifts[None, :, None] * normal[:, None]
    pose = app if not back_only_all else euler
    clear = capsule_clearance(rig, np.repeat(pose[:, None], len(shifts), 1), rot[:, None], tb, hulls)  # (B, S, C)
    joint, _ = _cap_meta(rig)
    all_min = clear.min(-1)
    palm_min = np.where(joint == 0, clear, np.inf).min(-1)
    zero = int(np.argmin(np.abs(shifts)))
    for i in range(len(euler)):
        if palm_template[i] and not back_only_all:
            k = _first_crossing(shifts, all_min[i] >= config.palm_gap)
            if k == 0:
                continue  # touching even when backed off: leave it (the pre-filter rejects it)
            euler[i] = app[i]
            transl[i] = transl[i] + shifts[k - 1] * normal[i]
            continue
        ref = all_min[i] if back_only_all else palm_min[i]
        if ref[zero] >= config.palm_gap:
            continue
        k = _first_crossing(shifts, ref >= config.palm_gap)
        if k == 0:
            continue
        transl[i] = transl[i] + min(shifts[k - 1], 0.0) * normal[i]
    return euler, transl


def _close(rig, euler, rot, transl, hulls, config):
    """Step 3: proximal first, every finger at once, each bend joint closes until its distal
    capsules touch the hulls (or the hand itself)."""
    lo, hi = _bend_bounds(rig)
    masks = _finger_masks(rig)
    gap = config.finger_gap
    us = np.linspace(0.0, 1.0, config.coarse_steps + 1)
    for k in range(3):
        rows = np.array([FINGER_JOINTS[f][k] - 1 for f in FINGERS])  # (F,)
        fmask = [masks[f][k] for f in FINGERS]
        start = euler[:, rows, 2]  # (B, F)
        top = np.maximum(hi[rows][None], start)
        vals = start[:, None] + (top - start)[:, None] * us[None, :, None]  # (B, S, F)
        batch = np.repeat(euler[:, None], len(us), 1)
        batch[:, :, rows, 2] = vals
        clear = capsule_clearance(rig, batch, rot[:, None], transl[:, None], hulls)
        ok = (_per_finger_min(clear, fmask) >= gap) & (_self_depth(rig, batch, fmask) <= config.self_tolerance)
        bad = ~ok  # (B, S, F)
        idx = np.where(bad.any(1), np.argmax(bad, axis=1), len(us))  # (B, F)
        lo_u = np.where(idx > 0, us[np.maximum(idx - 1, 0)], 0.0)
        hi_u = np.where(idx < len(us), us[np.minimum(idx, len(us) - 1)], 1.0)
        todo = (idx > 0) & (idx < len(us))
        for _ in range(config.bisect_steps):
            mid = 0.5 * (lo_u + hi_u)
            e2 = euler.copy()
            e2[:, rows, 2] = start + (top - start) * mid
            good = ((_per_finger_min(capsule_clearance(rig, e2, rot, transl, hulls), fmask) >= gap)
                    & (_self_depth(rig, e2, fmask) <= config.self_tolerance))
            lo_u = np.where(todo & good, mid, lo_u)
            hi_u = np.where(todo & ~good, mid, hi_u)
        u = np.where(idx == 0, 0.0, np.where(idx >= len(us), 1.0, lo_u))
        euler[:, rows, 2] = start + (top - start) * u
    return euler


def _resolve_self(rig, euler, rot, transl, hulls, config):
    """Step 4: fingers closed at the same time can end up overlapping a neighbour that stopped
    earlier; each finger in turn (thumb first) opens until its capsules overlap the final pose of
    the rest of the hand by at most ``self_tolerance`` (without entering the hulls; a finger
    that cannot is left as it is)."""
    lo, hi = _bend_bounds(rig)
    masks = _finger_masks(rig)
    taus = np.linspace(0.0, -config.open_range, config.coarse_steps + 1)
    for f in ("thumb", "index", "middle", "ring", "pinky"):
        m = [masks[f][0]]
        todo = np.flatnonzero(_self_depth(rig, euler, m)[:, 0] > config.self_tolerance)
        if len(todo) == 0:
            continue
        rows = np.array(FINGER_JOINTS[f]) - 1
        batch = np.repeat(euler[todo][:, None], len(taus), 1)
        batch[..., rows, 2] = np.clip(batch[..., rows, 2] + taus[None, :, None], lo[rows],
                                      np.maximum(hi[rows], euler[todo][:, None, rows, 2]))
        clear = _per_finger_min(capsule_clearance(rig, batch, rot[todo][:, None], transl[todo][:, None], hulls), m)[..., 0]
        good = (_self_depth(rig, batch, m)[..., 0] <= config.self_tolerance) & (clear >= config.finger_gap)  # (T, S)
        first = np.where(good.any(1), np.argmax(good, axis=1), 0)
        euler[todo] = batch[np.arange(len(todo)), first]
    return euler


def close_onto_hulls(rig, euler: np.ndarray, rot: np.ndarray, transl: np.ndarray, palm_template: np.ndarray,
                     hulls: HullSet, config: CloseConfig = CloseConfig()) -> tuple[np.ndarray, np.ndarray]:
    """Open, approach and close B candidates (module docstring): euler (B, 15, 3), rot (B, 3, 3)
    wrist rotations, transl (B, 3) wrist positions, palm_template (B,) bool -> (euler, transl).

    A candidate that still has a capsule inside the hulls afterwards (a palm or thumb-base capsule
    the opening cannot move) gets a second pass: the wrist backs off until no capsule is closer
    than ``palm_gap``, then opening and closing run again."""
    euler = np.array(euler, dtype=np.float64)
    transl = np.array(transl, dtype=np.float64)
    rot = np.asarray(rot, dtype=np.float64)
    palm_template = np.asarray(palm_template, dtype=bool)
    euler = _open(rig, euler, rot, transl, hulls, config)
    euler, transl = _approach(rig, euler, rot, transl, palm_template, hulls, config)
    euler = _close(rig, euler, rot, transl, hulls, config)
    bad = np.flatnonzero(capsule_clearance(rig, euler, rot, transl, hulls).min(-1) < 0.0)
    if len(bad):
        e, t, r = euler[bad], transl[bad], rot[bad]
        e = _open(rig, e, r, t, hulls, config)
        e, t = _approach(rig, e, r, t, palm_template[bad], hulls, config, back_only_all=True)
        euler[bad], transl[bad] = _close(rig, e, r, t, hulls, config), t
    return _resolve_self(rig, euler, rot, transl, hulls, config), transl


def contact_figures(rig, euler: np.ndarray, rot: np.ndarray, transl: np.ndarray, hulls: HullSet,
                    contact_distance: float = 0.0015) -> dict[str, np.ndarray]:
    """What the simulator will see at the start of a grasp, per candidate (B of them):

    ``capsule_clearance_m`` (B, C) of every collision capsule from the object's hulls (the support
    plane is left out); ``hull_penetration_m`` (B,) the deepest capsule inside a hull;
    ``capsule_contacts`` (B,) capsules within ``contact_distance``; ``thumb_contact`` /
    ``palm_contact`` / ``finger_contacts`` (B,) which of them; ``digit_contacts`` (B, 5) bool,
    whether any capsule of each digit touches, in :data:`DIGITS` order (thumb first); ``opposition`` (B,) the residual
    ``min || sum_i w_i n_i ||`` over convex weights w of the contacts' outward hull normals n_i (0:
    the contact normals can balance each other without friction; 1: they all face one way, the
    squeeze pushes the object out).
    """
    from scipy.optimize import nnls

    planes = hulls.object_planes
    b = len(euler)
    pts = posed_capsules(rig, np.asarray(euler).reshape(-1, 15, 3))  # (B, C, S, 3)
    world = np.einsum("bij,bcsj->bcsi", rot, pts) + np.asarray(transl)[:, None, None, :]
    _, c, s, _ = world.shape
    flat = world.reshape(-1, 3)
    best = np.full(len(flat), np.inf)
    normal = np.zeros((len(flat), 3))
    for n, off in planes:
        dist = flat @ n.T - off  # (N, K)
        k = np.argmax(dist, axis=1)
        dmax = dist[np.arange(len(flat)), k]
        closer = dmax < best
        best = np.where(closer, dmax, best)
        normal[closer] = n[k[closer]]
    joint, radii = _cap_meta(rig)
    d = best.reshape(b, c, s) - radii[None, :, None]
    arg = np.argmin(d, axis=2)
    clear = np.take_along_axis(d, arg[..., None], 2)[..., 0]
    nrm = normal.reshape(b, c, s, 3)[np.arange(b)[:, None], np.arange(c)[None], arg]  # (B, C, 3)
    touch = clear <= contact_distance
    thumb = np.isin(joint, FINGER_JOINTS["thumb"])
    palm = joint == 0
    opp = np.ones(b)
    for i in range(b):
        ns = nrm[i, touch[i]]
        if len(ns) >= 2:
            rho = 10.0
            a = np.vstack([ns.T, rho * np.ones(len(ns))])
            w, _ = nnls(a, np.array([0.0, 0.0, 0.0, rho]))
            opp[i] = float(np.linalg.norm(ns.T @ w) / max(w.sum(), 1e-9))
    return {
        "capsule_clearance_m": clear,
        "hull_penetration_m": np.maximum(-clear.min(axis=1), 0.0),
        "capsule_contacts": touch.sum(1).astype(np.int64),
        "thumb_contact": (touch & thumb[None]).any(1),
        "palm_contact": (touch & palm[None]).any(1),
        "finger_contacts": (touch & ~thumb[None] & ~palm[None]).sum(1).astype(np.int64),
        "digit_contacts": np.stack([(touch & np.isin(joint, FINGER_JOINTS[f])[None]).any(1) for f in DIGITS], 1),
        "opposition": opp,
    }
