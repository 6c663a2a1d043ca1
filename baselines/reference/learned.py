"""Loading of the shipped weights of the learned reference baselines (lazily, once per process)."""

from __future__ import annotations

import functools
from pathlib import Path

import torch

from photohoi_bench.methods.contract import SynthesisError

from baselines.reference.common import WEIGHTS_DIR, load_state
from baselines.reference.models import ContactNet, GraspDiffusion, HandRegressor

__all__ = ["load_diffusion", "load_text2hoi"]


def _path(name: str, weights_dir: str | None) -> Path:
    p = Path(weights_dir or WEIGHTS_DIR) / f"{name}.npz"
    if not p.exists():
        raise SynthesisError(f"{p}: no trained weights (train them with photohoi_bench.training.baselines.train_baselines "
                             f"or `photohoi-bench train`)")
    return p


@functools.lru_cache(maxsize=8)
def load_diffusion(name: str, extra_channels: int, weights_dir: str | None = None) -> GraspDiffusion:
    """The :class:`GraspDiffusion` saved as ``{name}.npz``."""
    model = GraspDiffusion(extra_channels=extra_channels)
    load_state(model, _path(name, weights_dir))
    return model


@functools.lru_cache(maxsize=4)
def load_text2hoi(weights_dir: str | None = None) -> tuple[ContactNet, HandRegressor]:
    """The contact predictor and the hand regressor saved as ``text2hoi.npz``."""
    state = torch.nn.ModuleDict({"contact": ContactNet(), "regressor": HandRegressor()})
    load_state(state, _path("text2hoi", weights_dir))
    return state["contact"], state["regressor"]
