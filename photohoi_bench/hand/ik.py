"""Inverse kinematics: fit hand params to 21 keypoints.

Initialisation: the wrist and the four finger MCP keypoints are rigid with the palm, so a
Kabsch/Umeyama alignment of the rest-pose ones gives the global orientation, translation (and
optionally scale) in closed form. Then L-BFGS on (global axis-angle, translation, per-joint
anatomical Euler angles[, log scale]) minimises the squared keypoint error plus a joint-limit
penalty; the result is finally clamped into the limits, and the residual is measured after the
clamp, so the returned pose always lies within the limits.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import torch

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand.constants import KEYPOINT_NAMES, NUM_JOINTS, NUM_KEYPOINTS
from photohoi_bench.hand.kinematics import forward, forward_rotations_torch
from photohoi_bench.hand.params import (
    HandParams,
    _frames_torch,
    _limits_torch,
    clamp,
    euler_to_hand_pose_torch,
    hand_pose_to_euler,
    make_params,
)

logger = logging.getLogger(__name__)

_PALM_KEYPOINTS = [KEYPOINT_NAMES.index(n) for n in ("wrist", "index_mcp", "middle_mcp", "ring_mcp", "pinky_mcp")]


@dataclass(frozen=True)
class FitResult:
    """params: fitted HandParams (numpy, within the limits); residual (B, 21) per-keypoint error
    (m); mean_error (B,) m; loss (B,) final objective (mm^2 mean + penalty); iterations."""

    params: HandParams
    residual: np.ndarray
    mean_error: np.ndarray
    loss: np.ndarray
    iterations: int


def kabsch(source: np.ndarray, target: np.ndarray, with_scale: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best similarity target ~ s R source + t (Umeyama 1991). (B, N, 3) each -> R (B,3,3), t (B,3), s (B,)."""
    mu_s, mu_t = source.mean(1, keepdims=True), target.mean(1, keepdims=True)
    xs, xt = source - mu_s, target - mu_t
    cov = np.einsum("bni,bnj->bij", xt, xs)
    u, sig, vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.ones_like(sig)
    fix[:, -1] = d
    r = u @ (fix[:, :, None] * vt)
    s = (sig * fix).sum(-1) / (xs * xs).sum((1, 2)) if with_scale else np.ones(len(source))
    t = mu_t[:, 0] - s[:, None] * np.einsum("bij,bj->bi", r, mu_s[:, 0])
    return r, t, s


def fit_to_keypoints(
    rig,
    keypoints,
    *,
    fit_scale: bool = False,
    iterations: int = 100,
    limit_weight: float = 1e4,
    init: HandParams | None = None,
) -> FitResult:
    """Fit params to target keypoints (21, 3) or (B, 21, 3), metres, KEYPOINT_NAMES order.

    fit_scale: also fit the per-sample hand scale (else 1). iterations: L-BFGS outer steps
    (each up to 20 function evaluations). limit_weight: weight of the squared limit violation
    (rad^2) against the mean squared keypoint error in mm^2. init: optional start (overrides the
    closed-form palm alignment).
    """
    target = np.asarray(keypoints, dtype=np.float64)
    if target.ndim == 2:
        target = target[None]
    if target.ndim != 3 or target.shape[1:] != (NUM_KEYPOINTS, 3):
        raise SchemaError(f"keypoints: expected shape (21, 3) or (B, 21, 3), got {target.shape}")
    if not np.all(np.isfinite(target)):
        raise SchemaError("keypoints: contain NaN or inf")
    bsz = target.shape[0]

    if init is None:
        rest_kp = forward(rig, make_params(batch_size=1)).keypoints[0]
        r0, t0, s0 = kabsch(np.broadcast_to(rest_kp[_PALM_KEYPOINTS], (bsz, 5, 3)), target[:, _PALM_KEYPOINTS], fit_scale)
        go0 = rot.matrix_to_axis_angle(r0)
        euler0 = np.zeros((bsz, NUM_JOINTS - 1, 3))
    else:
        init = init.to_numpy()
        go0, t0, s0 = init.global_orient, init.transl, init.scale
        euler0 = hand_pose_to_euler(rig, init.hand_pose)

    dt = torch.float64
    tgt = torch.as_tensor(target, dtype=dt)
    go = torch.tensor(go0, dtype=dt, requires_grad=True)
    tr = torch.tensor(t0, dtype=dt, requires_grad=True)
    eu = torch.tensor(euler0, dtype=dt, requires_grad=True)
    log_s = torch.tensor(np.log(s0), dtype=dt, requires_grad=fit_scale)
    lim = _limits_torch(rig, dt, "cpu")
    variables = [go, tr, eu] + ([log_s] if fit_scale else [])
    opt = torch.optim.LBFGS(variables, lr=1.0, max_iter=20, history_size=20, line_search_fn="strong_wolfe",
                            tolerance_grad=1e-12, tolerance_change=1e-15)

    frames = _frames_torch(rig, dt, "cpu")

    def objective() -> torch.Tensor:
        # rotations straight from the Euler angles: no axis-angle round trip inside the loop
        local = frames @ rot.euler_to_matrix_torch(eu, rig.euler_sequence) @ frames.transpose(-1, -2)
        rots = torch.cat([rot.axis_angle_to_matrix_torch(go)[:, None], local], 1)
        kp = forward_rotations_torch(rig, rots, tr, log_s.exp(), with_vertices=False).keypoints
        err = ((kp - tgt) ** 2).sum(-1).mean(-1) * 1e6  # mm^2
        over = torch.relu(lim[..., 0] - eu) + torch.relu(eu - lim[..., 1])
        return err + limit_weight * (over * over).sum((-1, -2))

    def closure():
        opt.zero_grad()
        loss = objective().sum()
        loss.backward()
        return loss

    done, before = 0, np.inf
    for done in range(1, iterations + 1):
        after = float(opt.step(closure).detach())
        # converged: sub-micrometre rms error per sample, or no progress
        if after < 1e-6 * bsz or before - after < 1e-6 * after:
            break
        before = after
    with torch.no_grad():
        final_loss = objective().numpy()
        fitted = HandParams(go, euler_to_hand_pose_torch(rig, eu), tr, log_s.exp()).to_numpy()
    fitted = clamp(rig, fitted)
    kp = forward(rig, fitted).keypoints
    residual = np.linalg.norm(kp - target, axis=-1)
    logger.debug("IK: %d iterations, mean error %.3g mm", done, 1e3 * residual.mean())
    return FitResult(fitted, residual, residual.mean(-1), final_loss, done)
