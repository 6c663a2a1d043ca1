"""The registry of metrics: each entry declares its unit and whether higher is better."""

from __future__ import annotations

from photohoi_bench.core.registry import Registry

METRICS: Registry = Registry("metric")
