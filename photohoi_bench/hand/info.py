"""A JSON-ready summary of a rig (for ``photohoi-bench hand info --json``)."""

from __future__ import annotations

import numpy as np

from photohoi_bench.hand.anatomy import AXIS_NAMES
from photohoi_bench.hand.constants import FINGER_JOINTS, JOINT_NAMES, KEYPOINT_NAMES, NUM_JOINTS, TIP_NAMES
from photohoi_bench.hand.export import hinge_list


def closed_surface_figures(vertices: np.ndarray, faces: np.ndarray) -> tuple[bool, bool, float]:
    """(watertight, is_volume, volume m^3) of a triangle surface, with trimesh's meanings: every
    edge shared by exactly two faces; also consistently wound with a positive enclosed volume.
    Plain numpy, so that ``hand info`` does not import trimesh (~1 s)."""
    faces = np.asarray(faces, dtype=np.int64)
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, counts = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    watertight = bool(len(faces)) and bool(np.all(counts == 2))
    consistent = watertight and len(np.unique(directed, axis=0)) == len(directed)
    v = np.asarray(vertices, dtype=np.float64)
    v = v - v.mean(axis=0)  # about the centroid: less cancellation (divergence theorem)
    volume = float(np.einsum("ij,ij->i", v[faces[:, 0]], np.cross(v[faces[:, 1]], v[faces[:, 2]])).sum() / 6.0)
    return watertight, bool(consistent and np.isfinite(volume) and volume > 0), volume


def rig_info(rig) -> dict:
    """Vertex/face counts, watertightness, DoF, joint names, limits (degrees) and sizes (m).

    hand_length_m: wrist joint to the middle fingertip at rest; hand_breadth_m: width of the
    surface across the palm 15 mm proximal of the mean MCP line (thumb excluded); thumb_pinky_span_m: thumb tip
    to little fingertip in the flat rest pose (not the maximal spread span).
    """
    watertight, is_volume, volume = closed_surface_figures(rig.vertices, rig.faces)
    middle_tip = rig.tips[TIP_NAMES.index("middle_tip")]
    # palm breadth: z-extent of non-thumb vertices in a thin slab 15 mm proximal of the MCP line
    x_mcp = rig.joints[[1, 4, 7, 10], 0].mean() - 0.015 * rig.scale * rig.mirror_sign
    not_thumb = ~np.isin(np.argmax(rig.weights, 1), FINGER_JOINTS["thumb"])
    near = (np.abs(rig.vertices[:, 0] - x_mcp) < 0.004 * rig.scale) & not_thumb
    breadth = float(np.ptp(rig.vertices[near, 2])) if np.any(near) else float("nan")
    limits = {}
    for j in range(1, NUM_JOINTS):
        limits[JOINT_NAMES[j]] = {a: [float(np.rad2deg(v)) for v in rig.limits[j, k]] for k, a in enumerate(AXIS_NAMES)}
    hinges = hinge_list(rig)
    return {
        "side": rig.side,
        "scale": rig.scale,
        "n_vertices": int(len(rig.vertices)),
        "n_faces": int(len(rig.faces)),
        "watertight": watertight,
        "is_volume": is_volume,
        "volume_m3": volume,
        "dof_finger": len(hinges),
        "dof_total": len(hinges) + 6,
        "dof_axis_angle": 3 * NUM_JOINTS + 3,
        "joint_names": list(JOINT_NAMES),
        "keypoint_names": list(KEYPOINT_NAMES),
        "euler_sequence": rig.euler_sequence,
        "limits_deg": limits,
        "hand_length_m": float(np.linalg.norm(middle_tip - rig.joints[0])),
        "hand_breadth_m": breadth,
        "thumb_pinky_span_m": float(np.linalg.norm(rig.tips[0] - rig.tips[TIP_NAMES.index("pinky_tip")])),
        "n_capsules": len(rig.capsules),
        "contact_anchors": {k: v.tolist() for k, v in rig.anchors.items()},
    }
