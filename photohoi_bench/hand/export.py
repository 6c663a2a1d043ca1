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
STANDALONE_TIMESTEP = 0.002  # s, the standalone model of to_mjcf
STANDARD_GRAVITY = 9.81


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


def qpos_to_euler(rig, qpos: np.ndarray) -> np.ndarray:
    """(B, n_hinges) qpos in ``hinge_list`` order -> (B, 15, 3) (twist, spread, bend), 0 on the
    axes that are not exported (the inverse of :func:`euler_to_qpos`)."""
    qpos = np.asarray(qpos, np.float64)
    euler = np.zeros((qpos.shape[0], NUM_JOINTS - 1, 3))
    for h, (j, a, _, _) in enumerate(hinge_list(rig)):
        euler[:, j - 1, a] = qpos[:, h]
    return euler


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


#: name of the rig's MJCF model, i.e. the namescope of its elements once attached ("hand/...")
RIG_MODEL_NAME = "hand"
VISUAL_GROUP = 1  # MuJoCo geom group of the skin pieces (collision capsules are group 0)
SKIN_RGBA = (0.85, 0.7, 0.6, 1.0)
CAPSULE_RGBA = (0.85, 0.7, 0.6, 0.3)
DEFAULT_FRICTION = (1.0, 0.02, 0.001)  # sliding, torsional (m), rolling (m); a scene overrides it


def rig_body_name(jid: int, model_name: str = RIG_MODEL_NAME) -> str:
    """Full name of the body of joint ``jid`` once the rig model is attached: the wrist is the
    attachment frame itself (``"hand/"``), a finger segment ``"hand/index1"``."""
    return f"{model_name}/" if jid == 0 else f"{model_name}/{JOINT_NAMES[jid]}"


def rig_model(rig, name: str = RIG_MODEL_NAME, visual_meshes: bool = True, friction=DEFAULT_FRICTION):
    """The rig as an attachable ``dm_control.mjcf`` model (attach it with :func:`attach_rig`).

    Its worldbody IS the wrist segment (the palm capsules and skin piece sit on it; MuJoCo
    allows free joints on top-level bodies only, so the wrist must be the attachment frame, which
    takes the free joint or the world weld); the 15 phalanges are nested bodies with their
    hinges (``hinge_list`` order, names ``<joint>_<axis>``), the collision capsules
    (``<capsule>_col``), the skin pieces as STL mesh assets (``<joint>_vis``, group 1, no
    contact), a position servo per hinge (``<hinge>_servo``, kp / kv / torque cap of the module
    docstring) and a contact exclude per parent/child capsule pair below the wrist (those of
    the wrist are added by :func:`attach_rig`, which knows the frame).
    """
    from dm_control import mjcf

    root = mjcf.RootElement(model=name)
    root.compiler.angle = "radian"
    root.compiler.autolimits = True
    root.default.joint.set_attributes(type="hinge", damping=JOINT_DAMPING, armature=ARMATURE, limited=True)
    root.default.geom.set_attributes(type="capsule", density=DENSITY, condim=4, friction=list(friction),
                                     rgba=list(CAPSULE_RGBA))
    pieces = bone_mesh_pieces(rig) if visual_meshes else {}
    hinges = hinge_list(rig)
    names = hinge_names(rig, prefix="")
    bodies = {0: root.worldbody}
    joints = {}
    for jid in range(NUM_JOINTS):  # PARENTS[j] < j: parents first
        if jid > 0:
            bodies[jid] = bodies[PARENTS[jid]].add("body", name=JOINT_NAMES[jid],
                                                   pos=rig.joints[jid] - rig.joints[PARENTS[jid]])
        body = bodies[jid]
        for k, (j, _, axis, (lo, hi)) in enumerate(hinges):
            if j == jid:
                joints[k] = body.add("joint", name=names[k], axis=axis, range=[lo, hi])
        for cap in rig.capsules:
            if cap.joint == jid:
                body.add("geom", name=f"{cap.name}_col",
                         fromto=np.concatenate([cap.start - rig.joints[jid], cap.end - rig.joints[jid]]), size=[cap.radius])
        if jid in pieces:
            v, f = pieces[jid]
            mesh = root.asset.add("mesh", name=f"{JOINT_NAMES[jid]}_mesh", inertia="shell",
                                  file=mjcf.Asset(_stl_bytes(v, f), ".stl", prefix=f"{JOINT_NAMES[jid]}-"))
            body.add("geom", name=f"{JOINT_NAMES[jid]}_vis", type="mesh", mesh=mesh, contype=0, conaffinity=0,
                     group=VISUAL_GROUP, mass=0, density=0, rgba=list(SKIN_RGBA))
    for k, (j, a, _, (lo, hi)) in enumerate(hinges):
        cap = _torque_cap(j, a)
        kp = cap / SATURATION_ERROR
        root.actuator.add("position", name=f"{names[k]}_servo", joint=joints[k], kp=kp, kv=KV_OVER_KP * kp,
                          ctrlrange=[lo, hi], forcerange=[-cap, cap])
    for a, b in _excluded_body_pairs(rig):
        if a != 0 and b != 0:
            root.contact.add("exclude", body1=bodies[a], body2=bodies[b])
    return root


def _excluded_body_pairs(rig) -> list[tuple[int, int]]:
    """Joint-id pairs of bodies whose capsules never collide (``rig.ignore_pairs`` across bodies):
    needed besides MuJoCo's own parent filter, which is off for bodies welded to the world."""
    return sorted({(rig.capsules[i].joint, rig.capsules[k].joint) for i, k in rig.ignore_pairs
                   if rig.capsules[i].joint != rig.capsules[k].joint})


def attach_rig(parent, rig, model=None, wrist_pos=(0.0, 0.0, 0.0), wrist_quat=(1.0, 0.0, 0.0, 0.0),
               free_joint: bool = False, **kwargs):
    """Attach the rig (``model``, else ``rig_model(rig, **kwargs)``) to the ``dm_control.mjcf``
    model ``parent`` at the wrist pose (pos (3,), quat wxyz); with ``free_joint`` the wrist frame
    gets a free joint (``<name>/root``), else it is fixed in the world. Adds the wrist's contact
    excludes to ``parent``. Returns the attachment frame (= the wrist body)."""
    model = rig_model(rig, **kwargs) if model is None else model
    frame = parent.attach(model)
    frame.pos, frame.quat = np.asarray(wrist_pos, np.float64), np.asarray(wrist_quat, np.float64)
    if free_joint:
        frame.add("freejoint", name="root")
    for a, b in _excluded_body_pairs(rig):
        if 0 in (a, b):
            other = JOINT_NAMES[b if a == 0 else a]
            parent.contact.add("exclude", body1=frame, body2=model.find("body", other))
    return frame


def to_mjcf(rig, name: str | None = None, gravity: bool = True, **kwargs) -> tuple[str, dict[str, bytes]]:
    """Standalone MJCF model: the hand with its wrist fixed in the world at the origin
    (pass ``free_joint=True`` for a free-floating hand; ``wrist_pos`` / ``wrist_quat`` place it).
    The rig model is named ``name`` (default ``hand_<side>``), so its bodies are
    ``hand_right/index1`` etc. Returns (xml text, assets for ``MjModel.from_xml_string``)."""
    from dm_control import mjcf

    name = f"hand_{rig.side}" if name is None else name
    attach_kw = {k: kwargs.pop(k) for k in ("wrist_pos", "wrist_quat", "free_joint") if k in kwargs}
    root = mjcf.RootElement(model=f"photohoi_hand_{rig.side}")
    root.compiler.angle = "radian"
    root.compiler.autolimits = True
    root.option.timestep = STANDALONE_TIMESTEP
    root.option.integrator = "implicitfast"
    root.option.gravity = [0.0, 0.0, -STANDARD_GRAVITY if gravity else 0.0]
    root.worldbody.add("light", pos=[0, 0, 1], dir=[0, 0, -1])
    attach_rig(root, rig, rig_model(rig, name=name, **kwargs), **attach_kw)
    return root.to_xml_string(), root.get_assets()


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
