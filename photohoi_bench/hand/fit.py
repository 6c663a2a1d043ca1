"""Batched keypoint fit of pose, size and shape (pure torch maths; one call fits B hands).

    fit = fit_keypoints(keypoints (B, 21, 3), side="right", fit_shape=True)
    fit.states            # tuple of B HandState (global_orient, hand_pose, transl, scale, side, shape)
    fit.errors            # (B, 21) per-keypoint distance (m) of the fitted hand, after the clamp

Keypoints are in KEYPOINT_NAMES order (wrist; thumb CMC, MCP, IP, tip; index MCP, PIP, DIP, tip;
middle; ring; pinky), metres; joints are joint centres, tips fingertip surface points (as
MANO's J_regressor joints and fingertip vertices).

Model: the rig's kinematics with per-sample rest joints from the shape
(:func:`photohoi_bench.hand.shape.shaped_skeleton_torch`); a left hand is fitted as the mirror
image of a right one (``mirror_params``), with the same shape.

Objective per hand (a least-squares problem in 21 x 3 + NUM_SHAPE residuals):
``sum_k |kp_k - target_k|^2 / sigma^2 + prior_weight * sum_i (shape_i / sd_i)^2`` (the shape prior of
``hand.shape``; sigma = :data:`KEYPOINT_SIGMA_M`, the millimetre-level noise of captured labels),
subject to the joint limits (boxes on the anatomical Euler angles) and the shape bounds.

Solver: initialisation by a Kabsch/Umeyama similarity of the rest palm keypoints (wrist and the
four finger MCPs) onto the target's and by per-finger bend angles read off the target's bone
directions; then Levenberg-Marquardt (Marquardt's diagonal damping, per-hand damping schedule)
on (global rotation increment, translation, log scale, the free Euler angles[, shape]), with
exact per-hand Jacobians (``torch.func.jacfwd`` under ``vmap``) and projection onto the limits
and bounds after every step (a projected LM). All B hands are solved at once.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import torch

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand.constants import (
    FINGER_JOINTS, KEYPOINT_FROM_JOINTS_AND_TIPS, KEYPOINT_NAMES, NUM_JOINTS, NUM_KEYPOINTS, PARENTS, SIDES,
    TIP_PARENT_JOINTS,
)
from photohoi_bench.hand.ik import kabsch
from photohoi_bench.hand.params import HandParams, euler_to_hand_pose, hand_pose_to_euler, make_params, mirror_params
from photohoi_bench.hand.rig import MIRROR, default_rig
from photohoi_bench.hand.shape import (
    NUM_SHAPE, SHAPE_PRIOR_SD, check_shape, prior_mean_vector, shape_bounds, shaped_skeleton_torch,
)

logger = logging.getLogger(__name__)

#: noise of captured keypoints (m): the unit of the data term against the shape prior
KEYPOINT_SIGMA_M = 0.002
#: Levenberg-Marquardt iterations (each one Jacobian per hand)
LM_ITERATIONS = 80
LM_INITIAL_DAMPING = 1e-2
LM_DAMPING_UP = 4.0
LM_DAMPING_DOWN = 3.0
LM_MIN_DAMPING = 1e-7
LM_MAX_DAMPING = 1e7
#: a hand stops when its cost improves by less than this fraction
LM_RELATIVE_TOLERANCE = 1e-9
#: sd (rad) of the weak zero-mean prior on the joint angles (resolves unobservable directions only)
POSE_PRIOR_SD_RAD = 5.0
#: damping floor, relative to the largest diagonal entry of J^T J (keeps steps along unseen directions finite)
LM_DAMPING_FLOOR = 1e-6
#: finite-difference step of the Jacobian (radians, metres, log factors)
FD_STEP = 1e-7
#: hand scale bounds (the rig accepts 0.3 .. 3)
SCALE_BOUNDS = (0.5, 2.0)

_PALM_KEYPOINTS = [KEYPOINT_NAMES.index(n) for n in ("wrist", "index_mcp", "middle_mcp", "ring_mcp", "pinky_mcp")]
_TIP_PARENTS = list(TIP_PARENT_JOINTS)
_KEYPOINT_INDEX = list(KEYPOINT_FROM_JOINTS_AND_TIPS)


@dataclass(frozen=True)
class KeypointFit:
    """The fit of B hands.

    states: tuple of B ``HandState`` (with ``shape``); params: ``HandParams`` (numpy, B; within the
    joint limits); shape (B, NUM_SHAPE); keypoints (B, 21, 3) m of the fitted hands; errors (B, 21)
    m per-keypoint distances to the targets; mean_error (B,) m; iterations: LM iterations run;
    seconds: wall time of the whole batch.
    """

    states: tuple
    params: HandParams
    shape: np.ndarray
    keypoints: np.ndarray
    errors: np.ndarray
    mean_error: np.ndarray
    iterations: int
    seconds: float


# ---- the forward model (one hand; vmapped) -------------------------------------------------


def _so3_exp(w: torch.Tensor) -> torch.Tensor:
    return rot.axis_angle_to_matrix_torch(w)


def keypoints_from_rest_torch(rotations: torch.Tensor, joints: torch.Tensor, tips: torch.Tensor,
                              scale: torch.Tensor, transl: torch.Tensor) -> torch.Tensor:
    """Posed keypoints with per-sample rest skeletons (the rig's FK, ``kinematics.forward``).

    rotations (B, 16, 3, 3) local; joints (B, 16, 3), tips (B, 5, 3) rest; scale (B,); transl
    (B, 3) -> (B, 21, 3)."""
    rs = [rotations[:, 0]]
    ps = [joints[:, 0]]
    for j in range(1, NUM_JOINTS):
        p = PARENTS[j]
        rs.append(rs[p] @ rotations[:, j])
        ps.append(ps[p] + (rs[p] @ (joints[:, j] - joints[:, p])[..., None])[..., 0])
    world_r, world_p = torch.stack(rs, 1), torch.stack(ps, 1)
    tip_r = world_r[:, _TIP_PARENTS]
    tip_p = world_p[:, _TIP_PARENTS] + (tip_r @ (tips - joints[:, _TIP_PARENTS])[..., None])[..., 0]
    kp = torch.cat([world_p, tip_p], 1)[:, _KEYPOINT_INDEX]
    return scale[:, None, None] * kp + transl[:, None]


class _Model:
    """Buffers of the right-hand model and the packing of the unknowns of one hand."""

    def __init__(self, dtype, fit_pose: bool, fit_scale: bool, fit_shape: bool, prior_mean: np.ndarray):
        rig = default_rig("right", 1.0)
        self.rest_joints, self.rest_tips = np.array(rig.joints), np.array(rig.tips)
        self.frames = torch.as_tensor(np.array(rig.frames[1:]), dtype=dtype)
        lim = np.array(rig.limits[1:])  # (15, 3, 2)
        self.free = np.flatnonzero((lim[..., 1] - lim[..., 0]).reshape(-1) > 0) if fit_pose else np.zeros(0, int)
        self.lim = torch.as_tensor(lim.reshape(-1, 2)[self.free], dtype=dtype)
        self.euler_sequence = rig.euler_sequence
        self.fit_pose, self.fit_scale, self.fit_shape = fit_pose, fit_scale, fit_shape
        self.n_rot = 3 if fit_pose else 0
        sizes = [self.n_rot, 3, 1 if fit_scale else 0, len(self.free), NUM_SHAPE if fit_shape else 0]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])
        self.size = int(self.offsets[-1])
        self.dtype = dtype
        lo = torch.full((self.size,), -torch.inf, dtype=dtype)
        hi = torch.full((self.size,), torch.inf, dtype=dtype)
        if fit_scale:
            lo[self.offsets[2]], hi[self.offsets[2]] = np.log(SCALE_BOUNDS[0]), np.log(SCALE_BOUNDS[1])
        lo[self.offsets[3]:self.offsets[4]], hi[self.offsets[3]:self.offsets[4]] = self.lim[:, 0], self.lim[:, 1]
        if fit_shape:
            box = shape_bounds(prior_mean)
            lo[self.offsets[4]:], hi[self.offsets[4]:] = (torch.as_tensor(box[:, k], dtype=dtype) for k in (0, 1))
        self.lo, self.hi = lo, hi
        self.prior_sd = torch.as_tensor(SHAPE_PRIOR_SD, dtype=dtype)
        self.prior_mean = torch.as_tensor(np.array(prior_mean), dtype=dtype)

    def split(self, theta: torch.Tensor, fixed: dict):
        o = self.offsets
        w = theta[..., o[0]:o[1]] if self.fit_pose else None
        tr = theta[..., o[1]:o[2]]
        log_s = theta[..., o[2]] if self.fit_scale else fixed["log_scale"]
        if self.fit_pose:  # the free angles, then zeros for the locked ones, scattered into the 45 slots
            pad = torch.zeros(*theta.shape[:-1], 45 - len(self.free), dtype=theta.dtype)
            full = torch.cat([theta[..., o[3]:o[4]], pad], -1)[..., self._perm]
        else:
            full = fixed["euler"]
        shape = theta[..., o[4]:o[5]] if self.fit_shape else fixed["shape"]
        return w, tr, log_s, full, shape

    def finalize(self):
        # gather index that scatters the free angles (first) and zeros (after) into the 45 slots
        perm = np.empty(45, int)
        locked = np.setdiff1d(np.arange(45), self.free)
        perm[self.free] = np.arange(len(self.free))
        perm[locked] = len(self.free) + np.arange(len(locked))
        self._perm = torch.as_tensor(perm)
        return self

    def keypoints(self, theta: torch.Tensor, fixed: dict) -> torch.Tensor:
        """theta (B, P), fixed: per-hand constants (B, ...) -> keypoints (B, 21, 3) (right hand)."""
        w, tr, log_s, euler, shape = self.split(theta, fixed)
        rot0 = fixed["rot0"] if w is None else fixed["rot0"] @ _so3_exp(w)
        e = euler.reshape(-1, NUM_JOINTS - 1, 3)
        local = self.frames @ rot.euler_to_matrix_torch(e, self.euler_sequence) @ self.frames.transpose(-1, -2)
        rots = torch.cat([rot0[:, None], local], 1)
        joints, tips = shaped_skeleton_torch(shape, self.rest_joints, self.rest_tips)
        return keypoints_from_rest_torch(rots, joints, tips, log_s.exp(), tr)

    def residuals(self, theta: torch.Tensor, fixed: dict, target: torch.Tensor, prior_w: float) -> torch.Tensor:
        """(B, P) -> (B, 63 [+ NUM_SHAPE]) whitened residuals."""
        kp = self.keypoints(theta, fixed)
        r = ((kp - target) / KEYPOINT_SIGMA_M).reshape(theta.shape[0], -1)
        if self.fit_pose:  # a weak pull to the neutral pose: fixes what keypoints cannot see (e.g. twist of a straight thumb)
            r = torch.cat([r, theta[:, self.offsets[3]:self.offsets[4]] / POSE_PRIOR_SD_RAD], -1)
        if self.fit_shape:
            shape = theta[:, self.offsets[4]:]
            r = torch.cat([r, np.sqrt(prior_w) * (shape - self.prior_mean) / self.prior_sd], -1)
        return r


# ---- initialisation --------------------------------------------------------------------------


def _bend_init(target: np.ndarray, r0: np.ndarray) -> np.ndarray:
    """(B, 15, 3) Euler start: each finger joint's bend = the angle between its bone and its
    parent bone in the target (the sign from the palmar direction), MCP bend against the palm."""
    rig = default_rig("right", 1.0)
    lim = np.array(rig.limits[1:])
    e = np.zeros((len(target), NUM_JOINTS - 1, 3))
    kp_of_joint = {j: KEYPOINT_FROM_JOINTS_AND_TIPS.index(j) for j in range(NUM_JOINTS)}
    tip_kp = {15: 4, 3: 8, 6: 12, 12: 16, 9: 20}
    palm_dir = np.einsum("bij,j->bi", r0, np.array([1.0, 0.0, 0.0]))
    for finger, jids in FINGER_JOINTS.items():
        if finger == "thumb":
            continue
        pts = [target[:, kp_of_joint[j]] for j in jids] + [target[:, tip_kp[jids[-1]]]]
        prev = palm_dir
        for k, jid in enumerate(jids):
            bone = pts[k + 1] - pts[k]
            bone = bone / np.maximum(np.linalg.norm(bone, axis=-1, keepdims=True), 1e-9)
            ang = np.arccos(np.clip((prev * bone).sum(-1), -1.0, 1.0))
            e[:, jid - 1, 2] = np.clip(ang, lim[jid - 1, 2, 0], lim[jid - 1, 2, 1])
            prev = bone
    return e


# ---- the solver ------------------------------------------------------------------------------


def _levenberg_marquardt(model: _Model, theta: torch.Tensor, fixed: dict, target: torch.Tensor, prior_w: float,
                         iterations: int) -> tuple[torch.Tensor, int]:
    def jac(th, fx, tg, r0):
        """(b, P) -> (b, M, P): forward finite differences, all P probes in one batch of b P
        (float64; step FD_STEP: error ~ step x curvature, far below the fit's tolerance)."""
        b, p = th.shape
        probes = (th[:, None] + FD_STEP * torch.eye(p, dtype=th.dtype)).reshape(b * p, p)
        rep = lambda x: x.repeat_interleave(p, 0)
        with torch.no_grad():
            out = model.residuals(probes, {k: rep(v) for k, v in fx.items()}, rep(tg), prior_w).reshape(b, p, -1)
        return ((out - r0[:, None]) / FD_STEP).transpose(1, 2)

    bsz, p = theta.shape
    lam = torch.full((bsz,), LM_INITIAL_DAMPING, dtype=theta.dtype)
    with torch.no_grad():
        r = model.residuals(theta, fixed, target, prior_w)
    cost = (r * r).sum(-1)
    active = torch.ones(bsz, dtype=torch.bool)
    done = 0
    for done in range(1, iterations + 1):
        idx = torch.nonzero(active).reshape(-1)
        if len(idx) == 0:
            break
        sub = {k: v[idx] for k, v in fixed.items()}
        j = jac(theta[idx], sub, target[idx], r[idx])  # (b, M, P)
        jtj = j.transpose(1, 2) @ j
        g = (j.transpose(1, 2) @ r[idx][..., None])[..., 0]
        diag = torch.diagonal(jtj, dim1=1, dim2=2)
        floor = LM_DAMPING_FLOOR * diag.amax(-1, keepdim=True)
        a = jtj + lam[idx, None, None] * torch.diag_embed(torch.maximum(diag, floor))
        step = torch.linalg.solve(a, -g)
        cand = torch.maximum(torch.minimum(theta[idx] + step, model.hi), model.lo)
        with torch.no_grad():
            r_new = model.residuals(cand, sub, target[idx], prior_w)
        c_new = (r_new * r_new).sum(-1)
        better = c_new < cost[idx]
        gain = (cost[idx] - c_new) / cost[idx].clamp_min(1e-30)
        theta[idx[better]] = cand[better]
        r[idx[better]] = r_new[better]
        cost[idx[better]] = c_new[better]
        lam[idx] = torch.where(better, (lam[idx] / LM_DAMPING_DOWN).clamp_min(LM_MIN_DAMPING),
                               (lam[idx] * LM_DAMPING_UP).clamp_max(LM_MAX_DAMPING))
        stop = (better & (gain < LM_RELATIVE_TOLERANCE)) | (lam[idx] >= LM_MAX_DAMPING)
        active[idx[stop]] = False
    return theta, done


def fit_keypoints(
    keypoints,
    side: str = "right",
    *,
    fit_shape: bool = True,
    fit_scale: bool = True,
    fit_pose: bool = True,
    shape=None,
    init: HandParams | None = None,
    prior_mean="mano",
    prior_weight: float = 1.0,
    iterations: int = LM_ITERATIONS,
    threads: int | None = 1,
) -> KeypointFit:
    """Fit B hands to keypoints (module docstring).

    keypoints (21, 3) or (B, 21, 3), metres, KEYPOINT_NAMES order. side: "right" | "left".
    fit_shape: fit the shape (else ``shape``, (NUM_SHAPE,) or (B, NUM_SHAPE), default zeros, is kept).
    fit_scale: fit the hand size (else ``init.scale`` or 1). fit_pose: fit global orientation and
    hand pose (else both are kept from ``init``, which is then required: a shape/size/translation
    fit for a given pose). init: a start (its pose replaces the closed-form initialisation).
    prior_mean: centre of the shape prior: "mano" (the MANO mean hand's keypoint skeleton,
    ``hand.shape.MANO_MEAN_SHAPE``: for keypoints computed from MANO, as most hand datasets'),
    "rig" (the rig's own anatomy, zeros) or a (NUM_SHAPE,) array; the shape bounds are the box of
    BOUND_SDS sds about it. prior_weight: weight of the shape prior. iterations: LM iterations.
    threads: torch intra-op threads during the fit (restored after; the many small batched ops
    run fastest on one thread, and much faster than on several when the cores are shared);
    None leaves torch's setting alone. Returns :class:`KeypointFit`.
    """
    if threads is None:
        return _fit(keypoints, side, fit_shape, fit_scale, fit_pose, shape, init, prior_mean, prior_weight, iterations)
    before = torch.get_num_threads()
    torch.set_num_threads(int(threads))
    try:
        return _fit(keypoints, side, fit_shape, fit_scale, fit_pose, shape, init, prior_mean, prior_weight, iterations)
    finally:
        torch.set_num_threads(before)


def _fit(keypoints, side, fit_shape, fit_scale, fit_pose, shape, init, prior_mean, prior_weight, iterations) -> KeypointFit:
    from photohoi_bench.core.types import HandState

    t_start = time.perf_counter()
    if side not in SIDES:
        raise SchemaError(f"side: expected one of {SIDES}, got {side!r}")
    target = np.asarray(keypoints, np.float64)
    if target.ndim == 2:
        target = target[None]
    if target.ndim != 3 or target.shape[1:] != (NUM_KEYPOINTS, 3):
        raise SchemaError(f"keypoints: expected shape (21, 3) or (B, 21, 3), got {target.shape}")
    if not np.all(np.isfinite(target)):
        raise SchemaError("keypoints: contain NaN or inf")
    if not fit_pose and init is None:
        raise SchemaError("fit_keypoints: fit_pose=False needs init (the pose to keep)")
    bsz = len(target)
    if init is not None:
        init = init.to_numpy()
        if init.batch_size != bsz:
            raise SchemaError(f"init: batch size {init.batch_size} does not match {bsz} keypoint sets")
        if side == "left":
            init = mirror_params(init)
    tgt_right = target @ MIRROR if side == "left" else target  # fit the mirror image as a right hand
    if shape is not None:
        fixed_shape = np.broadcast_to(check_shape(shape), (bsz, NUM_SHAPE))
    else:  # the fit starts from the prior mean; a kept shape defaults to the default hand
        fixed_shape = np.broadcast_to(prior_mean_vector(prior_mean) if fit_shape else np.zeros(NUM_SHAPE), (bsz, NUM_SHAPE))

    dt = torch.float64
    mean = prior_mean_vector(prior_mean)
    model = _Model(dt, fit_pose, fit_scale, fit_shape, mean).finalize()
    rig = default_rig("right", 1.0)
    # closed-form start
    if init is None:
        with torch.no_grad():  # the rest palm of the starting shape
            rj, _ = shaped_skeleton_torch(torch.as_tensor(np.array(fixed_shape[:1]), dtype=dt), model.rest_joints,
                                          model.rest_tips)
        rest_palm = rj[0].numpy()[[KEYPOINT_FROM_JOINTS_AND_TIPS[k] for k in _PALM_KEYPOINTS]]
        r0, t0, s0 = kabsch(np.broadcast_to(rest_palm, (bsz, 5, 3)), tgt_right[:, _PALM_KEYPOINTS], True)
        euler0 = _bend_init(tgt_right, r0)
        if not fit_scale:
            s0 = np.ones(bsz)
    else:
        r0 = rot.axis_angle_to_matrix(init.global_orient)
        t0, s0 = init.transl, init.scale
        euler0 = hand_pose_to_euler(rig, init.hand_pose)
    s0 = np.clip(s0, *SCALE_BOUNDS)
    fixed = {"rot0": torch.as_tensor(r0, dtype=dt), "log_scale": torch.as_tensor(np.log(s0), dtype=dt),
             "euler": torch.as_tensor(euler0.reshape(bsz, 45), dtype=dt),
             "shape": torch.as_tensor(np.array(fixed_shape), dtype=dt)}
    parts = []
    if fit_pose:
        parts.append(np.zeros((bsz, 3)))
    parts.append(t0)
    if fit_scale:
        parts.append(np.log(s0)[:, None])
    if fit_pose:
        lim = np.array(rig.limits[1:]).reshape(-1, 2)[model.free]
        parts.append(np.clip(euler0.reshape(bsz, 45)[:, model.free], lim[:, 0], lim[:, 1]))
    if fit_shape:
        parts.append(np.array(fixed_shape))
    theta = torch.as_tensor(np.concatenate(parts, 1), dtype=dt)
    tg = torch.as_tensor(tgt_right, dtype=dt)
    if not fit_pose and init is not None:  # translation start: match the centroids
        with torch.no_grad():
            kp = model.keypoints(theta, fixed)
        theta[:, model.offsets[1]:model.offsets[2]] += (tg - kp).mean(1)
    theta, done = _levenberg_marquardt(model, theta, fixed, tg, float(prior_weight), int(iterations))

    with torch.no_grad():
        w, tr, log_s, euler, shp = model.split(theta, fixed)
        rot0 = fixed["rot0"] if w is None else fixed["rot0"] @ _so3_exp(w)
    go = rot.matrix_to_axis_angle(rot0.numpy())
    hp = euler_to_hand_pose(rig, euler.numpy().reshape(bsz, NUM_JOINTS - 1, 3))
    params = make_params(hp, go, tr.numpy(), np.exp(log_s.numpy()))
    shp = np.array(shp.numpy())
    if side == "left":
        params = mirror_params(params)
    with torch.no_grad():
        kp = model.keypoints(theta, fixed).numpy()
    if side == "left":
        kp = kp @ MIRROR
    errors = np.linalg.norm(kp - target, axis=-1)
    states = tuple(HandState(params.global_orient[b], params.hand_pose[b], params.transl[b], float(params.scale[b]), side,
                             shape=shp[b]) for b in range(bsz))
    seconds = time.perf_counter() - t_start
    logger.debug("keypoint fit of %d hands: %d LM iterations, mean error %.3g mm, %.2f s", bsz, done,
                 1e3 * errors.mean(), seconds)
    return KeypointFit(states, params, shp, kp, errors, errors.mean(-1), done, seconds)
