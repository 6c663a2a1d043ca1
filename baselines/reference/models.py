"""The small networks of the learned reference baselines (torch, CPU-sized).

- :class:`GraspDiffusion`: a DDPM over the 54-d grasp vector (``common``: articulation 45, wrist
  rot6d 6, wrist position 3, standardised by the training set's mean and std) with an MLP
  denoiser predicting the noise, conditioned on a PointNet code of the object (position,
  normal, and ``extra`` per-point channels: none for ``diffh2o-ref``, the affordance target mask
  for ``openhoi-ref``) and the action's one-hot code. Linear betas over ``DIFFUSION_STEPS``
  training steps; sampling is deterministic DDIM (eta = 0) over ``SAMPLE_STEPS`` steps from a
  seeded start noise (few steps for speed).
- :class:`ContactNet`: per-point contact logits from a PointNet (local + global features) and
  the action (``text2hoi-ref`` stage 1).
- :class:`HandRegressor`: the standardised grasp vector regressed from a PointNet over
  (position, normal, contact) and the action, in one forward pass (``text2hoi-ref`` stage 2).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from photohoi_bench.core.types import ACTIONS

from baselines.reference.common import GRASP_DIM, PointEncoder

__all__ = ["ContactNet", "DIFFUSION_STEPS", "GraspDiffusion", "HandRegressor", "SAMPLE_STEPS", "one_hot"]

DIFFUSION_STEPS = 100
SAMPLE_STEPS = 10
N_ACTIONS = len(ACTIONS)


def one_hot(actions: torch.Tensor) -> torch.Tensor:
    """(B,) int64 action indices -> (B, 6) float32."""
    return nn.functional.one_hot(actions.long(), N_ACTIONS).float()


def _time_embedding(t: torch.Tensor, dim: int = 32) -> torch.Tensor:
    half = dim // 2
    freqs = torch.exp(-math.log(1000.0) * torch.arange(half, dtype=torch.float32) / half)
    a = t.float()[:, None] * freqs[None]
    return torch.cat([torch.sin(a), torch.cos(a)], dim=1)


class GraspDiffusion(nn.Module):
    """Conditional DDPM over grasps (module docstring). Buffers: ``mean`` / ``std`` (54,)."""

    def __init__(self, extra_channels: int = 0, width: int = 256) -> None:
        super().__init__()
        self.extra_channels = extra_channels
        self.encoder = PointEncoder(6 + extra_channels)
        self.denoiser = nn.Sequential(
            nn.Linear(GRASP_DIM + 32 + 128 + N_ACTIONS, width), nn.SiLU(), nn.Linear(width, width), nn.SiLU(),
            nn.Linear(width, width), nn.SiLU(), nn.Linear(width, GRASP_DIM))
        betas = torch.linspace(1e-4, 0.05, DIFFUSION_STEPS)
        self.register_buffer("alpha_bar", torch.cumprod(1.0 - betas, 0))
        self.register_buffer("mean", torch.zeros(GRASP_DIM))
        self.register_buffer("std", torch.ones(GRASP_DIM))

    def condition(self, feats: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        _, g = self.encoder(feats)
        return torch.cat([g, one_hot(actions)], 1)

    def eps(self, x_t: torch.Tensor, t: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        return self.denoiser(torch.cat([x_t, _time_embedding(t), cond], 1))

    def loss(self, x0: torch.Tensor, feats: torch.Tensor, actions: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        """Noise-prediction MSE of standardised grasps x0 (B, 54) (raw units in, standardised here)."""
        z = (x0 - self.mean) / self.std
        t = torch.randint(0, DIFFUSION_STEPS, (len(z),), generator=gen)
        noise = torch.randn(z.shape, generator=gen)
        ab = self.alpha_bar[t][:, None]
        x_t = ab.sqrt() * z + (1 - ab).sqrt() * noise
        return ((self.eps(x_t, t, self.condition(feats, actions)) - noise) ** 2).mean()

    @torch.no_grad()
    def sample(self, feats: torch.Tensor, actions: torch.Tensor, gen: torch.Generator, steps: int = SAMPLE_STEPS) -> torch.Tensor:
        """(B, 54) grasps in raw units: DDIM (eta = 0) from seeded noise over ``steps`` steps."""
        cond = self.condition(feats, actions)
        x = torch.randn((len(cond), GRASP_DIM), generator=gen)
        ts = np.linspace(DIFFUSION_STEPS - 1, 0, steps).round().astype(int)
        for i, t in enumerate(ts):
            ab = self.alpha_bar[t]
            e = self.eps(x, torch.full((len(x),), int(t)), cond)
            x0 = (x - (1 - ab).sqrt() * e) / ab.sqrt()
            x0 = x0.clamp(-4.0, 4.0)  # standardised units: keep DDIM inside the data's range
            ab_prev = self.alpha_bar[ts[i + 1]] if i + 1 < len(ts) else torch.tensor(1.0)
            x = ab_prev.sqrt() * x0 + (1 - ab_prev).sqrt() * e
        return x * self.std + self.mean


class ContactNet(nn.Module):
    """Per-point contact logits (B, N) from (B, N, 6) point features and (B,) actions."""

    def __init__(self) -> None:
        super().__init__()
        self.encoder = PointEncoder(6)
        self.head = nn.Sequential(nn.Linear(64 + 128 + N_ACTIONS, 128), nn.ReLU(), nn.Linear(128, 1))

    def forward(self, feats: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        local, g = self.encoder(feats)
        n = local.shape[1]
        ctx = torch.cat([g, one_hot(actions)], 1)[:, None].expand(-1, n, -1)
        return self.head(torch.cat([local, ctx], 2))[..., 0]


class HandRegressor(nn.Module):
    """Grasp (B, 54) raw units from (B, N, 7) features (position, normal, contact) and (B,) actions."""

    def __init__(self, width: int = 256) -> None:
        super().__init__()
        self.encoder = PointEncoder(7)
        self.head = nn.Sequential(nn.Linear(128 + N_ACTIONS, width), nn.ReLU(), nn.Linear(width, width), nn.ReLU(),
                                  nn.Linear(width, GRASP_DIM))
        self.register_buffer("mean", torch.zeros(GRASP_DIM))
        self.register_buffer("std", torch.ones(GRASP_DIM))

    def forward(self, feats: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        _, g = self.encoder(feats)
        return self.head(torch.cat([g, one_hot(actions)], 1)) * self.std + self.mean

    def loss(self, x0: torch.Tensor, feats: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return (((self(feats, actions) - x0) / self.std) ** 2).mean()
