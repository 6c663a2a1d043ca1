"""The import-adapter contract: a peer method's native output file -> an HOISequence.

An importer reads one file (or folder) in a published method's own layout (see
``../shared/reference/peers.md``), converts its frame, unit and mean-pose conventions, turns the
MANO hand into the project's rig (``photohoi_bench.hand``) and places the interaction into a
protocol scene, so that ``photohoi-bench replay`` / ``run`` judge it like any method's output.

Importers never consult the judge (no ``sim/``, no task measures of ``metrics/``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from photohoi_bench.core.types import HOISequence, Scene


@dataclass(frozen=True)
class ImportResult:
    """What an importer produced.

    sequence: the HOISequence on the project's rig, in the scene's world frame.
    fit_error_mm: named fit/conversion figures in millimetres (e.g. ``keypoint_mean``,
        ``keypoint_max``, ``surface_mean``); empty when the conversion is exact (axis-angle
        transferred joint by joint), NaN-free.
    figures: other named numbers (frame counts, fps, limit violations in degrees, ...).
    notes: human-readable remarks on conventions applied and assumptions made.
    """

    sequence: HOISequence
    fit_error_mm: dict[str, float] = field(default_factory=dict)
    figures: dict[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"fit_error_mm": dict(self.fit_error_mm), "figures": dict(self.figures), "notes": list(self.notes),
                "num_frames": int(self.sequence.num_frames), "fps": float(self.sequence.hand.fps),
                "side": self.sequence.hand.side, "method": self.sequence.method,
                "phases": [[p.name, int(p.start), int(p.end)] for p in self.sequence.phases]}


class SequenceImporter(ABC):
    """Reads one peer format. Subclasses set ``name`` (versioned registry id), ``peer``,
    ``needs_mano`` ("never" | "always" | a short condition) and ``options`` (option -> help)."""

    name: str = "importer"
    peer: str = ""
    description: str = ""
    needs_mano: str = "never"
    options: dict[str, str] = {}

    @abstractmethod
    def read(self, path: str | Path, *, scene: Scene, object_instance: str | None = None,
             instruction: str | None = None, mano_model: str | Path | None = None,
             options: dict[str, str] | None = None) -> ImportResult:
        """Read ``path`` and return the sequence placed in ``scene``.

        object_instance: the scene instance that is the interaction object (inferred from the
            instruction or the scene when None). instruction: free text parsed against the scene
            (else the scene's instruction for that object, else a pick-up). mano_model: the
            user's own MANO pickle (``MANO_RIGHT.pkl`` / ``MANO_LEFT.pkl``), needed to decode PCA
            poses. options: format-specific ``key -> value`` strings (``self.options``).
        """
