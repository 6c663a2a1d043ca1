"""Fitting the rig where a peer gives only a MANO mesh or keypoints.

- Keypoints (21, KEYPOINT_NAMES order; from a MANO mesh with the user's MANO file, see
  :func:`baselines.importers.mano.mano_keypoints_from_vertices`): the batched pose + shape fit
  (``hand.fit.fit_keypoints``, palm Kabsch then Levenberg-Marquardt within the joint limits and
  the shape prior centred on MANO's mean hand). A sequence is one person: every frame is fitted
  with its own shape, the median shape is taken, and the frames are refitted with it fixed.
  Error: keypoint distances (mm).
- A MANO mesh without MANO files (:func:`fit_rig_to_mesh`): the only public correspondences are
  the five fingertip vertex ids (smplx ``vertex_ids["mano"]``: 744 thumb, 320 index, 443 middle,
  554 ring, 671 little); the rest is fitted ICP-style: L-BFGS on the rig's (global axis-angle,
  wrist, per-joint Euler angles) minimising the squared fingertip error plus the symmetric
  nearest-neighbour (chamfer) distance between the rig's vertices and the 778 mesh vertices,
  with the joint-limit penalty. Frame 0 starts from a Kabsch of the rest fingertips + vertex
  centroid onto the mesh's, later frames from the previous fit. Errors: fingertip distances and
  the mean distance of a mesh vertex to the nearest rig vertex (mm), which includes the shape
  difference between the rig and MANO (a few mm on real MANO meshes).
"""

from __future__ import annotations

import logging

import numpy as np
import torch

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import default_rig, forward, make_params
from photohoi_bench.hand.ik import kabsch
from photohoi_bench.hand.kinematics import forward_rotations_torch
from photohoi_bench.hand.mano_loader import MANO_TIP_VERTEX_IDS
from photohoi_bench.hand.params import _frames_torch, _limits_torch, clamp, euler_to_hand_pose_torch, hand_pose_to_euler

logger = logging.getLogger(__name__)

CHUNK = 16
#: frames per batched keypoint fit
FIT_BATCH = 256
#: vertex subsampling in the chamfer term (speed; the reported errors use all vertices)
TARGET_STRIDE = 3
RIG_STRIDE = 4


def fit_rig_to_keypoints(side: str, keypoints: np.ndarray, iterations: int | None = None, *, fit_shape: bool = False,
                         prior_mean="mano", return_shape: bool = False):
    """(T, 21, 3) -> (go (T,3), hp (T,45), wrist (T,3), errors dict mm[, shape (NUM_SHAPE,)]).

    fit_shape: also fit the hand's shape (one for the sequence; the caller must then carry it in
    the imported sequence, ``PeerMotion.shape``), with the prior centred on ``prior_mean`` (e.g.
    the user's MANO hand, ``baselines.importers.mano.mano_shape``); else the default hand's pose
    is fitted. iterations: Levenberg-Marquardt iterations (default ``hand.fit.LM_ITERATIONS``)."""
    from photohoi_bench.hand.fit import LM_ITERATIONS, fit_keypoints

    kp = np.asarray(keypoints, np.float64)
    if kp.ndim == 2:
        kp = kp[None]
    it = LM_ITERATIONS if iterations is None else int(iterations)
    # the size is fitted in the shape (the imported sequence keeps scale 1)
    fits = [fit_keypoints(kp[s:s + FIT_BATCH], side, fit_shape=fit_shape, fit_scale=False, prior_mean=prior_mean,
                          iterations=it) for s in range(0, len(kp), FIT_BATCH)]
    shape = np.median(np.concatenate([f.shape for f in fits]), 0)
    if fit_shape and len(kp) > 1:  # one hand for the sequence: refit every frame with the median shape
        fits = [fit_keypoints(kp[s:s + FIT_BATCH], side, fit_shape=False, fit_scale=False, shape=shape, init=f.params,
                              iterations=it)
                for s, f in zip(range(0, len(kp), FIT_BATCH), fits)]
    go = np.concatenate([f.params.global_orient for f in fits])
    hp = np.concatenate([f.params.hand_pose for f in fits])
    tr = np.concatenate([f.params.transl for f in fits])
    r = np.concatenate([f.errors for f in fits]) * 1e3
    err = {"keypoint_mean": float(r.mean()), "keypoint_max": float(r.max()), "wrist_mean": float(r[:, 0].mean())}
    if return_shape:
        return go, hp, tr, err, shape
    return go, hp, tr, err


def fit_rig_to_mesh(side: str, vertices: np.ndarray, iterations: int = 10, tip_ids=MANO_TIP_VERTEX_IDS):
    """(T, V, 3) MANO-topology hand vertices -> (go, hp, wrist, errors dict mm) (module docstring)."""
    v = np.asarray(vertices, np.float64)
    if v.ndim != 3 or v.shape[2] != 3 or v.shape[1] <= max(tip_ids):
        raise SchemaError(f"hand mesh: expected (T, 778, 3) MANO-topology vertices, got {v.shape}")
    rig = default_rig(side)
    dt = torch.float64
    frames = _frames_torch(rig, dt, "cpu")
    lim = _limits_torch(rig, dt, "cpu")
    rest = forward(rig, make_params(batch_size=1))
    rest_tips = rest.keypoints[0, [4, 8, 12, 16, 20]]  # thumb, index, middle, ring, pinky tips
    rest_c = rest.vertices[0].mean(0)
    go_all, hp_all, tr_all, tip_err, surf_err = [], [], [], [], []
    prev = None
    for s in range(0, len(v), CHUNK):
        tgt = v[s:s + CHUNK]
        b = len(tgt)
        tips = tgt[:, list(tip_ids)]
        if prev is None:
            src = np.broadcast_to(np.vstack([rest_tips, rest_c]), (b, 6, 3))
            dst = np.concatenate([tips, tgt.mean(1, keepdims=True)], 1)
            r0, t0, _ = kabsch(src, dst)
            go0, tr0, eu0 = rot.matrix_to_axis_angle(r0), t0, np.zeros((b, 15, 3))
        else:
            go0, tr0, eu0 = (np.repeat(x[-1:], b, 0) for x in prev)
        go = torch.tensor(go0, dtype=dt, requires_grad=True)
        tr = torch.tensor(tr0, dtype=dt, requires_grad=True)
        eu = torch.tensor(eu0, dtype=dt, requires_grad=True)
        tg = torch.as_tensor(tgt[:, ::TARGET_STRIDE], dtype=dt)
        tt = torch.as_tensor(tips, dtype=dt)
        one = torch.ones(b, dtype=dt)
        opt = torch.optim.LBFGS([go, tr, eu], lr=1.0, max_iter=20, history_size=20, line_search_fn="strong_wolfe")

        def objective():
            local = frames @ rot.euler_to_matrix_torch(eu, rig.euler_sequence) @ frames.transpose(-1, -2)
            rots = torch.cat([rot.axis_angle_to_matrix_torch(go)[:, None], local], 1)
            out = forward_rotations_torch(rig, rots, tr, one)
            kp_tips = out.keypoints[:, [4, 8, 12, 16, 20]]
            d = torch.cdist(tg, out.vertices[:, ::RIG_STRIDE])  # (b, V_target / s, V_rig / s)
            chamfer = (d.min(2).values ** 2).mean(1) + (d.min(1).values ** 2).mean(1)
            tip = ((kp_tips - tt) ** 2).sum(-1).mean(-1)
            over = torch.relu(lim[..., 0] - eu) + torch.relu(eu - lim[..., 1])
            return 1e6 * (tip + chamfer) + 1e4 * (over * over).sum((-1, -2))

        def closure():
            opt.zero_grad()
            loss = objective().sum()
            loss.backward()
            return loss

        before = np.inf
        for _ in range(iterations if prev is None else max(iterations // 3, 3)):
            after = float(opt.step(closure).detach())
            if before - after < 1e-7 * max(after, 1e-12):
                break
            before = after
        with torch.no_grad():
            params = make_params(euler_to_hand_pose_torch(rig, eu), go, tr).to_numpy()
        params = clamp(rig, params)
        prev = (params.global_orient, params.transl, hand_pose_to_euler(rig, params.hand_pose))
        out = forward(rig, params)
        tip_err.append(np.linalg.norm(out.keypoints[:, [4, 8, 12, 16, 20]] - tips, axis=-1))
        dmin = np.sqrt(((tgt[:, :, None] - out.vertices[:, None]) ** 2).sum(-1)).min(2)
        surf_err.append(dmin)
        go_all.append(params.global_orient)
        hp_all.append(params.hand_pose)
        tr_all.append(params.transl)
    te, se = np.concatenate(tip_err) * 1e3, np.concatenate(surf_err) * 1e3
    return (np.concatenate(go_all), np.concatenate(hp_all), np.concatenate(tr_all),
            {"fingertip_mean": float(te.mean()), "fingertip_max": float(te.max()), "surface_mean": float(se.mean()),
             "surface_max": float(se.max())})
