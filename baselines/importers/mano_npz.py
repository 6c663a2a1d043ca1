"""``mano-aa-npz-v1``: a plain MANO axis-angle sequence in an NPZ (read without pickles).

Keys (arrays; T frames):

- ``global_orient`` (T, 3) axis-angle; ``hand_pose`` (T, 45) axis-angle of joints 1-15 in MANO
  order (or (T, n < 45) PCA coefficients: needs ``--mano-model``); ``transl`` (T, 3) metres.
- optional ``object_rotation`` (T, 3, 3) (or ``object_quat_wxyz`` (T, 4)) and
  ``object_translation`` (T, 3): the object-to-world pose (x_world = R x + t); absent: the hand
  is given in the object's canonical frame (object at the identity, still).
- optional scalars ``fps`` (default 30), ``side`` ("right" | "left", default right),
  ``transl_kind`` ("wrist": ``transl`` is the wrist joint position, the default; "mano": MANO's
  ``transl`` so the wrist is ``transl + J0``, which needs ``--mano-model`` or a ``j0`` (3,) key),
  ``flat_hand_mean`` (default true; false adds the model's ``hands_mean``: needs ``--mano-model``).
- Frames: MANO's template axes (fingers -x, thumb +z), turned into the rig's and rest-aligned
  (``baselines.importers.mano``); the imported sequence carries the rig shape of MANO's hand
  (``HandSequence.shape``), so the rig reproduces MANO's skeleton.
- A single frame (T = 1) is a static grasp: it gets the static-grasp timeline of
  :mod:`baselines.importers.common`.

Options: ``fit=angles|keypoints``, ``fps=F`` (resample), ``object_offset=x,y,z``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot

from baselines.importers.common import PeerMotion, build_result, check_options, load_mano
from baselines.importers.contract import ImportResult, SequenceImporter
from baselines.importers.mano import mano_hand_to_rig, mano_rest_joints, pca_to_full_pose, pick_model

FORMAT = "mano-aa-npz-v1"


class ManoAxisAngleImporter(SequenceImporter):
    name = FORMAT
    peer = "plain MANO"
    description = "NPZ with global_orient, hand_pose, transl [+ object pose]"
    needs_mano = "only for PCA poses, transl_kind=mano without j0, flat_hand_mean=false"
    options = {"fit": "angles (default) | keypoints (IK to MANO keypoints; needs --mano-model)",
               "fps": "resample to this rate"}

    def read(self, path, *, scene, object_instance=None, instruction=None, mano_model=None, options=None) -> ImportResult:
        options = check_options(FORMAT, options, self.options)
        path = Path(path)
        try:
            data = dict(np.load(path, allow_pickle=False))
        except FileNotFoundError:
            raise SchemaError(f"{path}: file not found") from None
        except (ValueError, OSError) as exc:
            raise SchemaError(f"{path}: not a readable NPZ ({exc})") from exc
        missing = [k for k in ("global_orient", "hand_pose", "transl") if k not in data]
        if missing:
            raise SchemaError(f"{path}: missing keys {missing} ({FORMAT} needs global_orient (T,3), hand_pose (T,45), transl (T,3))")
        go = np.asarray(data["global_orient"], np.float64)
        hp = np.asarray(data["hand_pose"], np.float64)
        tr = np.asarray(data["transl"], np.float64)
        if go.ndim == 1:
            go, hp, tr = go[None], hp[None], tr[None]
        t = len(go)
        for k, a, w in (("global_orient", go, 3), ("transl", tr, 3)):
            if a.shape != (t, w):
                raise SchemaError(f"{path}: {k} must have shape ({t}, {w}), got {a.shape}")
        if hp.ndim != 2 or hp.shape[0] != t or not 1 <= hp.shape[1] <= 45:
            raise SchemaError(f"{path}: hand_pose must have shape ({t}, 45) (or ({t}, n) PCA), got {hp.shape}")
        side = str(data.get("side", "right"))
        if side not in ("right", "left"):
            raise SchemaError(f"{path}: side must be 'right' or 'left', got {side!r}")
        fps = float(data.get("fps", 30.0))
        model = load_mano(pick_model(mano_model, side), FORMAT)
        flat = bool(data.get("flat_hand_mean", True))
        notes = []
        if hp.shape[1] < 45:
            hp = pca_to_full_pose(hp, model, fmt=f"{FORMAT} ({path})", flat_hand_mean=flat)
        elif not flat:
            if model is None:
                raise SchemaError(f"{path}: flat_hand_mean is false: adding MANO's hands_mean needs --mano-model")
            hp = hp + model.hands_mean
        kind = str(data.get("transl_kind", "wrist"))
        if kind == "mano":
            if "j0" in data:
                j0 = np.asarray(data["j0"], np.float64).reshape(3)
            elif model is not None:
                j0 = mano_rest_joints(model)[0]
            else:
                raise SchemaError(f"{path}: transl_kind 'mano' (wrist = transl + J0) needs a j0 key or --mano-model")
            wrist = tr + j0
            notes.append("transl is MANO's: wrist = transl + J0")
        elif kind == "wrist":
            wrist = tr
        else:
            raise SchemaError(f"{path}: transl_kind must be 'wrist' or 'mano', got {kind!r}")
        if "object_rotation" in data:
            orot = np.asarray(data["object_rotation"], np.float64)
        elif "object_quat_wxyz" in data:
            orot = rot.quat_to_matrix(np.asarray(data["object_quat_wxyz"], np.float64))
        else:
            orot = np.repeat(np.eye(3)[None], t, 0)
            notes.append("no object pose: the hand is taken in the object's canonical frame")
        opos = np.asarray(data.get("object_translation", np.zeros((t, 3))), np.float64)
        if orot.shape != (t, 3, 3) or opos.shape != (t, 3):
            raise SchemaError(f"{path}: object_rotation must be ({t}, 3, 3) and object_translation ({t}, 3), "
                              f"got {orot.shape} and {opos.shape}")
        go_r, hp_r, wrist_r, err, figs, n2, shape = mano_hand_to_rig(FORMAT, side, go, hp, wrist, model,
                                                                     fit=options.get("fit", "angles"), return_shape=True)
        motion = PeerMotion(go_r, hp_r, wrist_r, orot, opos, side, fps, static=t == 1, fit_error_mm=err, figures=figs,
                            notes=tuple(notes + n2), shape=shape)
        return build_result(FORMAT, motion, scene=scene, object_instance=object_instance, instruction=instruction,
                            options=options, source=str(path))
