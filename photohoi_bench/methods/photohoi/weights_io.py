"""Reading and writing PhotoHOI's weights files (one NPZ of float32 arrays and a JSON ``meta``).

The method needs only :func:`load_weights`; :func:`save_weights` is here beside it so that the
format lives in one place. Training (``photohoi_bench.training.photohoi``, which reads datasets
and so may not live in ``methods/``) writes the files and their model cards.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from photohoi_bench.methods.photohoi.networks import ContactCVAE, GraspCVAE, NetConfig

__all__ = ["WEIGHTS_FORMAT", "load_weights", "model_card_path", "save_weights"]

WEIGHTS_FORMAT = "photohoi-weights/v1"


def save_weights(path: str | Path, contact: ContactCVAE, grasp: GraspCVAE, net_config: NetConfig, meta: dict) -> None:
    """One NPZ (float32 arrays, no pickles): ``contact/<param>``, ``grasp/<param>``, ``meta`` JSON."""
    arrays = {f"contact/{k}": v.detach().cpu().numpy().astype(np.float32) for k, v in contact.state_dict().items()}
    arrays.update({f"grasp/{k}": v.detach().cpu().numpy().astype(np.float32) for k, v in grasp.state_dict().items()})
    arrays["meta"] = np.array(json.dumps({"format": WEIGHTS_FORMAT, "net": net_config.to_dict(), **meta}, sort_keys=True))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)


def load_weights(path: str | Path) -> tuple[ContactCVAE, GraspCVAE, dict]:
    """The networks (eval mode) and the meta of a weights file written by :func:`save_weights`."""
    from photohoi_bench.core.errors import SchemaError

    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        if meta.get("format") != WEIGHTS_FORMAT:
            raise SchemaError(f"{path}: not a {WEIGHTS_FORMAT} file (format {meta.get('format')!r})")
        net = NetConfig(**meta["net"])
        contact, grasp = ContactCVAE(net), GraspCVAE(net)
        for prefix, model in (("contact/", contact), ("grasp/", grasp)):
            state = {k[len(prefix):]: torch.from_numpy(np.array(z[k])) for k in z.files if k.startswith(prefix)}
            model.load_state_dict(state)
            model.eval()
    return contact, grasp, meta


def model_card_path(weights_path: str | Path) -> Path:
    """Where the model card of a weights file lives: beside it, ``<stem>.md``."""
    return Path(weights_path).with_suffix(".md")
