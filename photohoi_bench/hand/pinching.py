"""Pure-geometry precision pinches of the rig from above (no physics): thumb against index + middle.

The side power grasp of :mod:`photohoi_bench.hand.grasping` wraps objects that stand up and are at
most ~8 cm deep. A person picks flat, thin or wide things up differently: a knife, a spoon, a
marker, a remote or a sponge lying on the table is pinched from above, the thumb on one side and
the index and middle finger pads on the other, across the thin horizontal axis; a tall flat box
(a cereal box) likewise across its thin axis near its top; a bowl, a bin, a tray or a plate by its
rim, the thumb inside and the fingers outside the wall (Feix et al., "The GRASP taxonomy", IEEE THMS
2016: "prismatic 2 finger" / "tip pinch" and "lateral" rim grasps).

One pinch synergy serves them all: the digits move on straight lines in joint space from an open
pre-shape (:data:`PINCH_OPEN_DEG`, thumb tip 15 cm from the finger tips) to the closed pinch
(:data:`PINCH_CLOSED_DEG`, the thumb tip on the index/middle tips' midpoint, solved once on the
rig's kinematics by least squares). A pinch is described by the thumb's and the fingers'
closure parameters (s_thumb, s_fingers) in [0, 1].

- :func:`pinch_pose`: the (15, 3) Euler angles of a closure (ring and pinky straight, out of the way);
- :func:`place_pinch`: the wrist so that the pinch line (thumb tip -> finger tips, at the opening
  that spans the object's local width) lies along a given horizontal axis through a given point,
  the palm above the tips;
- :func:`close_pinch`: the thumb and the finger pair close, each along the synergy, until their
  capsules touch the hulls (or come within ``margin``);
- :func:`pinch_site`: where to pinch an object from its hulls: across its thin horizontal axis
  through its centre of mass, or, for an open container too wide to span, across its wall on
  the rim nearest the hand.

SI units; the object is given as convex hulls in the world frame (halfspaces from
:func:`photohoi_bench.hand.grasping.hull_planes`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.hand.constants import FINGER_JOINTS, NUM_JOINTS
from photohoi_bench.hand.grasping import _radii, hull_sdf, posed_capsules

__all__ = ["PINCH_CLOSED_DEG", "PINCH_OPEN_DEG", "PinchSite", "close_pinch", "closure_for_gap", "pinch_gap", "pinch_pose",
           "pinch_site", "place_pinch"]

#: closed pinch (deg): thumb CMC (twist, spread, bend), MCP bend, IP bend; index and middle (MCP,
#: PIP, DIP) bend. Least squares on the rig: thumb tip centre on the index/middle tips' midpoint.
PINCH_CLOSED_DEG = ((4.9, -15.1, 37.2, 26.9, 25.8), (56.1, 58.2, 29.5))
#: open pre-shape (deg), same layout: the thumb spread out of the palm, the fingers nearly straight
PINCH_OPEN_DEG = ((4.9, -15.1, -15.0, 0.0, 0.0), (10.0, 10.0, 5.0))
#: the fingers that oppose the thumb
PINCH_FINGERS = ("index", "middle")
#: the fingers curled into the palm as the pinch closes (flexion (MCP, PIP, DIP), deg): left
#: straight, their tips would pull the judge's thumb opposition, which aims at all four finger
#: tips' centroid, away from the pinch; curled like the pinching pair, they add contacts off the
#: thumb's line that turn a long object in the grip
TUCKED_FINGERS = ("ring", "pinky")
TUCKED_DEG = (80.0, 90.0, 60.0)
#: closure candidates per digit group
PINCH_SCAN_STEPS = 81
#: the pinch's tip centres sit this far below the object's top on tall objects (m)
PINCH_DEPTH = 0.03
#: the lowest hand point above the support (m): the finger pads reach down a flat object's sides
PINCH_TABLE_CLEARANCE = 0.0005
#: widest local cross-section a pinch spans (m); wider open containers are pinched at the rim
PINCH_MAX_WIDTH = 0.10
#: half-length along the long axis of the slice that gives the local cross-section (m)
SLICE_HALF_LENGTH = 0.015
#: step of the heights tried when the preferred one crosses no solid (m)
HEIGHT_STEP = 0.002
#: radial sampling step of the wall search of a rim pinch (m)
RIM_STEP = 0.001
#: variations of the reference placement that :func:`place_pinch` compares (m, deg)
PLACEMENT_HEIGHTS_M = (-0.004, 0.0, 0.004)
PLACEMENT_YAWS_DEG = (-10.0, 0.0, 10.0)
PLACEMENT_TILTS_DEG = (-20.0, 0.0, 20.0)
#: a digit this close to the hulls counts as touching (m)
PINCH_CONTACT_TOL_M = 0.001
#: a container: the top over its centre is at most this share of its height (the cavity)
CONTAINER_CENTRE_SHARE = 0.5


def pinch_pose(s_thumb, s_fingers, s_middle=None) -> np.ndarray:
    """Euler angles (B, 15, 3) of the pinch synergy at closures s_thumb (B,), s_fingers (B,) of
    the index (and of the middle finger unless ``s_middle`` (B,) is given) (0 = open pre-shape,
    1 = closed pinch); scalars give (15, 3)."""
    if s_middle is None:
        s_middle = s_fingers
    scalar = np.ndim(s_thumb) == 0 and np.ndim(s_fingers) == 0 and np.ndim(s_middle) == 0
    st, sf, sm = np.broadcast_arrays(np.atleast_1d(np.asarray(s_thumb, np.float64)),
                                     np.atleast_1d(np.asarray(s_fingers, np.float64)),
                                     np.atleast_1d(np.asarray(s_middle, np.float64)))
    t_open, f_open = (np.deg2rad(np.array(x)) for x in PINCH_OPEN_DEG)
    t_closed, f_closed = (np.deg2rad(np.array(x)) for x in PINCH_CLOSED_DEG)
    thumb = t_open[None] + st[:, None] * (t_closed - t_open)[None]
    flex = {"index": f_open[None] + sf[:, None] * (f_closed - f_open)[None],
            "middle": f_open[None] + sm[:, None] * (f_closed - f_open)[None]}
    e = np.zeros((len(st), NUM_JOINTS - 1, 3))
    cmc, mcp, ip = FINGER_JOINTS["thumb"]
    e[:, cmc - 1] = thumb[:, :3]
    e[:, mcp - 1, 2] = thumb[:, 3]
    e[:, ip - 1, 2] = thumb[:, 4]
    for f in PINCH_FINGERS:
        for k, jid in enumerate(FINGER_JOINTS[f]):
            e[:, jid - 1, 2] = flex[f][:, k]
    tuck = np.deg2rad(np.array(TUCKED_DEG))
    for f in TUCKED_FINGERS:
        for k, jid in enumerate(FINGER_JOINTS[f]):
            e[:, jid - 1, 2] = np.maximum(sf, sm) * tuck[k]
    return e[0] if scalar else e


def _capsule_index(rig, finger: str) -> int:
    """Index of the distal capsule of ``finger``."""
    distal = FINGER_JOINTS[finger][-1]
    return int(max(i for i, c in enumerate(rig.capsules) if c.joint == distal))


def _tips(rig, euler: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hand-frame thumb tip (B, 3) and index/middle tips' midpoint (B, 3) of euler (B, 15, 3)."""
    caps = posed_capsules(rig, euler)
    thumb = caps[:, _capsule_index(rig, "thumb"), -1]
    mid = np.mean([caps[:, _capsule_index(rig, f), -1] for f in PINCH_FINGERS], axis=0)
    return thumb, mid


def pinch_gap(rig, s: np.ndarray) -> np.ndarray:
    """(B,) distance between the thumb tip's and the finger tips' capsule surfaces at the common
    closure s (B,) (negative once they overlap)."""
    thumb, mid = _tips(rig, pinch_pose(s, s))
    radii = _radii(rig)
    r = radii[_capsule_index(rig, "thumb")] + np.mean([radii[_capsule_index(rig, f)] for f in PINCH_FINGERS])
    return np.linalg.norm(mid - thumb, axis=1) - r


@dataclass(frozen=True)
class PinchSite:
    """Where to pinch: ``centre`` (3,) world point between the thumb and the finger pads,
    ``axis`` (3,) horizontal unit from the thumb to the fingers, ``width`` (m) of the object
    across it there, ``kind`` "across" (the thin axis through the centre of mass) or "rim"."""

    centre: np.ndarray
    axis: np.ndarray
    width: float
    kind: str


def _horizontal(v) -> np.ndarray:
    v = np.array([v[0], v[1], 0.0], dtype=np.float64)
    return v / max(np.linalg.norm(v), 1e-12)


def _intervals(inside: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True in ``inside`` (n,)."""
    runs, start = [], None
    for i, v in enumerate(inside):
        if v and start is None:
            start = i
        if not v and start is not None:
            runs.append((start, i - 1))
            start = None
    if start is not None:
        runs.append((start, len(inside) - 1))
    return runs


def pinch_site(rig, world_vertices: np.ndarray, planes, com: np.ndarray, support_top: float,
               hand_side_axis: np.ndarray, *, name: str = "object") -> PinchSite:
    """The :class:`PinchSite` of an object (hull vertices ``world_vertices`` (N, 3), halfspaces
    ``planes``, world centre of mass ``com`` (3,)).

    ``hand_side_axis`` (3,): horizontal unit pointing from the hand's side towards the object
    (the thin axis from :func:`~photohoi_bench.hand.grasping.approach_axis`); the pinch axis runs
    along it, thumb first. The pinch height: the middle of the object's slice through the centre
    of mass, at most PINCH_DEPTH below its top, the tips clear of the support. The width: the
    extent of the hulls along the pinch line at that height (the solid run nearest the centre of
    mass). A slice wider than PINCH_MAX_WIDTH is pinched across the wall on the hand's side if
    the object is an open container (its top over the footprint's centre is low), and raises
    :class:`SchemaError` otherwise.
    """
    v = np.asarray(world_vertices, dtype=np.float64)
    w = _horizontal(hand_side_axis)
    l = np.cross([0.0, 0.0, 1.0], w)
    com = np.asarray(com, dtype=np.float64)
    radius = float(max(_radii(rig)[_capsule_index(rig, f)] for f in ("thumb", *PINCH_FINGERS)))
    lowest = support_top + PINCH_TABLE_CLEARANCE + radius  # tip centre height on a flat object
    near = np.abs((v - com) @ l) <= SLICE_HALF_LENGTH
    sl = v[near] if near.sum() >= 4 else v
    lo_z, hi_z = float(sl[:, 2].min()), float(sl[:, 2].max())
    z_pref = max(lowest, 0.5 * (lo_z + hi_z), hi_z - PINCH_DEPTH)
    reach = float(np.ptp(v @ w)) + 0.02
    ts = np.arange(-reach, reach, RIM_STEP)
    mid_i = len(ts) // 2
    # the preferred height first, then the others of the slice, nearest first (a raised handle)
    heights = np.arange(lowest, hi_z, HEIGHT_STEP)
    for z in [z_pref, *sorted(heights, key=lambda h: abs(h - z_pref))]:
        pts = com[None] + ts[:, None] * w[None]
        pts[:, 2] = z
        runs = _intervals(hull_sdf(pts, planes) < 0)
        if not runs:
            continue
        i0, i1 = min(runs, key=lambda r: 0 if r[0] <= mid_i <= r[1] else min(abs(r[0] - mid_i), abs(r[1] - mid_i)))
        width = float(ts[i1] - ts[i0] + RIM_STEP)
        if width <= PINCH_MAX_WIDTH:
            return PinchSite(0.5 * (pts[i0] + pts[i1]), w, width, "across")
        break
    # an open container: its top over the centre of its footprint is low (the cavity)
    mid = 0.5 * (v.min(0) + v.max(0))
    top = float(v[:, 2].max())
    height = top - support_top
    column = np.linalg.norm((v - mid)[:, :2], axis=1) <= SLICE_HALF_LENGTH
    centre_top = float(v[column, 2].max()) if column.any() else support_top
    if centre_top - support_top > CONTAINER_CENTRE_SHARE * height:
        raise SchemaError(f"{name}: too wide across its centre of mass and not an open container; "
                          f"the scripted pinch spans at most {PINCH_MAX_WIDTH * 100:.0f} cm")
    # the wall on the hand's side: along -w from the footprint's centre, at the pinch height
    z = max(lowest, top - PINCH_DEPTH)
    ts = np.arange(0.0, 0.5 * float(np.ptp(v @ w)) + 0.02, RIM_STEP)
    pts = mid[None] - ts[:, None] * w[None]
    pts[:, 2] = z
    runs = _intervals(hull_sdf(pts, planes) < 0)
    if not runs:
        raise SchemaError(f"{name}: no wall found {z - support_top:.3f} m above the support")
    inner, outer = runs[-1]
    # the thumb inside, the fingers outside: the pinch axis points out of the container
    return PinchSite(0.5 * (pts[inner] + pts[outer]), -w, float((outer - inner + 1) * RIM_STEP), "rim")


def closure_for_gap(rig, gap: float) -> float:
    """The common closure s at which the thumb's and the fingers' tip surfaces are ``gap`` apart
    (1 if they never close that far: a negative gap beyond the tips' overlap at s = 1)."""
    ss = np.linspace(0.0, 1.0, PINCH_SCAN_STEPS)
    gaps = pinch_gap(rig, ss)
    above = np.flatnonzero(gaps >= gap)
    if not len(above):
        return 0.0
    k = int(above[-1])
    if k == len(ss) - 1:
        return 1.0
    # linear interpolation between the scan's neighbours
    g0, g1 = gaps[k], gaps[k + 1]
    return float(ss[k] + (ss[k + 1] - ss[k]) * (g0 - gap) / max(g0 - g1, 1e-12))


def _wrist_at(rig, site: PinchSite, s_thumb: float, s_fingers: float) -> tuple[np.ndarray, np.ndarray]:
    """Wrist (R (3, 3), t (3,)) that puts the tips' line of closure (s_thumb, s_fingers) along
    ``site.axis`` with its midpoint on ``site.centre``, the palm above the tips."""
    thumb, mid = _tips(rig, pinch_pose(np.array([s_thumb]), np.array([s_fingers])))
    thumb, mid = thumb[0], mid[0]
    line = (mid - thumb) / np.linalg.norm(mid - thumb)
    centre_h = 0.5 * (thumb + mid)
    palm_h = np.mean([c.start * 0.5 + c.end * 0.5 for c in rig.capsules if c.joint == 0], axis=0)
    up = palm_h - centre_h
    up -= (up @ line) * line
    up /= np.linalg.norm(up)
    hand = np.stack([line, up, np.cross(line, up)], axis=1)
    w = _horizontal(site.axis)
    z = np.array([0.0, 0.0, 1.0])
    world = np.stack([w, z, np.cross(w, z)], axis=1)
    wrist_r = world @ hand.T
    return wrist_r, np.asarray(site.centre, dtype=np.float64) - wrist_r @ centre_h


def _above_support(rig, wrist_r, wrist_t, closure: tuple[float, float], support_top: float) -> np.ndarray:
    """``wrist_t`` raised so that no capsule of the sweep from the open pre-shape to ``closure``
    is below PINCH_TABLE_CLEARANCE over the support."""
    u = np.array([0.0, 1.0])
    caps = posed_capsules(rig, pinch_pose(*(u * c for c in closure))) @ wrist_r.T + wrist_t
    low = float((caps[..., 2] - _radii(rig)[None, :, None]).min())
    floor = support_top + PINCH_TABLE_CLEARANCE
    return wrist_t + np.array([0.0, 0.0, max(floor - low, 0.0)])


def place_pinch(rig, site: PinchSite, support_top: float, planes=None, *, name: str = "object"
                ) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Wrist rotation (3, 3), position (3,) and contact closure (s_thumb, s_fingers) of the pinch
    at ``site``.

    The reference placement: at the common closure s whose tip surfaces are ``site.width`` apart,
    the line between the tips runs along ``site.axis`` through ``site.centre``, the palm above the
    tips. With the hulls' ``planes``, the wrist is then chosen among PLACEMENT_CANDIDATES variations
    of it (tip line lowered or raised, turned about the vertical, the hand tilted about the line)
    by how well the digits, closed onto the hulls (:func:`close_pinch`), oppose: both touching,
    the object's normals at the two contacts opposite and horizontal (:func:`pinch_quality`). The
    hand is raised where the open pre-shape or the contact pose would come within
    PINCH_TABLE_CLEARANCE of the support."""
    if pinch_gap(rig, np.zeros(1))[0] < site.width:
        raise SchemaError(f"{name}: {site.width * 100:.1f} cm across; the scripted pinch opens "
                          f"{pinch_gap(rig, np.zeros(1))[0] * 100:.1f} cm")
    s = closure_for_gap(rig, site.width)
    wrist_r, wrist_t = _wrist_at(rig, site, s, s)
    if planes is None:
        return wrist_r, _above_support(rig, wrist_r, wrist_t, (s, s, s), support_top), (s, s, s)
    centre = np.asarray(site.centre, dtype=np.float64)
    w = _horizontal(site.axis)
    best = None
    for dz in PLACEMENT_HEIGHTS_M:
        for yaw in np.deg2rad(PLACEMENT_YAWS_DEG):
            for tilt in np.deg2rad(PLACEMENT_TILTS_DEG):
                turn = _axis_angle([0.0, 0.0, 1.0], yaw) @ _axis_angle(w, tilt)
                r = turn @ wrist_r
                t = turn @ (wrist_t - centre) + centre + np.array([0.0, 0.0, dz])
                t = _above_support(rig, r, t, (s, s, s), support_top)
                closure = close_pinch(rig, r, t, planes)
                t2 = _above_support(rig, r, t, closure, support_top)
                if not np.allclose(t2, t):
                    t = t2
                    closure = close_pinch(rig, r, t, planes)
                q = pinch_quality(rig, r, t, planes, closure, w)
                if best is None or q > best[0]:
                    best = (q, r, t, closure)
    return best[1], best[2], best[3]


def _axis_angle(axis, angle: float) -> np.ndarray:
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def _contact(rig, euler, wrist_r, wrist_t, planes, joints) -> tuple[float, np.ndarray, np.ndarray]:
    """(distance, outward normal (3,), point (3,)) of the group's capsule point nearest the hulls."""
    mask = _capsule_mask(rig, joints)
    pts = (posed_capsules(rig, euler[None])[0][mask] @ wrist_r.T + wrist_t)
    rad = np.repeat(_radii(rig)[mask], pts.shape[1])
    pts = pts.reshape(-1, 3)
    d = hull_sdf(pts, planes) - rad
    k = int(np.argmin(d))
    p = pts[k]
    # the face of the nearest hull that is the most violated: its normal
    best, normal = -np.inf, np.zeros(3)
    for n, off in planes:
        h = n @ p - off
        i = int(np.argmax(h))
        if h[i] > best and (h.max() <= d[k] + rad[k] + 1e-9):
            best, normal = h[i], n[i]
    return float(d[k]), normal, p


def pinch_quality(rig, wrist_r, wrist_t, planes, closure: tuple[float, float, float], axis=None) -> float:
    """Higher is better: how well the closed pinch (s_thumb, s_index, s_middle) opposes.
    -(the digits' contact gaps beyond PINCH_CONTACT_TOL_M, in cm) + the opposition of the
    object's normals at the thumb's and at each finger's contact (-n_thumb . n_finger) - their
    vertical components - the deepest penetration of any capsule (cm) - the thumb's contact's
    offset from the line through the fingers' contacts along the horizontal ``axis`` (3,) (cm:
    a squeeze off that line turns the object); a digit that closed fully (nothing touched) costs 10."""
    e = pinch_pose(*closure)
    thumb, *fingers = (_contact(rig, e, wrist_r, wrist_t, planes, j) for j in _digit_joints())
    miss = sum(max(abs(c[0]) - PINCH_CONTACT_TOL_M, 0.0) * 100 for c in (thumb, *fingers))
    missed = 10.0 * sum(c >= 1.0 for c in closure)
    oppose = sum(-float(thumb[1] @ c[1]) - abs(float(c[1][2])) for c in fingers) - abs(float(thumb[1][2]))
    depth = max(0.0, -float(_group_distance(rig, e[None], wrist_r, wrist_t, planes, tuple(range(1, NUM_JOINTS)))[0]))
    off = 0.0
    if axis is not None:
        w = _horizontal(axis)
        across = np.cross([0.0, 0.0, 1.0], w)
        off = abs(float((thumb[2] - np.mean([c[2] for c in fingers], axis=0)) @ across)) * 100
    return float(-miss - missed + oppose - depth * 100 - off)


def _digit_joints() -> tuple[tuple[int, ...], ...]:
    """Joints of the pinch's closure groups: thumb, then each opposing finger."""
    return (FINGER_JOINTS["thumb"], *(FINGER_JOINTS[f] for f in PINCH_FINGERS))


def _capsule_mask(rig, joints) -> np.ndarray:
    """(C,) bool: the rig's capsules on ``joints``."""
    return np.isin(np.array([c.joint for c in rig.capsules]), joints)


def _group_distance(rig, euler, wrist_r, wrist_t, planes, joints) -> np.ndarray:
    mask = _capsule_mask(rig, joints)
    pts = posed_capsules(rig, euler)[:, mask] @ wrist_r.T + wrist_t
    b, c, n, _ = pts.shape
    return (hull_sdf(pts.reshape(-1, 3), planes).reshape(b, c, n).min(2) - _radii(rig)[mask][None]).min(1)


def close_pinch(rig, wrist_r: np.ndarray, wrist_t: np.ndarray, planes, margin: float = 0.0,
                s_from: float = 0.0, deepest: bool = False) -> tuple[float, float, float]:
    """(s_thumb, s_index, s_middle): each digit closes along the synergy from ``s_from`` until its
    capsules come within ``margin`` of the object (a negative margin: that deep inside it), the
    others held at ``s_from``; 1 where nothing is in the way. With ``deepest``, each digit goes to
    the closure where it is deepest inside the object (the digits pushed through it)."""
    ss = np.linspace(s_from, 1.0, PINCH_SCAN_STEPS)
    out = []
    for g, joints in enumerate(_digit_joints()):
        args = [ss if k == g else np.full_like(ss, s_from) for k in range(3)]
        d = _group_distance(rig, pinch_pose(*args), wrist_r, wrist_t, planes, joints)
        if deepest:
            out.append(float(ss[int(np.argmin(d))]))
            continue
        hit = np.flatnonzero(d <= margin)
        out.append(float(ss[max(hit[0] - 1, 0)]) if len(hit) else 1.0)
    return out[0], out[1], out[2]
