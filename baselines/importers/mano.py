"""MANO -> rig conversions shared by the importers (pure functions on arrays).

Facts used (``../shared/reference/peers.md``, "MANO conventions"): 16 joints in the order
wrist, index, middle, pinky, ring, thumb (the rig uses the same order, ``hand/constants.py``);
the pose is 3 global + 15 x 3 axis-angle, each joint's rotation relative to its parent in the
rest-aligned axes (all rest rotations are the identity, as in the rig, ``hand/params.py``);
``flat_hand_mean=True`` means pose 0 is a flat hand; PCA poses need the licensed
``hands_components``. The MANO world wrist is ``J0 + transl`` (the global rotation turns about
the wrist joint J0 of the shaped template; ``hand/mano_loader.py``).

Frames. The rig's hand frame is documented as MANO's flat-hand frame (``hand/anatomy.py``:
fingers +x, palm -y, thumb -z), so by default the canonical-frame change is the identity
(:data:`DEFAULT_MANO_TO_RIG`). When the user's MANO file is given, the change is measured from
its template instead (:func:`mano_to_rig_rotation`: Kabsch of the wrist and the four finger MCP
joints onto the rig's), snapped to the nearest axis-aligned rotation when within
:data:`SNAP_DEG`. With ``x_rig = C x_mano`` a joint rotation becomes ``C R C^T`` and the global
orientation ``R_0 C^T`` (the world image of the hand is unchanged).

Keypoints of a MANO mesh: the fingertip vertex ids (744, 320, 443, 554, 671 for thumb, index,
middle, ring, pinky) are smplx's public ``vertex_ids["mano"]`` (already
``hand.mano_loader.MANO_TIP_VERTEX_IDS``); joints need the model's ``J_regressor``.
"""

from __future__ import annotations

import itertools
import logging

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import default_rig, forward, make_params
from photohoi_bench.hand.constants import KEYPOINT_FROM_JOINTS_AND_TIPS, NUM_JOINTS
from photohoi_bench.hand.ik import kabsch

logger = logging.getLogger(__name__)

DEFAULT_MANO_TO_RIG = np.eye(3)
#: a measured frame change within this angle of an axis-aligned rotation is snapped to it (deg)
SNAP_DEG = 20.0
_PALM_JOINTS = [0, 1, 4, 7, 10]  # wrist and the four finger MCPs (MANO order)


def mano_required(fmt: str, what: str) -> SchemaError:
    """The error for a format that cannot be decoded without the licensed MANO data."""
    return SchemaError(
        f"{fmt}: {what} needs the licensed MANO model data (hands_components / J_regressor), which this project "
        "does not ship; download MANO from https://mano.is.tue.mpg.de and pass your own file with "
        "--mano-model MANO_RIGHT.pkl (MANO_LEFT.pkl for a left hand)"
    )


def _axis_aligned_rotations() -> np.ndarray:
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            m = np.zeros((3, 3))
            m[range(3), perm] = signs
            if np.linalg.det(m) > 0:
                out.append(m)
    return np.array(out)


_AXIS_ALIGNED = _axis_aligned_rotations()


def rotation_angle_deg(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (...,) rotation angle in degrees."""
    c = (np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def mano_rest_joints(model, betas: np.ndarray | None = None) -> np.ndarray:
    """(16, 3) rest joints J = J_regressor (T + S betas) of a loaded ManoModel."""
    v = model.v_template
    if betas is not None:
        b = np.asarray(betas, np.float64).reshape(-1)
        v = v + model.shapedirs[..., : b.shape[0]] @ b
    return model.j_regressor @ v


def mano_to_rig_rotation(model, side: str) -> tuple[np.ndarray, float]:
    """C (3, 3) with x_rig = C x_mano, measured from the model's template, and the snap residual (deg).

    Kabsch of the MANO rest wrist + 4 MCP joints (centred on the wrist) onto the rig's; snapped to
    the nearest of the 24 axis-aligned rotations within SNAP_DEG (returned residual: the angle
    between the measured and the returned rotation)."""
    j = mano_rest_joints(model)
    src = (j[_PALM_JOINTS] - j[0])[None]
    rig = default_rig(side)
    dst = (np.asarray(rig.joints)[_PALM_JOINTS] - rig.joints[0])[None]
    # scale-free: only the direction pattern matters
    r, _, _ = kabsch(src / np.linalg.norm(src), dst / np.linalg.norm(dst))
    c = r[0]
    ang = rotation_angle_deg(np.swapaxes(_AXIS_ALIGNED, -1, -2) @ c)
    k = int(np.argmin(ang))
    if ang[k] <= SNAP_DEG:
        return _AXIS_ALIGNED[k].copy(), float(ang[k])
    return c, 0.0


def mano_pose_to_rig(global_orient: np.ndarray, hand_pose: np.ndarray, c: np.ndarray = DEFAULT_MANO_TO_RIG) -> tuple[np.ndarray, np.ndarray]:
    """MANO (T, 3) global + (T, 45) full axis-angle (flat-hand mean) -> rig (T, 3), (T, 45).

    Joint rotations are conjugated by C (x_rig = C x_mano); the global one becomes R_0 C^T."""
    go = np.asarray(global_orient, np.float64).reshape(-1, 3)
    hp = np.asarray(hand_pose, np.float64).reshape(-1, NUM_JOINTS - 1, 3)
    if hp.shape[0] != go.shape[0]:
        raise SchemaError(f"hand pose has {hp.shape[0]} frames, global orientation {go.shape[0]}")
    r = rot.axis_angle_to_matrix(hp)
    r_rig = c @ r @ c.T
    g_rig = rot.axis_angle_to_matrix(go) @ c.T
    return rot.matrix_to_axis_angle(g_rig), rot.matrix_to_axis_angle(r_rig).reshape(-1, 45)


def rig_pose_to_mano(global_orient: np.ndarray, hand_pose: np.ndarray, c: np.ndarray = DEFAULT_MANO_TO_RIG) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`mano_pose_to_rig` (used to write test data and to export)."""
    return mano_pose_to_rig(global_orient, hand_pose, c.T)


def pca_to_full_pose(coeffs: np.ndarray, model, *, fmt: str, flat_hand_mean: bool = True) -> np.ndarray:
    """(T, n) PCA coefficients -> (T, 45) axis-angle with MANO's ``hands_components`` (flat-hand mean:
    nothing added; else the model's ``hands_mean``)."""
    coeffs = np.asarray(coeffs, np.float64)
    n = coeffs.shape[-1]
    if model is None:
        raise mano_required(fmt, f"a {n}-component PCA hand pose")
    if model.hands_components is None:
        raise SchemaError(f"{fmt}: {model.path}: the MANO file has no hands_components, needed for {n} PCA coefficients")
    if n > model.hands_components.shape[0]:
        raise SchemaError(f"{fmt}: {n} PCA coefficients but the MANO file has {model.hands_components.shape[0]} components")
    full = coeffs @ model.hands_components[:n]
    return full if flat_hand_mean else full + model.hands_mean


def mano_keypoints_from_vertices(model, vertices: np.ndarray) -> np.ndarray:
    """(T, 778, 3) posed MANO vertices -> (T, 21, 3) keypoints (KEYPOINT_NAMES order).

    Joints: the model's J_regressor applied to the posed vertices (a linear regressor; exact for
    the joints' rest neighbourhoods moving rigidly, as hand-pose benchmarks use it); tips: the
    public fingertip vertex ids."""
    v = np.asarray(vertices, np.float64)
    if v.shape[1] != model.v_template.shape[0]:
        raise SchemaError(f"hand mesh has {v.shape[1]} vertices, the MANO file {model.v_template.shape[0]}")
    joints = np.einsum("jv,tvk->tjk", model.j_regressor, v)
    tips = v[:, model.tip_vertex_ids]
    return np.concatenate([joints, tips], 1)[:, list(KEYPOINT_FROM_JOINTS_AND_TIPS)]


def rig_keypoints(side: str, global_orient, hand_pose, transl) -> np.ndarray:
    """(T, 21, 3) rig keypoints of the given rig params (world)."""
    return forward(default_rig(side), make_params(hand_pose, global_orient, transl)).keypoints


def pick_model(mano_model, side: str):
    """``mano_model`` is a path (used for the imported side), a {side: path} dict, or None."""
    if isinstance(mano_model, dict):
        return mano_model.get(side)
    return mano_model


def mano_hand_to_rig(fmt: str, side: str, global_orient, hand_pose_full, wrist, model, *, betas=None, fit: str = "angles"):
    """A MANO hand (T frames; full 45 axis-angle, flat-hand mean already resolved; world wrist
    positions) -> rig (go (T,3), hp (T,45), wrist (T,3)), fit errors (mm), figures, notes.

    fit="angles": joint rotations transferred (exact in angle); with the MANO file the rig's
    keypoints are compared with MANO's (``mano_keypoint_*``: rig-vs-MANO skeleton difference).
    fit="keypoints" (needs the MANO file): the rig is fitted by IK to MANO's 21 keypoints."""
    from photohoi_bench.hand import mano_forward

    notes, figures, err = [], {}, {}
    if model is None:
        c = DEFAULT_MANO_TO_RIG
        notes.append("MANO-to-rig frame: identity (the rig's documented MANO flat-hand frame; no MANO file given)")
        if fit == "keypoints":
            raise mano_required(fmt, "fit=keypoints")
    else:
        c, resid = mano_to_rig_rotation(model, side)
        figures["mano_frame_angle_deg"] = float(rotation_angle_deg(c))
        figures["mano_frame_snap_residual_deg"] = resid
        notes.append(f"MANO-to-rig frame measured from {model.path or 'the MANO file'}: {rotation_angle_deg(c):.1f} deg "
                     f"(snap residual {resid:.1f} deg)")
    go, hp = mano_pose_to_rig(global_orient, hand_pose_full, c)
    wrist = np.asarray(wrist, np.float64).reshape(-1, 3)
    if model is not None:
        j0 = mano_rest_joints(model, betas)[0]
        out = mano_forward(model, np.asarray(hand_pose_full, np.float64).reshape(-1, 45), np.asarray(global_orient).reshape(-1, 3),
                           None if betas is None else np.broadcast_to(np.asarray(betas).reshape(1, -1), (len(wrist), np.size(betas))),
                           wrist - j0)
        kp_mano = out.keypoints
        if fit == "keypoints":
            from baselines.importers.fit import fit_rig_to_keypoints

            go, hp, wrist, err = fit_rig_to_keypoints(side, kp_mano)
            notes.append("rig fitted by IK to MANO's 21 keypoints (fit=keypoints)")
        else:
            d = np.linalg.norm(rig_keypoints(side, go, hp, wrist) - kp_mano, axis=-1) * 1e3
            err = {"mano_keypoint_mean": float(d.mean()), "mano_keypoint_max": float(d.max())}
    return go, hp, wrist, err, figures, notes


def rot6d_text2hoi_to_matrix(x: np.ndarray) -> np.ndarray:
    """Text2HOI's 6D (``lib/utils/rot.py``: ``R[:, :, :2].reshape(6)``, the first two columns
    interleaved row by row) -> (..., 3, 3)."""
    x = np.asarray(x, np.float64)
    m = x.reshape(*x.shape[:-1], 3, 2)
    return rot.rot6d_to_matrix(np.concatenate([m[..., 0], m[..., 1]], -1))


def rot6d_rows_to_matrix(x: np.ndarray) -> np.ndarray:
    """pytorch3d's 6D (the first two ROWS; ``rotation_6d_to_matrix``) -> (..., 3, 3)."""
    return np.swapaxes(rot.rot6d_to_matrix(np.asarray(x, np.float64)), -1, -2)


def matrix_to_rot6d_text2hoi(r: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rot6d_text2hoi_to_matrix` (for writing test data)."""
    r = np.asarray(r, np.float64)
    return r[..., :, :2].reshape(*r.shape[:-2], 6)


def matrix_to_rot6d_rows(r: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rot6d_rows_to_matrix`."""
    r = np.asarray(r, np.float64)
    return r[..., :2, :].reshape(*r.shape[:-2], 6)
