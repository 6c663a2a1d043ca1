"""The on-disk cache of derived geometry (convex hulls, SDF grids).

Location: ``$PHOTOHOI_CACHE_DIR`` if set, else ``~/.cache/photohoi-bench``. Entries are keyed by
a content hash of the mesh plus the parameters that produced them, so a stale entry is never
returned for a changed mesh.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

CACHE_ENV_VAR = "PHOTOHOI_CACHE_DIR"


def default_cache_dir() -> Path:
    env = os.environ.get(CACHE_ENV_VAR)
    path = Path(env).expanduser() if env else Path.home() / ".cache" / "photohoi-bench"
    return path


def resolve_cache_dir(cache_dir: str | os.PathLike | None) -> Path:
    """The cache directory to use (created if missing): ``cache_dir`` or the default."""
    path = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path.mkdir(parents=True, exist_ok=True)
    return path


def array_digest(*arrays: np.ndarray) -> str:
    """SHA-256 of arrays' dtype, shape and bytes (order-sensitive)."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def cache_key(content_digest: str, params: dict) -> str:
    """Key of a cache entry: the content digest plus canonical JSON of the parameters."""
    payload = content_digest + json.dumps(params, sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()[:32]
