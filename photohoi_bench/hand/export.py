"""Export of the rig to MJCF (MuJoCo) and URDF (PyBullet).

Articulation: a body per segment (wrist = palm, then 15 phalanges incl. the thumb metacarpal),
placed at the rest joint with identity orientation, so body frames are the flat-hand axes.
Each MANO joint gets up to three hinges about its anatomical axes in the documented Euler order
(intrinsic twist -> spread -> bend, ``rig.euler_sequence`` = "XYZ" of the frame columns);
hinges whose limit range is zero are not exported (the anatomical subset): finger MCP
spread+bend, PIP/DIP bend, thumb CMC twist+spread+bend, thumb MCP spread+bend, thumb IP bend,
22 hinges in all. Hinge angles are the Euler angles of ``params.hand_pose_to_euler`` (qpos).

Collision: one capsule per phalanx and three palm capsules (as ``rig.capsules``); MuJoCo skips
parent/child body pairs by itself, which are exactly ``rig.ignore_pairs``.
Visual: per-bone pieces of the skinned surface (faces whose vertices are mostly driven by that
bone), in the bone frame; in MJCF as in-memory STL assets, in URDF as OBJ files if a directory
is given (else capsules).

Actuation (position servos on every hinge). Gains are estimates of a human hand, not a fit:
maximal isometric fingertip forces of adults are about 40-70 N (e.g. Mathiowetz et al. 1985,
tip/key pinch norms 5-8 kgf) at lever arms of 3-9 cm, i.e. peak flexion torques of order
1-4 N m at the MCP and less distally; we cap at MCP 1.5, PIP 0.8, DIP 0.4, spread 0.5,
thumb CMC 2.0, thumb MCP 1.0, thumb IP 0.6 N m and set kp so that the cap is reached at
0.5 rad error (kv = 0.1 kp s). Joint damping 0.02 N m s/rad; armature 1e-4 kg m^2 is added for
numerical stability at a 2 ms step (segment inertias are 1e-7..1e-5 kg m^2). Density 1100 kg/m^3
(hand segments, Dempster 1955).
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from photohoi_bench.hand.constants import JOINT_NAMES, NUM_JOINTS, PARENTS
from photohoi_bench.hand.anatomy import AXIS_NAMES

DENSITY = 1100.0
JOINT_DAMPING = 0.02
ARMATURE = 1e-4
KV_OVER_KP = 0.1
SATURATION_ERROR = 0.5  # rad at which a servo reaches its force cap
_MAX_TORQUE = {"mcp": 1.5, "pip": 0.8, "dip": 0.4, "spread": 0.5, "cmc": 2.0, "thumb_mcp": 1.0, "ip": 0.6}
_LOCKED = 1e-9


def _torque_cap(jid: int, axis: int) -> float:
    if jid in (13, 14, 15):
        return (_MAX_TORQUE["cmc"], _MAX_TORQUE["thumb_mcp"], _MAX_TORQUE["ip"])[jid - 13]
    if axis == 1:
        return _MAX_TORQUE["spread"]
    return (_MAX_TORQUE["mcp"], _MAX_TORQUE["pip"], _MAX_TORQUE["dip"])[(jid - 1) % 3]


def hinge_list(rig) -> list[tuple[int, int, np.ndarray, tuple[float, float]]]:
    """Exported hinges in order: (joint id, axis index 0/1/2, axis (3,) in the hand frame,
    (lo, hi) rad). Axes with a zero-width limit are left out."""
    out = []
    for jid in range(1, NUM_JOINTS):
        for a in range(3):
            lo, hi = rig.limits[jid, a]
            if hi - lo > _LOCKED:
                out.append((jid, a, np.array(rig.frames[jid][:, a]), (float(lo), float(hi))))
    return out


def hinge_names(rig, prefix: str | None = None) -> list[str]:
    """Names of the exported hinges, e.g. ``hand_right_index1_bend``."""
    prefix = f"hand_{rig.side}_" if prefix is None else prefix
    return [f"{prefix}{JOINT_NAMES[j]}_{AXIS_NAMES[a]}" for j, a, _, _ in hinge_list(rig)]


def euler_to_qpos(rig, euler: np.ndarray) -> np.ndarray:
    """(B, 15, 3) (twist, spread, bend) -> (B, n_hinges) qpos in ``hinge_list`` order."""
    euler = np.asarray(euler)
    return np.stack([euler[:, j - 1, a] for j, a, _, _ in hinge_list(rig)], -1)


def bone_mesh_pieces(rig) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """joint id -> (vertices (n, 3) in the bone frame, faces (m, 3)): the faces whose summed
    vertex weight is largest for that joint."""
    face_w = rig.weights[rig.faces].sum(1)  # (F, 16)
    owner = np.argmax(face_w, 1)
    pieces = {}
    for jid in range(NUM_JOINTS):
        f = rig.faces[owner == jid]
        if len(f) == 0:
            continue
        used, inverse = np.unique(f, return_inverse=True)
        pieces[jid] = (rig.vertices[used] - rig.joints[jid], inverse.reshape(-1, 3))
    return pieces


def _stl_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """Binary STL of a triangle soup (facet normals from the winding)."""
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    rec = np.zeros(len(faces), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rec["n"], rec["v"] = n, tri
    buf = io.BytesIO()
    buf.write(b"photohoi-bench hand".ljust(80, b" "))
    buf.write(np.uint32(len(faces)).tobytes())
    buf.write(rec.tobytes())
    return buf.getvalue()


def _obj_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def _vec(v) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


@dataclass(frozen=True)
class MjcfParts:
    """Pieces of MJCF to embed the hand in a larger model.

    default (``<default>`` children), asset (``<asset>`` children), body (the wrist ``<body>``
    subtree, to put under ``<worldbody>`` or under a mocap-welded / free-jointed parent),
    actuator (``<actuator>`` children), contact (``<contact>`` children: an ``<exclude>`` per
    parent/child body pair, needed because MuJoCo's own parent filter is off for bodies welded
    to the world, e.g. a fixed or mocap-welded wrist), assets (file name -> bytes, for
    ``mujoco.MjModel.from_xml_string(xml, assets)``), hinge_names, wrist_body (its name).
    """

    default: str
    asset: str
    body: str
    actuator: str
    contact: str
    assets: dict[str, bytes]
    hinge_names: list[str]
    wrist_body: str


def mjcf_parts(rig, prefix: str | None = None, wrist_pos=(0.0, 0.0, 0.0), wrist_quat=(1.0, 0.0, 0.0, 0.0),
               free_joint: bool = False, visual_meshes: bool = True) -> MjcfParts:
    """Build the MJCF pieces of the hand. prefix defaults to ``hand_<side>_``; wrist_pos (3,)
    and wrist_quat (wxyz) place the wrist body in its parent; free_joint adds a
    ``<freejoint/>`` to the wrist body."""
    prefix = f"hand_{rig.side}_" if prefix is None else prefix
    cls = f"{prefix}class"
    default = (
        f'<default class="{cls}">'
        f'<joint type="hinge" damping="{JOINT_DAMPING}" armature="{ARMATURE}" limited="true"/>'
        f'<geom type="capsule" density="{DENSITY}" condim="4" friction="1.0 0.02 0.001" rgba="0.85 0.7 0.6 0.3"/>'
        f'<position/>'
        f"</default>"
    )
    assets: dict[str, bytes] = {}
    asset_xml = []
    pieces = bone_mesh_pieces(rig) if visual_meshes else {}
    for jid, (v, f) in pieces.items():
        fname = f"{prefix}{JOINT_NAMES[jid]}.stl"
        assets[fname] = _stl_bytes(v, f)
        asset_xml.append(f'<mesh name="{prefix}{JOINT_NAMES[jid]}_mesh" file="{fname}" inertia="shell"/>')

    hinges = hinge_list(rig)
    names = hinge_names(rig, prefix)
    by_joint: dict[int, list[int]] = {}
    for k, (j, _, _, _) in enumerate(hinges):
        by_joint.setdefault(j, []).append(k)
    children = {j: [c for c in range(NUM_JOINTS) if PARENTS[c] == j] for j in range(NUM_JOINTS)}

    def body_xml(jid: int, depth: int) -> str:
        ind = "  " * depth
        name = f"{prefix}{JOINT_NAMES[jid]}"
        if jid == 0:
            head = f'{ind}<body name="{name}" pos="{_vec(wrist_pos)}" quat="{_vec(wrist_quat)}" childclass="{cls}">'
        else:
            head = f'{ind}<body name="{name}" pos="{_vec(rig.joints[jid] - rig.joints[PARENTS[jid]])}">'
        lines = [head]
        if jid == 0 and free_joint:
            lines.append(f'{ind}  <freejoint name="{prefix}root"/>')
        for k in by_joint.get(jid, []):
            _, a, axis, (lo, hi) = hinges[k]
            lines.append(f'{ind}  <joint name="{names[k]}" axis="{_vec(axis)}" range="{lo:.6g} {hi:.6g}"/>')
        for c_id, cap in enumerate(rig.capsules):
            if cap.joint == jid:
                p0, p1 = cap.start - rig.joints[jid], cap.end - rig.joints[jid]
                lines.append(f'{ind}  <geom name="{prefix}{cap.name}_col" fromto="{_vec(p0)} {_vec(p1)}" size="{cap.radius:.6g}"/>')
        if jid in pieces:
            lines.append(
                f'{ind}  <geom name="{name}_vis" type="mesh" mesh="{name}_mesh" contype="0" conaffinity="0" '
                f'group="1" mass="0" density="0" rgba="0.85 0.7 0.6 1"/>'
            )
        for c in children[jid]:
            lines.append(body_xml(c, depth + 1))
        lines.append(f"{ind}</body>")
        return "\n".join(lines)

    actuators = []
    for k, (j, a, _, (lo, hi)) in enumerate(hinges):
        cap = _torque_cap(j, a)
        kp = cap / SATURATION_ERROR
        actuators.append(
            f'<position name="{names[k]}_servo" joint="{names[k]}" class="{cls}" kp="{kp:.6g}" kv="{KV_OVER_KP * kp:.6g}" '
            f'ctrlrange="{lo:.6g} {hi:.6g}" forcerange="{-cap:.6g} {cap:.6g}"/>'
        )
    excludes = sorted({(rig.capsules[i].joint, rig.capsules[k].joint) for i, k in rig.ignore_pairs
                       if rig.capsules[i].joint != rig.capsules[k].joint})
    contact = "\n".join(f'<exclude body1="{prefix}{JOINT_NAMES[a]}" body2="{prefix}{JOINT_NAMES[b]}"/>' for a, b in excludes)
    return MjcfParts(default, "\n".join(asset_xml), body_xml(0, 2), "\n".join(actuators), contact, assets, names,
                     f"{prefix}{JOINT_NAMES[0]}")


def to_mjcf(rig, prefix: str | None = None, gravity: bool = True, **kwargs) -> tuple[str, dict[str, bytes]]:
    """Standalone MJCF model: the hand with its wrist fixed in the world at the origin
    (pass ``free_joint=True`` for a free-floating hand). Returns (xml text, assets)."""
    parts = mjcf_parts(rig, prefix, **kwargs)
    g = "0 0 -9.81" if gravity else "0 0 0"
    xml = f"""<mujoco model={quoteattr(f"photohoi_hand_{rig.side}")}>
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" gravity="{g}"/>
  <default>
    {parts.default}
  </default>
  <asset>
    {parts.asset}
  </asset>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1"/>
{parts.body}
  </worldbody>
  <contact>
    {parts.contact}
  </contact>
  <actuator>
    {parts.actuator}
  </actuator>
</mujoco>
"""
    return xml, parts.assets


def _inertia_capsule(radius: float, length: float) -> tuple[float, np.ndarray]:
    """Mass and diagonal inertia (about the centre, z = axis) of a solid capsule."""
    r, h = radius, length
    m_cyl = DENSITY * np.pi * r * r * h
    m_hem = DENSITY * 2.0 / 3.0 * np.pi * r**3  # one hemisphere
    ia = m_cyl * r * r / 2 + 2 * m_hem * 2 * r * r / 5
    it = m_cyl * (r * r / 4 + h * h / 12) + 2 * m_hem * (2 * r * r / 5 + h * h / 4 + 3 * h * r / 8)
    return m_cyl + 2 * m_hem, np.array([it, it, ia])


def _capsule_origin(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Midpoint, URDF rpy (fixed-axis roll-pitch-yaw) aligning +z with p0->p1, and length."""
    d = p1 - p0
    length = float(np.linalg.norm(d))
    z = d / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    from photohoi_bench.geometry import rotations as rot  # torch: not for `hand info`, which imports this module

    rpy = rot.matrix_to_euler(np.stack([x, y, z], -1), "xyz")  # R = Rz(yaw) Ry(pitch) Rx(roll)
    return 0.5 * (p0 + p1), rpy, length


def to_urdf(rig, mesh_dir: str | os.PathLike | None = None, prefix: str | None = None) -> str:
    """URDF text of the hand; the wrist link is the base. Each exported hinge is a revolute joint;
    a MANO joint with several hinges gets massless-like intermediate links. With ``mesh_dir``,
    per-bone OBJ pieces are written there and referenced (absolute paths) as visuals; otherwise
    the visuals are the collision capsules. URDF has no capsule in the spec; PyBullet reads
    ``<capsule radius length>``."""
    prefix = f"hand_{rig.side}_" if prefix is None else prefix
    pieces = bone_mesh_pieces(rig) if mesh_dir is not None else {}
    mesh_files = {}
    if mesh_dir is not None:
        os.makedirs(mesh_dir, exist_ok=True)
        for jid, (v, f) in pieces.items():
            path = os.path.abspath(os.path.join(mesh_dir, f"{prefix}{JOINT_NAMES[jid]}.obj"))
            with open(path, "w") as fh:
                fh.write(_obj_text(v, f))
            mesh_files[jid] = path

    hinges = hinge_list(rig)
    names = hinge_names(rig, prefix)
    out = ['<?xml version="1.0"?>', f'<robot name="photohoi_hand_{rig.side}">']

    def link(name: str, jid: int | None) -> None:
        caps = [c for c in rig.capsules if jid is not None and c.joint == jid]
        out.append(f'  <link name="{name}">')
        if not caps:
            out.append('    <inertial><mass value="1e-4"/><inertia ixx="1e-9" iyy="1e-9" izz="1e-9" ixy="0" ixz="0" iyz="0"/></inertial>')
        else:
            # inertia of the capsules lumped at the mass-weighted centre (diagonal approximation)
            masses, centres, diag = [], [], np.zeros(3)
            for c in caps:
                m, inertia = _inertia_capsule(c.radius, float(np.linalg.norm(c.end - c.start)))
                masses.append(m)
                centres.append(0.5 * (c.start + c.end) - rig.joints[jid])
                diag += inertia
            com = np.average(np.array(centres), axis=0, weights=masses)
            ixx, iyy, izz = diag
            out.append(f'    <inertial><origin xyz="{_vec(com)}"/><mass value="{sum(masses):.6g}"/>'
                       f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>')
            for c in caps:
                mid, rpy, length = _capsule_origin(c.start - rig.joints[jid], c.end - rig.joints[jid])
                geom = f'<capsule radius="{c.radius:.6g}" length="{length:.6g}"/>'
                origin = f'<origin xyz="{_vec(mid)}" rpy="{_vec(rpy)}"/>'
                out.append(f"    <collision>{origin}<geometry>{geom}</geometry></collision>")
                if jid not in mesh_files:
                    out.append(f"    <visual>{origin}<geometry>{geom}</geometry></visual>")
            if jid in mesh_files:
                out.append(f'    <visual><geometry><mesh filename="{mesh_files[jid]}"/></geometry></visual>')
        out.append("  </link>")

    link(f"{prefix}{JOINT_NAMES[0]}", 0)
    for jid in range(1, NUM_JOINTS):
        ks = [k for k, h in enumerate(hinges) if h[0] == jid]
        parent = f"{prefix}{JOINT_NAMES[PARENTS[jid]]}"
        offset = rig.joints[jid] - rig.joints[PARENTS[jid]]
        for n, k in enumerate(ks):
            last = n == len(ks) - 1
            child = f"{prefix}{JOINT_NAMES[jid]}" if last else f"{names[k]}_link"
            _, _, axis, (lo, hi) = hinges[k]
            xyz = offset if n == 0 else np.zeros(3)
            cap = _torque_cap(jid, hinges[k][1])
            out.append(f'  <joint name="{names[k]}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                       f'<origin xyz="{_vec(xyz)}"/><axis xyz="{_vec(axis)}"/>'
                       f'<limit lower="{lo:.6g}" upper="{hi:.6g}" effort="{cap:.6g}" velocity="10"/>'
                       f'<dynamics damping="{JOINT_DAMPING}"/></joint>')
            link(child, jid if last else None)
            parent = child
    out.append("</robot>")
    return "\n".join(out) + "\n"
