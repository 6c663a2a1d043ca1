"""Bone geometry, thickness, joint frames and joint limits of the procedural right hand.

Hand frame (right hand, as MANO's flat hand): origin at the wrist joint centre, fingers along
+x, palm facing -y (dorsum +y), thumb on the -z side, little finger on +z. The rest pose is the
flat hand: every joint lies in the plane y = 0 and every finger is straight.

Sizes (scale = 1 is a sex-pooled mean adult hand). Sources, approximate published means:
- hand length (wrist crease to middle fingertip) about 194 mm in men and 180 mm in women, hand
  breadth at the metacarpals about 89 mm / 78 mm (US Army anthropometric surveys ANSUR 1988,
  Gordon et al. 1989, and ANSUR II 2012; Greiner 1991 "Hand anthropometry of U.S. Army
  personnel", tech. rep. NATICK/TR-92/011). We use about 187 mm and 84 mm.
- phalanx lengths in the proportions of Buryanov & Kotiuk 2010 ("Proportions of hand segments",
  Int. J. Morphol. 28(3):755-758): proximal : middle : distal about 1 : 0.6 : 0.45 for the long
  fingers (distal segment here includes the fingertip pad), pinky the shortest, ring slightly
  longer than index.
- thickness: finger widths at the PIP joint of 16-19 mm, palm thickness about 27 mm (the D-Grasp
  palm box, christsa/dgrasp, is 88 x 27 x 70 mm; capsules there are 6.5-10 mm in radius).
Values are rounded; this is a generic hand, not a fit to any one person.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.hand.constants import FINGER_JOINTS, NUM_JOINTS

# ---- skeleton ---------------------------------------------------------------------------

# Per finger: MCP (or thumb CMC) position in the plane y = 0 (x, z), fan angle in the palm
# plane (rad, positive towards +z / ulnar), joint-to-joint lengths (the last runs to the tip),
# and tube radii of the three segments.
_FINGERS = {
    #          (x_base, z_base), fan_deg, lengths (m),                radii (m)
    "index": ((0.0880, -0.0240), -6.0, (0.0400, 0.0235, 0.0215), (0.0088, 0.0080, 0.0072)),
    "middle": ((0.0915, -0.0040), -1.0, (0.0445, 0.0280, 0.0230), (0.0090, 0.0082, 0.0074)),
    "ring": ((0.0855, 0.0150), 5.0, (0.0420, 0.0270, 0.0225), (0.0085, 0.0078, 0.0070)),
    "pinky": ((0.0790, 0.0320), 11.0, (0.0330, 0.0190, 0.0200), (0.0075, 0.0068, 0.0062)),
    # thumb: CMC at the base of the thenar eminence, metacarpal / proximal / distal+pad
    "thumb": ((0.0200, -0.0180), -38.0, (0.0460, 0.0310, 0.0270), (0.0120, 0.0100, 0.0090)),
}

# Thumb pronation about its own axis (rad): flexion moves the thumb tip both palmar and across
# the palm (towards the little finger), instead of straight palmar like the fingers.
THUMB_PRONATION = np.deg2rad(45.0)

# Palm: convex hull of spheres of this radius (half the palm thickness, ~27 mm) whose centres
# are listed below (y = 0). Its distal edge lies a few mm beyond the MCP joints.
PALM_RADIUS = 0.0130
_PALM_CENTRES = (
    (0.0040, -0.0160),
    (0.0040, 0.0180),
    (0.0840, -0.0245),
    (0.0875, -0.0040),
    (0.0815, 0.0150),
    (0.0750, 0.0325),
)

# Self-collision palm capsules (in the wrist frame): (start xz, end xz, radius).
_PALM_CAPSULES = (
    ((0.012, -0.016), (0.078, -0.022), 0.0120),
    ((0.012, 0.000), (0.082, -0.004), 0.0120),
    ((0.012, 0.016), (0.072, 0.028), 0.0120),
)


def _direction(fan_deg: float) -> np.ndarray:
    a = np.deg2rad(fan_deg)
    return np.array([np.cos(a), 0.0, np.sin(a)])


def rest_skeleton() -> tuple[np.ndarray, np.ndarray]:
    """Right-hand rest joints and fingertips at scale 1.

    Returns ``joints (16, 3)`` in MANO order and ``tips (5, 3)`` in TIP_NAMES order
    (thumb, index, middle, ring, pinky), metres.
    """
    joints = np.zeros((NUM_JOINTS, 3))
    tips = {}
    for finger, (base, fan, lengths, _) in _FINGERS.items():
        d = _direction(fan)
        p = np.array([base[0], 0.0, base[1]])
        for jid, length in zip(FINGER_JOINTS[finger], lengths):
            joints[jid] = p
            p = p + length * d
        tips[finger] = p
    tip_arr = np.stack([tips[f] for f in ("thumb", "index", "middle", "ring", "pinky")])
    return joints, tip_arr


def segment_radii() -> np.ndarray:
    """(16,) tube radius of the segment each joint drives (joint 0: the palm half-thickness)."""
    radii = np.zeros(NUM_JOINTS)
    radii[0] = PALM_RADIUS
    for finger, (_, _, _, r) in _FINGERS.items():
        for jid, rad in zip(FINGER_JOINTS[finger], r):
            radii[jid] = rad
    return radii


def palm_centres() -> np.ndarray:
    """(P, 3) centres of the palm-hull spheres (radius PALM_RADIUS), right hand, scale 1."""
    return np.array([[x, 0.0, z] for x, z in _PALM_CENTRES])


def palm_capsules() -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Self-collision capsules of the palm: (start (3,), end (3,), radius), wrist frame."""
    return [(np.array([a[0], 0.0, a[1]]), np.array([b[0], 0.0, b[1]]), r) for a, b, r in _PALM_CAPSULES]


def anatomical_frames() -> np.ndarray:
    """(16, 3, 3) right-hand joint frames; columns are the twist, spread and bend axes.

    twist t = rest bone direction; spread axis s = the direction the segment's tip moves when
    the joint bends (palmar, -y, for the fingers; palmar and across the palm for the thumb);
    bend axis b = t x s. So positive bend = flexion, positive spread = tip moves along s x t
    (towards +z, the ulnar side, for the fingers), twist = rotation about the bone.
    Joint 0 (wrist / global orientation) gets the identity.
    """
    frames = np.tile(np.eye(3), (NUM_JOINTS, 1, 1))
    palmar = np.array([0.0, -1.0, 0.0])
    for finger, (_, fan, _, _) in _FINGERS.items():
        t = _direction(fan)
        s = palmar.copy()
        if finger == "thumb":
            ulnar = np.cross(palmar, t)  # in the palm plane, perpendicular to the thumb, towards +z
            s = np.cos(THUMB_PRONATION) * palmar + np.sin(THUMB_PRONATION) * ulnar
        b = np.cross(t, s)
        for jid in FINGER_JOINTS[finger]:
            frames[jid] = np.stack([t, s, b], axis=-1)
    return frames


# ---- joint limits -----------------------------------------------------------------------

# Euler decomposition of each joint's local rotation R (axis-angle of hand_pose, in the
# flat-hand axes): R = A @ euler_to_matrix((twist, spread, bend), EULER_SEQUENCE) @ A.T, with A
# the joint's anatomical frame (columns t, s, b). Intrinsic XYZ: twist about the rest bone,
# then spread, then bend about the bend axis as moved by twist and spread.
EULER_SEQUENCE = "XYZ"
AXIS_NAMES = ("twist", "spread", "bend")

# Degrees, (lo, hi) for (twist, spread, bend). Sources:
# - manotorch anatomy_loss.py (lixiny/manotorch): finger MCP spread +-5, bend 0..90; PIP/DIP bend
#   0..90; thumb CMC twist +-45, spread -15..45, bend 0..45; thumb MCP spread +-10, bend 0..90;
#   thumb IP bend 0..90.
# - mano_pybullet HandModel20 (ikalevatykh/mano_pybullet): MCP abduction index (-20,20), middle and
#   ring (-30,20), pinky (-40,20); MCP flexion (-10,90); PIP and DIP 0..100.
# - clinical active ROM, AAOS (Greene & Heckman 1994, "The Clinical Measurement of Joint
#   Motion"): MCP flexion 90 / hyperextension up to 45, PIP 100, DIP 90, thumb MCP 50, thumb IP 80.
# Choices: MCP spread takes mano_pybullet's widths with the wider side ulnar (+) for ring and
# pinky (index and middle kept symmetric, +-20); MCP bend -10..90 (mano_pybullet); PIP 0..100
# (mano_pybullet, AAOS); DIP 0..90 (manotorch, AAOS); thumb as manotorch, with CMC spread
# re-signed to our axis (-45..15: 45 deg away from the index, 15 towards it) and CMC bend
# widened to -15..45 for clinical CMC extension. Zero-width axes are locked (no hinge exported).
_FINGER_LIMITS_DEG = {
    "mcp": {"twist": (0.0, 0.0), "bend": (-10.0, 90.0)},
    "pip": {"twist": (0.0, 0.0), "spread": (0.0, 0.0), "bend": (0.0, 100.0)},
    "dip": {"twist": (0.0, 0.0), "spread": (0.0, 0.0), "bend": (0.0, 90.0)},
}
_MCP_SPREAD_DEG = {"index": (-20.0, 20.0), "middle": (-20.0, 20.0), "ring": (-20.0, 30.0), "pinky": (-20.0, 40.0)}
_THUMB_LIMITS_DEG = (
    {"twist": (-45.0, 45.0), "spread": (-45.0, 15.0), "bend": (-15.0, 45.0)},  # CMC
    {"twist": (0.0, 0.0), "spread": (-10.0, 10.0), "bend": (0.0, 90.0)},  # MCP
    {"twist": (0.0, 0.0), "spread": (0.0, 0.0), "bend": (0.0, 90.0)},  # IP
)


def joint_limits_deg() -> np.ndarray:
    """(16, 3, 2) (lo, hi) in degrees for (twist, spread, bend); row 0 (global) is unbounded."""
    lim = np.zeros((NUM_JOINTS, 3, 2))
    lim[0] = [[-180.0, 180.0]] * 3
    for finger, jids in FINGER_JOINTS.items():
        if finger == "thumb":
            per_joint = _THUMB_LIMITS_DEG
        else:
            per_joint = tuple(dict(_FINGER_LIMITS_DEG[k]) for k in ("mcp", "pip", "dip"))
            per_joint[0]["spread"] = _MCP_SPREAD_DEG[finger]
        for jid, spec in zip(jids, per_joint):
            for a, name in enumerate(AXIS_NAMES):
                lim[jid, a] = spec[name]
    return lim
