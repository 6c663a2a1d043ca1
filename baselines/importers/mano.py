"""MANO -> rig conversions shared by the importers (pure functions on arrays).

Facts used (``../shared/reference/peers.md``, "MANO conventions"; ``hand/mano_frame.py``): 16 joints
in the order wrist, index, middle, pinky, ring, thumb (the rig uses the same order,
``hand/constants.py``); the pose is 3 global + 15 x 3 axis-angle, each joint's rotation relative
to its parent in the template-aligned axes; ``flat_hand_mean=True`` means pose 0 is the flat
template hand (``flat_hand_mean=False`` poses need MANO's ``hands_mean`` added, which only the
licensed file has); PCA poses need the licensed ``hands_components``. The MANO world wrist is
``J0 + transl`` (the global rotation turns about the wrist joint J0 of the shaped template).

Frames. MANO's template frame is NOT the rig's: MANO's fingers point along -x with the thumb on
+z, the rig's along +x with the thumb on -z (both palms face -y), so ``x_rig = C x_mano`` with
C = diag(-1, 1, -1) (:data:`DEFAULT_MANO_TO_RIG`; measured on the 376 DexYCB grasps of
../shared/data/human-grasps, see docs/hand.md). When the user's MANO file is given, C is measured
from its template instead (:func:`mano_to_rig_rotation`: Kabsch of the wrist and the four finger
MCP joints onto the rig's), snapped to the nearest axis-aligned rotation when within
:data:`SNAP_DEG`. The rest bones differ too (MANO's fingers are not straight along the rig's fan
directions), so each joint rotation is also turned by the rest alignment Q_j of
``hand.mano_frame``: ``R_rig_j = Q_p^T (C R_j C^T) Q_j``, global ``R_0 C^T``; the rig shaped as
MANO's hand (:func:`mano_shape`, ``hand.mano_frame.mano_rest_shape``) then has MANO's world bones
exactly. The MANO rest skeleton comes from the user's file when given (J_regressor joints and the
fingertip vertices), else the mean hand measured on the DexYCB labels (``MANO_REST_POINTS``).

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
from photohoi_bench.hand.mano_frame import MANO_TO_RIG, mano_rest_shape, mano_to_rig_rotations, rig_to_mano_rotations
from photohoi_bench.hand.rig import rig_for
from photohoi_bench.hand.shape import clamp_shape

logger = logging.getLogger(__name__)

DEFAULT_MANO_TO_RIG = MANO_TO_RIG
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


def mano_rest_points(model, betas: np.ndarray | None = None) -> np.ndarray:
    """(21, 3) a loaded ManoModel's rest skeleton: 16 joints (MANO order) then the five fingertip
    vertices (thumb, index, middle, ring, pinky), MANO frame."""
    v = model.v_template
    if betas is not None:
        b = np.asarray(betas, np.float64).reshape(-1)
        v = v + model.shapedirs[..., : b.shape[0]] @ b
    return np.vstack([model.j_regressor @ v, v[list(model.tip_vertex_ids)]])


def mano_pose_to_rig(global_orient: np.ndarray, hand_pose: np.ndarray, c: np.ndarray = DEFAULT_MANO_TO_RIG,
                     points: np.ndarray | None = None, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """MANO (T, 3) global + (T, 45) full axis-angle (flat-hand mean) -> rig (T, 3), (T, 45).

    x_rig = c x_mano; joint rotations conjugated by c and turned by the rest alignment of the
    MANO rest skeleton ``points`` ((21, 3), default the DexYCB-measured mean hand); the global
    one becomes R_0 c^T (module docstring)."""
    go = np.asarray(global_orient, np.float64).reshape(-1, 3)
    hp = np.asarray(hand_pose, np.float64).reshape(-1, (NUM_JOINTS - 1) * 3)
    if hp.shape[0] != go.shape[0]:
        raise SchemaError(f"hand pose has {hp.shape[0]} frames, global orientation {go.shape[0]}")
    return mano_to_rig_rotations(go, hp, points, np.asarray(c, np.float64), side)


def rig_pose_to_mano(global_orient: np.ndarray, hand_pose: np.ndarray, c: np.ndarray = DEFAULT_MANO_TO_RIG,
                     points: np.ndarray | None = None, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`mano_pose_to_rig` (x_rig = c x_mano; used to write test data and to export)."""
    return rig_to_mano_rotations(global_orient, hand_pose, points, np.asarray(c, np.float64), side)


def mano_shape(c: np.ndarray = DEFAULT_MANO_TO_RIG, points: np.ndarray | None = None, side: str = "right") -> np.ndarray:
    """(NUM_SHAPE,) the rig shape of the MANO hand (``hand.mano_frame.mano_rest_shape``), clamped
    into the shape bounds (a MANO hand shaped far from the mean is only approximated)."""
    return clamp_shape(mano_rest_shape(points, np.asarray(c, np.float64), side))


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


def rig_keypoints(side: str, global_orient, hand_pose, transl, shape=None) -> np.ndarray:
    """(T, 21, 3) rig keypoints of the given rig params (world) for a hand of ``shape``."""
    return forward(rig_for(side, 1.0, shape), make_params(hand_pose, global_orient, transl)).keypoints


def pick_model(mano_model, side: str):
    """``mano_model`` is a path (used for the imported side), a {side: path} dict, or None."""
    if isinstance(mano_model, dict):
        return mano_model.get(side)
    return mano_model


def mano_hand_to_rig(fmt: str, side: str, global_orient, hand_pose_full, wrist, model, *, betas=None, fit: str = "angles",
                     return_shape: bool = False):
    """A MANO hand (T frames; full 45 axis-angle, flat-hand mean already resolved; world wrist
    positions) -> rig (go (T,3), hp (T,45), wrist (T,3)), fit errors (mm), figures, notes
    [, shape (NUM_SHAPE,) when ``return_shape``: the rig shape that reproduces MANO's skeleton].

    fit="angles": joint rotations transferred (frame change and rest alignment, module
    docstring); with the MANO file the shaped rig's keypoints are compared with MANO's
    (``mano_keypoint_*``). fit="keypoints" (needs the MANO file): the rig's pose and shape are
    fitted to MANO's 21 keypoints (``hand.fit.fit_keypoints``, one shape for the sequence)."""
    from photohoi_bench.hand import mano_forward

    notes, figures, err = [], {}, {}
    points = None
    if model is None:
        c = DEFAULT_MANO_TO_RIG
        notes.append("MANO-to-rig frame: diag(-1, 1, -1) (MANO's template axes: fingers -x, thumb +z; no MANO file "
                     "given); rest skeleton: MANO's mean hand as measured on the DexYCB labels")
        if fit == "keypoints":
            raise mano_required(fmt, "fit=keypoints")
    else:
        c, resid = mano_to_rig_rotation(model, side)
        points = mano_rest_points(model, betas)
        figures["mano_frame_angle_deg"] = float(rotation_angle_deg(c))
        figures["mano_frame_snap_residual_deg"] = resid
        notes.append(f"MANO-to-rig frame measured from {model.path or 'the MANO file'}: {rotation_angle_deg(c):.1f} deg "
                     f"(snap residual {resid:.1f} deg)")
    go, hp = mano_pose_to_rig(global_orient, hand_pose_full, c, points, side)
    shape = mano_shape(c, points, side)
    wrist = np.asarray(wrist, np.float64).reshape(-1, 3)
    if model is not None:
        j0 = mano_rest_joints(model, betas)[0]
        out = mano_forward(model, np.asarray(hand_pose_full, np.float64).reshape(-1, 45), np.asarray(global_orient).reshape(-1, 3),
                           None if betas is None else np.broadcast_to(np.asarray(betas).reshape(1, -1), (len(wrist), np.size(betas))),
                           wrist - j0)
        kp_mano = out.keypoints
        if fit == "keypoints":
            from baselines.importers.fit import fit_rig_to_keypoints

            go, hp, wrist, err, shape = fit_rig_to_keypoints(side, kp_mano, fit_shape=True, prior_mean=shape,
                                                             return_shape=True)
            notes.append("rig pose and shape fitted to MANO's 21 keypoints (fit=keypoints)")
        else:
            d = np.linalg.norm(rig_keypoints(side, go, hp, wrist, shape) - kp_mano, axis=-1) * 1e3
            err = {"mano_keypoint_mean": float(d.mean()), "mano_keypoint_max": float(d.max())}
    if return_shape:
        return go, hp, wrist, err, figures, notes, shape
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
