"""Test-wide settings: headless rendering and no analytics, set before anything imports mujoco."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("RERUN_ANALYTICS", "false")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

# The shared YCB scans live beside the repository (../shared/data/ycb); they are never copied in.
SHARED_DIR = Path(os.environ["PHOTOHOI_SHARED_DIR"]) if os.environ.get("PHOTOHOI_SHARED_DIR") else Path(__file__).resolve().parents[1].parent / "shared"
YCB_DIR = SHARED_DIR / "data" / "ycb"


@pytest.fixture
def ycb_dir() -> Path:
    """The YCB folder; skips the test (with the path in the reason) when it is absent."""
    if not YCB_DIR.is_dir():
        pytest.skip(f"YCB meshes not found at {YCB_DIR} (set PHOTOHOI_SHARED_DIR)")
    return YCB_DIR
HUMAN_GRASPS_DIR = SHARED_DIR / "data" / "human-grasps"


@pytest.fixture
def human_grasps_dir() -> Path:
    """The DexYCB human-grasp labels with their meshes; skips (path in the reason) when absent."""
    if not (HUMAN_GRASPS_DIR / "dexycb-train.npz").is_file():
        pytest.skip(f"human grasps not found at {HUMAN_GRASPS_DIR} (set PHOTOHOI_SHARED_DIR)")
    return HUMAN_GRASPS_DIR
