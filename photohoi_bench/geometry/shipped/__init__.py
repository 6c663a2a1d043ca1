"""CoACD hulls shipped with the package (``<key>.npz``, see geometry.convex and docs/caches.md).

Regenerate with ``python -m photohoi_bench.protocol.warmup --ship``.
"""
