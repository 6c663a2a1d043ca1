"""Where and when a result came from: the git commit of the code that made it, UTC timestamps
(runs, datasets)."""

from __future__ import annotations

import subprocess
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["REPO_ROOT", "git_commit", "utc_now"]

REPO_ROOT = Path(__file__).resolve().parents[2]
GIT_TIMEOUT_S = 10.0


def git_commit(root: Path = REPO_ROOT) -> str | None:
    """HEAD's commit, ``+dirty`` when the working tree has changes; None outside a git checkout."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                              timeout=GIT_TIMEOUT_S, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root, capture_output=True,
                               text=True, timeout=GIT_TIMEOUT_S, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "")


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")
