"""A synthetic model in the MANO pickle layout, built from the project's rig (no MANO data).

For tests and for trying the PCA formats without the licensed files: 778 vertices of which the
five public fingertip ids carry the rig's fingertips, 16 carry the rig's joints (the
``J_regressor`` is one-hot on them, so the regressed joints are exact) and the rest are rig
surface vertices with the rig's skinning weights; no pose correctives. ``rotation`` (3, 3) and
``origin`` (3,) put the template in another canonical frame (``x_model = rotation x_rig +
origin``), as a real MANO template is not at the rig's origin. ``hands_components`` is a random
orthonormal basis, ``hands_mean`` a small random pose. It is NOT MANO: only its layout is.
"""

from __future__ import annotations

import numpy as np

from photohoi_bench.hand import default_rig
from photohoi_bench.hand.constants import NUM_JOINTS, PARENTS, TIP_PARENT_JOINTS
from photohoi_bench.hand.mano_loader import MANO_TIP_VERTEX_IDS

NUM_VERTICES = 778
#: vertex ids that carry the 16 joints in the synthetic model (not MANO facts)
JOINT_VERTEX_IDS = tuple(range(700, 716))


def synthetic_mano_dict(side: str = "right", *, rotation=None, origin=None, seed: int = 0, shape_scale: float = 0.0) -> dict:
    """The synthetic model as the dict a MANO pickle holds (keys of ``hand.mano_loader``)."""
    rng = np.random.default_rng(seed)
    rig = default_rig(side)
    q = np.eye(3) if rotation is None else np.asarray(rotation, np.float64)
    o = np.zeros(3) if origin is None else np.asarray(origin, np.float64)
    v = np.zeros((NUM_VERTICES, 3))
    w = np.zeros((NUM_VERTICES, NUM_JOINTS))
    special = set(MANO_TIP_VERTEX_IDS) | set(JOINT_VERTEX_IDS)
    rest_ids = [i for i in range(NUM_VERTICES) if i not in special]
    pick = rng.choice(rig.num_vertices, size=len(rest_ids), replace=False)
    v[rest_ids] = rig.vertices[pick]
    w[rest_ids] = rig.weights[pick]
    for k, vid in enumerate(MANO_TIP_VERTEX_IDS):
        v[vid] = rig.tips[k]
        w[vid, TIP_PARENT_JOINTS[k]] = 1.0
    jreg = np.zeros((NUM_JOINTS, NUM_VERTICES))
    for j, vid in enumerate(JOINT_VERTEX_IDS):
        v[vid] = rig.joints[j]
        w[vid, j] = 1.0
        jreg[j, vid] = 1.0
    v = v @ q.T + o
    faces = np.stack([np.arange(NUM_VERTICES - 2), np.arange(1, NUM_VERTICES - 1), np.arange(2, NUM_VERTICES)], 1)
    return {
        "v_template": v,
        "f": faces.astype(np.int32),
        "weights": w,
        "J_regressor": jreg,
        "kintree_table": np.array([[4294967295] + list(PARENTS[1:]), list(range(NUM_JOINTS))], dtype=np.int64),
        "posedirs": np.zeros((NUM_VERTICES, 3, 9 * (NUM_JOINTS - 1))),
        "shapedirs": rng.normal(scale=shape_scale, size=(NUM_VERTICES, 3, 10)) if shape_scale else np.zeros((NUM_VERTICES, 3, 10)),
        "hands_components": np.linalg.qr(rng.normal(size=(45, 45)))[0],
        "hands_mean": rng.normal(scale=0.1, size=45),
    }


def write_synthetic_mano(path, side: str = "right", **kwargs):
    """Pickle :func:`synthetic_mano_dict` to ``path`` (MANO's file layout); returns the dict."""
    import pickle

    data = synthetic_mano_dict(side, **kwargs)
    with open(path, "wb") as fh:
        pickle.dump(data, fh, protocol=2)
    return data


def synthetic_interaction(scene, instance_id: str, side: str = "right", *, frames: int = 40, seed: int = 0):
    """A known hand-object interaction in the scene's world (rig params), for checking adapters.

    The open hand approaches the object along -x over the first quarter, its fingers bend to a
    moderate random pose within the rig's limits, it touches the object (a rig vertex 3 mm from
    its surface), then the object is lifted 8 cm with the hand riding rigidly, then holds.
    Returns dict(global_orient (T,3), hand_pose (T,45), wrist (T,3), object_rotations (T,3,3),
    object_positions (T,3), side)."""
    from photohoi_bench.geometry import rotations as rot
    from photohoi_bench.hand import sample_pose_within_limits

    from baselines.importers.common import hand_object_distance

    rng = np.random.default_rng(seed)
    rig = default_rig(side)
    obj = scene.object(instance_id)
    r_s, t_s = obj.pose.rotation_matrix, obj.pose.translation
    t = frames
    a, g, m = t // 4, t // 2, 3 * t // 4
    # palm (-y of the hand) faces -x of the world: the hand sits on the object's +x side
    r_h = rot.axis_angle_to_matrix(np.array([0.0, 0.0, np.pi / 2])) @ rot.axis_angle_to_matrix(np.array([0.0, 0.0, 0.0]))
    grasp = sample_pose_within_limits(rig, rng, 1, margin=0.15)[0] * 0.5
    from photohoi_bench.hand import euler_to_hand_pose, hand_pose_to_euler

    e = hand_pose_to_euler(rig, grasp[None])[0]
    s = np.clip((np.arange(t) - a) / max(g - a, 1), 0, 1)[:, None, None]
    hp = euler_to_hand_pose(rig, s * e[None])
    lift = np.clip((np.arange(t) - g) / max(m - g, 1), 0, 1)
    opos = t_s + np.outer(lift, [0.0, 0.0, 0.08])
    orot = np.repeat(r_s[None], t, 0)
    go = np.repeat(rot.matrix_to_axis_angle(r_h)[None], t, 0)
    base = t_s + np.array([0.15, 0.0, 0.06])
    d = hand_object_distance(scene, instance_id, side, go[g:g + 1], hp[g:g + 1], base[None], orot[:1], opos[:1])[0]
    contact = base - np.array([d - 0.003, 0.0, 0.0])
    app = np.clip(np.arange(t) / max(a, 1), 0, 1)[:, None]
    wrist = contact + (1 - app) * np.array([0.12, 0.0, 0.0]) + (opos - t_s)
    return {"global_orient": go, "hand_pose": hp, "wrist": wrist, "object_rotations": orot, "object_positions": opos,
            "side": side}
