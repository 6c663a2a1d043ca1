"""Trajectory maths (paper Eq. object_trajectory): minimum-jerk timing, lifted cubic Bezier, SLERP.

Pure functions on arrays. A path is a map from the path parameter ``alpha`` in [0, 1] to a
position; :class:`PathCurve` evaluates it at any (fractional) frame ``s`` in [0, T - 1] through
the minimum-jerk time parameter ``alpha = 10 u^3 - 15 u^4 + 6 u^5``, ``u = s / (T - 1)`` (the
paper's ``u_t = (t - 1) / (T - 1)`` with 0-based frames), so sub-frame collision samples lie on
the same continuous motion as the frames. Orientation is ``SLERP(R_0, R_1, alpha)``.

Because ``d alpha / du`` and ``d^2 alpha / du^2`` vanish at u = 0 and u = 1, every path timed this
way starts and ends at rest with zero acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from photohoi_bench.core.types import DEFAULT_FPS, ObjectTrajectory
from photohoi_bench.geometry.rotations import slerp_matrix

__all__ = [
    "min_jerk",
    "cubic_bezier",
    "lifted_bezier_controls",
    "polyline_point",
    "PathCurve",
    "num_frames_for_length",
    "MEAN_SPEED_M_S",
    "MIN_DURATION_S",
    "MAX_DURATION_S",
]

#: nominal mean speed of the carried object (m/s): sets the number of frames from the path length
MEAN_SPEED_M_S = 0.25
#: shortest / longest motion (s)
MIN_DURATION_S = 1.0
MAX_DURATION_S = 8.0


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk time parameter alpha(u) = 10u^3 - 15u^4 + 6u^5 (Eq. object_trajectory). (N,) -> (N,)."""
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def cubic_bezier(alpha: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """Bezier(alpha; p0, p1, p2, p3) (Eq. object_trajectory). alpha (N,), controls (4, 3) -> (N, 3)."""
    a = np.asarray(alpha, dtype=np.float64)[:, None]
    p0, p1, p2, p3 = np.asarray(controls, dtype=np.float64)
    b = 1.0 - a
    return b**3 * p0 + 3 * b**2 * a * p1 + 3 * b * a**2 * p2 + a**3 * p3


def lifted_bezier_controls(t0: np.ndarray, t1: np.ndarray, lift: float, up: np.ndarray) -> np.ndarray:
    """The paper's control points p0 = t0, p1 = t0 + h n_up, p2 = t1 + h n_up, p3 = t1: (4, 3)."""
    t0, t1, up = (np.asarray(v, dtype=np.float64) for v in (t0, t1, up))
    return np.stack([t0, t0 + lift * up, t1 + lift * up, t1])


def polyline_point(alpha: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """Point at arc-length fraction alpha of a polyline. alpha (N,), waypoints (M, 3) -> (N, 3)."""
    w = np.asarray(waypoints, dtype=np.float64)
    seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
    cum = np.r_[0.0, np.cumsum(seg)]
    total = cum[-1]
    if total <= 0:
        return np.repeat(w[:1], len(np.atleast_1d(alpha)), axis=0)
    s = np.clip(np.asarray(alpha, dtype=np.float64), 0.0, 1.0) * total
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    f = np.where(seg[k] > 0, (s - cum[k]) / np.where(seg[k] > 0, seg[k], 1.0), 0.0)
    return w[k] + f[:, None] * (w[k + 1] - w[k])


def num_frames_for_length(length_m: float, fps: float = DEFAULT_FPS) -> int:
    """Frames T of a motion of path length ``length_m`` at :data:`MEAN_SPEED_M_S` (>= 2)."""
    duration = float(np.clip(length_m / MEAN_SPEED_M_S, MIN_DURATION_S, MAX_DURATION_S))
    return int(np.ceil(duration * fps)) + 1


@dataclass(frozen=True)
class PathCurve:
    """A candidate object motion: a path, minimum-jerk timing over T frames, SLERP orientation.

    kind ``"bezier"``: ``controls`` (4, 3) of the lifted cubic Bezier; kind ``"polyline"``:
    ``controls`` (M, 3) waypoints traversed at arc-length fraction alpha. ``r0``/``r1`` (3, 3)
    are the start and target rotations.
    """

    kind: str
    controls: np.ndarray
    r0: np.ndarray
    r1: np.ndarray
    num_frames: int
    fps: float = DEFAULT_FPS

    def alpha(self, s: np.ndarray) -> np.ndarray:
        """(N,) fractional frames in [0, T-1] -> (N,) minimum-jerk parameter."""
        return min_jerk(np.asarray(s, dtype=np.float64) / max(self.num_frames - 1, 1))

    def positions_at(self, s: np.ndarray) -> np.ndarray:
        """Eq. object_trajectory, t_t: (N,) fractional frames -> (N, 3)."""
        a = self.alpha(np.atleast_1d(s))
        if self.kind == "bezier":
            return cubic_bezier(a, self.controls)
        return polyline_point(a, self.controls)

    def rotations_at(self, s: np.ndarray) -> np.ndarray:
        """Eq. object_trajectory, R_t = SLERP(R0, R1, alpha_t): (N,) -> (N, 3, 3)."""
        a = self.alpha(np.atleast_1d(s))
        return slerp_matrix(np.broadcast_to(self.r0, (len(a), 3, 3)), np.broadcast_to(self.r1, (len(a), 3, 3)), a)

    def path_length(self, samples: int = 64) -> float:
        """Approximate length (m) of the path."""
        if self.kind == "polyline":
            return float(np.linalg.norm(np.diff(self.controls, axis=0), axis=1).sum())
        p = cubic_bezier(np.linspace(0, 1, samples), self.controls)
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    def frames(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions (T, 3) and rotations (T, 3, 3) at the integer frames; endpoints exact."""
        s = np.arange(self.num_frames, dtype=np.float64)
        pos = self.positions_at(s)
        rot = self.rotations_at(s)
        pos[0], pos[-1] = self.positions_at(np.array([0.0]))[0], self.controls[-1]
        rot[0], rot[-1] = self.r0, self.r1
        return pos, rot

    def to_trajectory(self, instance_id: str) -> ObjectTrajectory:
        pos, rot = self.frames()
        return ObjectTrajectory(instance_id=instance_id, positions=pos, rotation_matrices=rot, fps=self.fps)
