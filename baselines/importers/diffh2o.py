"""DiffH2O (facebookresearch/diffh2o, ``sample/generate.py``): ``results_{split}_{set}.npy``.

Facts (``../shared/reference/peers.md``): a dict with ``motion, text, lengths, ...``;
``motion[i][0]`` is ``[T, 117]``: ``[0:3]`` / ``[3:6]`` left / right wrist-joint position (MANO
``transl`` = position - J0 of the zero pose, so the position IS the wrist), ``[6:30]`` /
``[36:60]`` 24 PCA coefficients (MANO ``use_pca=True, ncomps=24, flat_hand_mean=True``: decoding
needs the licensed ``hands_components``), ``[30:36]`` / ``[60:66]`` global 6D, ``[-9:-6]`` object
translation, ``[-6:]`` object 6D applied as ``v @ R``. The 6D is pytorch3d's (first two rows).
Evaluated at 20 fps (kept; ``--option fps=30`` resamples). Sequence names ending in ``_m`` are
mirrored (GRAB's left/right mirror augmentation).

The file is a pickled dict (``np.save`` of a dict): it is read with ``allow_pickle=True``; only
read files you trust.

Mirrored samples (name ends in ``_m``, or ``--option mirrored=true``): by default
(``unmirror=true``) the world is reflected back across x = 0 (``diag(-1, 1, 1)``), the object's
pose conjugated by the reflection and the chosen hand becomes the other side's rig
(``hand.mirror_params``), so the object is not a mirror image; ``unmirror=false`` keeps the
mirrored world.

Options: ``sample=i`` (default 0), ``hand=auto|right|left`` (in the file's labels, before
un-mirroring), ``mirrored=true|false`` (override the name), ``unmirror``, ``fit``, ``fps``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand import make_params, mirror_params

from baselines.importers.common import PeerMotion, build_result, check_options, load_mano, opt_bool, opt_int
from baselines.importers.contract import ImportResult, SequenceImporter
from baselines.importers.mano import mano_hand_to_rig, mano_required, pca_to_full_pose, pick_model, rot6d_rows_to_matrix
from baselines.importers.text2hoi import _choose_hand

FORMAT = "diffh2o-npy-v1"
FPS = 20.0
WIDTH = 117
_SLICES = {"left": (slice(0, 3), slice(6, 30), slice(30, 36)), "right": (slice(3, 6), slice(36, 60), slice(60, 66))}
_NAME_KEYS = ("seq_names", "names", "seq_name", "name")
MIRROR = np.diag([-1.0, 1.0, 1.0])


def _sample_name(data: dict, i: int) -> str | None:
    for k in _NAME_KEYS:
        if k in data:
            v = data[k]
            if isinstance(v, str):
                return v
            try:
                return str(v[i])
            except (IndexError, TypeError, KeyError):
                return None
    return None


class DiffH2OImporter(SequenceImporter):
    name = FORMAT
    peer = "DiffH2O"
    description = "results_*.npy dict with motion [T, 117]"
    needs_mano = "always (24 PCA coefficients per hand)"
    options = {"sample": "index into motion (default 0)", "hand": "auto | right | left",
               "mirrored": "true | false (default: name ends in _m)", "unmirror": "true (default) | false",
               "fit": "angles | keypoints", "fps": "resample to this rate (default: keep 20)"}

    def read(self, path, *, scene, object_instance=None, instruction=None, mano_model=None, options=None) -> ImportResult:
        options = check_options(FORMAT, options, self.options)
        path = Path(path)
        try:
            raw = np.load(path, allow_pickle=True)  # a pickled dict, as DiffH2O writes it
        except FileNotFoundError:
            raise SchemaError(f"{path}: file not found") from None
        except (ValueError, OSError) as exc:
            raise SchemaError(f"{path}: not a readable .npy ({exc})") from exc
        data = raw.item() if isinstance(raw, np.ndarray) and raw.dtype == object and raw.shape == () else raw
        if not isinstance(data, dict):
            raise SchemaError(f"{path}: expected a dict with 'motion', 'text', 'lengths' (DiffH2O results_*.npy)")
        if "motion" not in data:
            raise SchemaError(f"{path}: missing key 'motion' (keys: {sorted(data)})")
        i = opt_int(options, "sample", 0)
        try:
            m = np.asarray(data["motion"][i][0], np.float64)
        except (IndexError, TypeError) as exc:
            raise SchemaError(f"{path}: motion[{i}][0] not found ({exc})") from exc
        if m.ndim == 2 and m.shape[0] == WIDTH and m.shape[1] != WIDTH:
            m = m.T  # (117, T) as MDM-style samplers store it
        if m.ndim != 2 or m.shape[1] != WIDTH:
            raise SchemaError(f"{path}: motion[{i}][0] must be [T, {WIDTH}], got {m.shape}")
        if "lengths" in data:
            m = m[: int(np.asarray(data["lengths"]).reshape(-1)[i])]
        t = len(m)
        name = _sample_name(data, i)
        mirrored = opt_bool(options, "mirrored", bool(name and str(name).endswith("_m")))
        unmirror = opt_bool(options, "unmirror", True)
        # object: v @ R + t with pytorch3d rows -> column R = rows^T
        orot = np.swapaxes(rot6d_rows_to_matrix(m[:, -6:]), -1, -2)
        opos = m[:, -9:-6]
        side = _choose_hand(FORMAT, options, {s: m[:, sl[0]] for s, sl in _SLICES.items()}, opos)
        sp, spca, sg = _SLICES[side]
        model_path = pick_model(mano_model, side)
        if model_path is None:
            raise mano_required(FORMAT, f"the 24 PCA coefficients of the {side} hand ({path})")
        model = load_mano(model_path, FORMAT)
        hp = pca_to_full_pose(m[:, spca], model, fmt=FORMAT, flat_hand_mean=True)
        go = rot.matrix_to_axis_angle(rot6d_rows_to_matrix(m[:, sg]))
        go_r, hp_r, wrist, err, figs, notes = mano_hand_to_rig(FORMAT, side, go, hp, m[:, sp], model, fit=options.get("fit", "angles"))
        notes = list(notes) + [f"sample {i}" + (f" ({name})" if name else "") + f", {side} hand, {FPS:g} fps"]
        if mirrored and unmirror:
            p = mirror_params(make_params(hp_r, go_r, wrist))
            go_r, hp_r, wrist = p.global_orient, p.hand_pose, p.transl
            orot = MIRROR @ orot @ MIRROR
            opos = opos @ MIRROR
            side = "left" if side == "right" else "right"
            notes.append(f"mirrored sample: world reflected back across x = 0, imported as a {side} hand")
        elif mirrored:
            notes.append("mirrored sample kept mirrored (unmirror=false)")
        motion = PeerMotion(go_r, hp_r, wrist, orot, opos, side, FPS, fit_error_mm=err,
                            figures={**figs, "mirrored": float(mirrored), "source_frames": float(t)}, notes=tuple(notes))
        return build_result(FORMAT, motion, scene=scene, object_instance=object_instance, instruction=instruction,
                            options=options, source=str(path))
