"""The registry of methods under test (PhotoHOI, its ablations, baseline re-implementations).

Entries are lazy ``"module:attr"`` strings so that listing methods imports no model code.
Later issues register ``photohoi-v1`` and the ablations here; ``baselines/`` registers its own.
"""

from __future__ import annotations

from photohoi_bench.core.registry import Registry

METHODS: Registry = Registry("method")
