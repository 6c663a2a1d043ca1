"""Test-wide settings: headless rendering and no analytics, set before anything imports mujoco."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("RERUN_ANALYTICS", "false")
