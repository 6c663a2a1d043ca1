"""Antipodal contact pairs: where a thumb and an index finger can pinch a shape, and the hand
placed across them.

The free optimiser (:mod:`~photohoi_bench.datagen.synthesis`) pulls each active anchor to the
*nearest* target surface and relies on the force-closure term to bring contacts to opposing
sides; on the benchmark slice 260 of 384 of its candidates still end with contact normals that
cannot balance (the ``opposition`` criterion). This source fixes the opposition first and lets the
optimiser only reach it, as antipodal grasp samplers for parallel grippers do (Dex-Net, Mahler et
al., RSS 2017; GPD, ten Pas et al., IJRR 2017):

1. **pairs** (:func:`antipodal_pairs`): a thumb point p1 is drawn from the action's target
   samples (not facing down, at least ``min_height`` above the support); the finger point p2 is
   the first sample along the inward normal -n1 whose normal opposes n1 within ``max_normal_angle``
   and that lies within ``max_axis_angle`` of that line, ``min_width`` to ``max_width`` away, and
   not on a part the action must leave free. With friction 1 (the grasp tests' default) the
   friction cone's half-angle is 45 deg; the defaults (25 deg / 20 deg) stay well inside it.
2. **placement** (:func:`pair_initial`): the sampled pinch pose (index and thumb half closed, the
   thumb opposed) is opened until its thumb-index aperture exceeds the width by
   ``aperture_margin``; the hand is turned so that the thumb tip -> index tip axis lies along
   p1 -> p2 and its midpoint on the pair's midpoint; the roll about that axis is drawn among the
   ``roll_samples`` rolls whose palm does not face up and whose open hand clears the support.
3. the optimiser then pulls ``thumb_tip`` onto p1 and ``index_tip`` onto p2 (assigned targets in
   E_dis, :func:`~photohoi_bench.datagen.energy.contact_distance_energy`); the other active
   anchors of the template (``tripod_pair``: the middle tip) go to the nearest target surface as
   before. Closing, pre-filter and physics are those of every candidate. The optimiser only gets
   the tips closer (on a 5 x 7 cm box from 15 to 11 mm on average; the thumb stays 1.3-2 cm off,
   its capsules touch first, and neither standing its target off by the pad's depth in its
   capsule nor more steps changed the kept count): the closing onto the hulls makes the contact.

Everything here is numpy and draws only from the shape's generator.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from photohoi_bench.datagen.wraps import lowest_points
from photohoi_bench.geometry import rotations as rot

__all__ = ["PAIR_ANCHORS", "PairConfig", "antipodal_pairs", "pair_initial"]

#: the anchors an antipodal pair assigns: p1 -> thumb tip, p2 -> index tip
PAIR_ANCHORS = ("thumb_tip", "index_tip")


@dataclass(frozen=True)
class PairConfig:
    """Sampling of antipodal pairs and the pinch placement (m, rad)."""

    min_width: float = 0.01  # thinner walls (a cup's) are not pinched: their hull fills the cavity
    max_width: float = 0.085  # thumb-index span of a precision grasp (the rig's aperture bounds it too)
    max_normal_angle: float = np.deg2rad(25.0)
    max_axis_angle: float = np.deg2rad(20.0)
    axis_tolerance: float = 0.003  # lateral slack of the line test near p1 (sample spacing)
    min_height: float = 0.008  # a fingertip's radius above the support
    max_down_normal: float = -0.5  # thumb points facing further down are under the object
    aperture_margin: float = 0.012
    open_levels: int = 8  # pre-shapes from the sampled pinch (level 0) to fully open
    roll_samples: int = 12
    max_palm_up: float = 0.3  # palm normal z above this (palm facing up) is not used
    draws_per_pair: int = 16  # thumb points tried per requested pair before it counts as not found
    # optimiser steps (replacing OptConfig.steps): 40 / 60 / 100 kept 145 / 163 / 166 of 768 on the
    # benchmark slice, 60 in 6 % less time than 100
    steps: int = 60

    def to_dict(self) -> dict:
        return asdict(self)


def antipodal_pairs(points: np.ndarray, normals: np.ndarray, target_mask: np.ndarray, allowed_mask: np.ndarray,
                    n: int, rng: np.random.Generator, config: PairConfig = PairConfig()
                    ) -> tuple[np.ndarray, np.ndarray, int]:
    """``n`` antipodal pairs (module docstring, step 1) over the surface samples.

    points, normals (M, 3) outward unit normals; target_mask (M,) where the thumb may go;
    allowed_mask (M,) where the finger may go. Returns (i1 (k,), i2 (k,), not_found) with
    k <= n sample indices of the thumb and finger points and the number of requested pairs for
    which ``draws_per_pair`` thumb points found no partner.
    """
    thumb_ok = target_mask & (normals[:, 2] > config.max_down_normal) & (points[:, 2] >= config.min_height)
    finger_ok = allowed_mask & (normals[:, 2] > config.max_down_normal) & (points[:, 2] >= config.min_height)
    idx = np.flatnonzero(thumb_ok)
    cos_n, tan_axis = np.cos(config.max_normal_angle), np.tan(config.max_axis_angle)
    i1, i2, missing = [], [], 0
    for _ in range(n):
        found = False
        for _ in range(config.draws_per_pair if len(idx) else 0):
            a = int(idx[rng.integers(0, len(idx))])
            inward = -normals[a]
            v = points - points[a]
            t = v @ inward
            lateral = np.linalg.norm(v - t[:, None] * inward, axis=1)
            ok = (finger_ok & (t >= config.min_width) & (t <= config.max_width)
                  & (normals @ normals[a] <= -cos_n) & (lateral <= config.axis_tolerance + tan_axis * t))
            if not ok.any():
                continue
            cand = np.flatnonzero(ok)
            first = t[cand].min()
            # the first exit along the line (a convex piece's far side), any of the samples within a
            # sample spacing of it
            near = cand[t[cand] <= first + config.axis_tolerance]
            i1.append(a)
            i2.append(int(near[rng.integers(0, len(near))]))
            found = True
            break
        missing += not found
    return np.array(i1, dtype=np.int64), np.array(i2, dtype=np.int64), missing


def _rotation_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation taking unit u to unit v."""
    axis = np.cross(u, v)
    s, c = float(np.linalg.norm(axis)), float(np.dot(u, v))
    if s < 1e-9:
        if c > 0:
            return np.eye(3)
        perp = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        return rot.axis_angle_to_matrix(perp / np.linalg.norm(perp) * np.pi)
    return rot.axis_angle_to_matrix(axis / s * np.arctan2(s, c))


def pair_initial(rig, p1: np.ndarray, p2: np.ndarray, euler: np.ndarray, rng: np.random.Generator,
                 config: PairConfig = PairConfig()) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Place the hand across each pair (module docstring, step 2).

    p1, p2 (n, 3) thumb / finger points; euler (n, 15, 3) the sampled pinch poses (the support
    test uses the open hand's lowest capsule point, ``wraps.lowest_points``). Returns (euler (n, 15, 3) opened as needed,
    global_orient (n, 3), transl (n, 3), placed (n,) bool: False where no roll cleared the support
    or no pre-shape opened wide enough; those are placed anyway, at the widest pre-shape and the
    best roll, and the pre-filter decides).
    """
    from photohoi_bench.hand import euler_to_hand_pose, forward, make_params

    n = len(p1)
    ids = [int(rig.anchors[a][0]) for a in PAIR_ANCHORS]
    lim = rig.limits[1:]
    # pre-shapes: bends (axis 2) interpolated from the sampled pose to zero, spread and twist kept
    levels = np.linspace(0.0, 1.0, config.open_levels)
    shapes = np.repeat(euler[:, None], len(levels), axis=1)
    shapes[..., 2] *= (1.0 - levels)[None, :, None]
    shapes = np.clip(shapes, lim[..., 0], lim[..., 1])
    flat = shapes.reshape(-1, 15, 3)
    eye = np.zeros((len(flat), 3))
    v = forward(rig, make_params(euler_to_hand_pose(rig, flat), eye, eye)).vertices[:, ids].reshape(n, len(levels), 2, 3)
    aperture = np.linalg.norm(v[:, :, 1] - v[:, :, 0], axis=-1)  # (n, L)
    width = np.linalg.norm(p2 - p1, axis=1)
    wide = aperture >= (width + config.aperture_margin)[:, None]
    level = np.where(wide.any(1), wide.argmax(1), len(levels) - 1)
    placed = wide.any(1)
    rows = np.arange(n)
    e_out = shapes[rows, level]
    local = v[rows, level]  # (n, 2, 3) thumb, index in the hand frame (identity wrist, zero transl)
    rolls = np.linspace(0.0, 2 * np.pi, config.roll_samples, endpoint=False)
    go_out, tr_out = np.zeros((n, 3)), np.zeros((n, 3))
    for i in range(n):
        u = (p2[i] - p1[i]) / max(width[i], 1e-9)
        axis_h = local[i, 1] - local[i, 0]
        base = _rotation_between(axis_h / max(np.linalg.norm(axis_h), 1e-9), u)
        cands = np.stack([rot.axis_angle_to_matrix(u * r) @ base for r in rolls])  # (R, 3, 3)
        palm_up = -cands[:, 2, 1]  # z of the palm normal (hand -y)
        # FK is rigid in (R, t): place the tips' midpoint on the pair's midpoint for each roll
        go = rot.matrix_to_axis_angle(cands)
        zeros = np.zeros((len(cands), 3))
        ep = np.repeat(e_out[i][None], len(cands), 0)
        tips = forward(rig, make_params(euler_to_hand_pose(rig, ep), go, zeros)).vertices[:, ids]
        tr = 0.5 * (p1[i] + p2[i]) - tips.mean(axis=1)
        low = lowest_points(rig, ep, cands, tr)
        ok = (palm_up <= config.max_palm_up) & (low >= 0.0)
        if ok.any():
            pick = int(rng.choice(np.flatnonzero(ok)))
        else:
            placed[i] = False
            pick = int(np.argmax(low))
        go_out[i], tr_out[i] = go[pick], tr[pick]
    return e_out, go_out, tr_out, placed
