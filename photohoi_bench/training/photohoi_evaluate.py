"""Held-out figures of several weights files on one dataset's validation split.

Each model card reports its weights on the validation grasps of its own training set; to compare
versions trained on different sets, this scores them all on the same held-out grasps::

    python -m photohoi_bench.training.photohoi_evaluate --data out/grasps-v2 photohoi-v1 photohoi-v2 photohoi-v3

A weights argument is a registered method id (its shipped weights) or a path to an NPZ. The
figures are :func:`training.validation_figures` (contact BCE / AP / top-k IoU of the contact
prior's mode, the grasp prior's articulation, keypoint and wrist errors) of the first 512 held-out
grasps in dataset order.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from photohoi_bench.training.photohoi_data import TrainingSet, load_training_set
from photohoi_bench.training.photohoi import TrainConfig, load_weights, validation_figures

__all__ = ["compare_weights", "main"]


def _weights_path(ref: str) -> Path:
    if ref.endswith(".npz"):
        return Path(ref)
    from photohoi_bench.methods.registry import METHODS

    return Path(METHODS.get(ref)().weights)


def compare_weights(data: TrainingSet, weights: dict[str, Path], config: TrainConfig | None = None) -> dict[str, dict]:
    """{name: validation figures} of each weights file on ``data``'s held-out grasps (``config``
    default: ``TrainConfig()``)."""
    config = config if config is not None else TrainConfig()
    from photohoi_bench.hand import default_rig

    rig = default_rig()
    out = {}
    for name, path in weights.items():
        contact, grasp, _ = load_weights(path)
        out[name] = validation_figures(rig, contact, grasp, data, config, True)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("weights", nargs="+", help="registered method ids or weights NPZ paths")
    p.add_argument("--data", required=True, help="dataset folder (`photohoi-bench data generate`)")
    p.add_argument("--max-shapes", type=int, default=None, help="the dataset's first N shapes only")
    args = p.parse_args(argv)
    data = load_training_set(args.data, max_shapes=args.max_shapes)
    figures = compare_weights(data, {w: _weights_path(w) for w in args.weights})
    sys.stdout.write(json.dumps(figures, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
