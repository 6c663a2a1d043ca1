"""The colour words that scenes and instructions use, as RGBA in [0, 1] (rendering and parsing share them)."""

from __future__ import annotations

NAMED_COLORS: dict[str, tuple[float, float, float, float]] = {
    "red": (0.80, 0.12, 0.12, 1.0),
    "green": (0.20, 0.62, 0.25, 1.0),
    "blue": (0.15, 0.32, 0.80, 1.0),
    "yellow": (0.95, 0.82, 0.20, 1.0),
    "orange": (0.95, 0.50, 0.10, 1.0),
    "white": (0.92, 0.92, 0.90, 1.0),
    "black": (0.10, 0.10, 0.10, 1.0),
    "grey": (0.55, 0.55, 0.57, 1.0),
    "brown": (0.50, 0.32, 0.18, 1.0),
    "pink": (0.92, 0.55, 0.68, 1.0),
    "purple": (0.50, 0.25, 0.65, 1.0),
    "silver": (0.75, 0.76, 0.78, 1.0),
}
