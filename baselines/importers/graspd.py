"""Grasp'D (dylanturpin/graspd): ``outputs/{exp}.npy``, one static grasp.

Facts (``../shared/reference/peers.md``): a dict ``(result, obj_config, name)``;
``result["final_mano_q"]`` = 3 global axis-angle + 44 PCA coefficients (flat hand mean: decoding
needs the licensed ``hands_components``), ``result["final_joint_q"]`` = the hand's free root joint
xyz + quaternion (x, y, z, w). Units are scaled: YCB objects x 10 x ``obj_config["rescale"]``,
MANO x 2.

Reading: the MANO hand (global axis-angle, zero transl, wrist at J0) is scaled by the MANO factor
s_h (default 2) and placed by the free joint: ``x = R_q (s_h m(x)) + p``; so the global rotation is
``R_q R_aa`` and the wrist ``R_q s_h J0 + p``. Everything is divided by s_h (the hand at its true
size, metres); the object sits at the origin with the identity pose, at ``10 rescale / s_h`` times
its true size (reported as ``object_scale_vs_hand``; the scene instance keeps its own size).
The grasp becomes a sequence with the static-grasp timeline (:mod:`baselines.importers.common`).

The file is a pickled dict: read with ``allow_pickle=True``; only read files you trust.
Options: ``mano_scale`` (default 2), ``object_scale`` (default 10 x rescale), ``side`` (right),
``fit``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot

from baselines.importers.common import PeerMotion, build_result, check_options, load_mano, opt_float
from baselines.importers.contract import ImportResult, SequenceImporter
from baselines.importers.mano import mano_hand_to_rig, mano_required, mano_rest_joints, pca_to_full_pose, pick_model

FORMAT = "graspd-npy-v1"
MANO_SCALE = 2.0
YCB_SCALE = 10.0


class GraspDImporter(SequenceImporter):
    name = FORMAT
    peer = "Grasp'D"
    description = "outputs/{exp}.npy: final_mano_q (3 + 44 PCA), final_joint_q (xyz + quat xyzw)"
    needs_mano = "always (44 PCA coefficients)"
    options = {"mano_scale": "hand unit scale (default 2)", "object_scale": "object unit scale (default 10 x rescale)",
               "side": "right (default) | left", "fit": "angles | keypoints"}

    def read(self, path, *, scene, object_instance=None, instruction=None, mano_model=None, options=None) -> ImportResult:
        options = check_options(FORMAT, options, self.options)
        path = Path(path)
        try:
            raw = np.load(path, allow_pickle=True)
        except FileNotFoundError:
            raise SchemaError(f"{path}: file not found") from None
        except (ValueError, OSError) as exc:
            raise SchemaError(f"{path}: not a readable .npy ({exc})") from exc
        data = raw.item() if isinstance(raw, np.ndarray) and raw.dtype == object and raw.shape == () else raw
        if not isinstance(data, dict) or "result" not in data:
            raise SchemaError(f"{path}: expected a dict with 'result', 'obj_config', 'name' (Grasp'D outputs/{{exp}}.npy)")
        res = data["result"]
        for k in ("final_mano_q", "final_joint_q"):
            if k not in res:
                raise SchemaError(f"{path}: result is missing {k!r} (keys: {sorted(res)})")
        q = np.asarray(res["final_mano_q"], np.float64).reshape(-1)
        jq = np.asarray(res["final_joint_q"], np.float64).reshape(-1)
        if q.shape != (47,):
            raise SchemaError(f"{path}: result['final_mano_q'] must have 47 values (3 global + 44 PCA), got {q.shape}")
        if jq.shape[0] < 7:
            raise SchemaError(f"{path}: result['final_joint_q'] must start with xyz + quaternion xyzw (7 values), got {jq.shape}")
        side = options.get("side", "right")
        model_path = pick_model(mano_model, side)
        if model_path is None:
            raise mano_required(FORMAT, f"the 44 PCA coefficients of final_mano_q ({path})")
        model = load_mano(model_path, FORMAT)
        cfg = data.get("obj_config") or {}
        rescale = float(cfg.get("rescale", 1.0)) if isinstance(cfg, dict) else 1.0
        s_h = opt_float(options, "mano_scale", MANO_SCALE)
        s_o = opt_float(options, "object_scale", YCB_SCALE * rescale)
        qx, qy, qz, qw = jq[3:7]
        r_q = rot.quat_to_matrix(np.array([qw, qx, qy, qz]) / np.linalg.norm(jq[3:7]))
        r_g = r_q @ rot.axis_angle_to_matrix(q[:3])
        wrist = (r_q @ (s_h * mano_rest_joints(model)[0]) + jq[:3]) / s_h
        hp = pca_to_full_pose(q[None, 3:], model, fmt=FORMAT, flat_hand_mean=True)
        go_r, hp_r, wrist_r, err, figs, notes = mano_hand_to_rig(FORMAT, side, rot.matrix_to_axis_angle(r_g)[None], hp, wrist[None],
                                                                 model, fit=options.get("fit", "angles"))
        ratio = s_o / s_h
        notes = list(notes) + [f"units: hand / {s_h:g}; object at origin, {ratio:.3g} x its true size in these units"]
        if abs(ratio - 1.0) > 1e-6:
            notes.append("the Grasp'D object is not at true size relative to the hand (object_scale_vs_hand != 1)")
        motion = PeerMotion(go_r, hp_r, wrist_r, np.eye(3)[None], np.zeros((1, 3)), side, 30.0, static=True, fit_error_mm=err,
                            figures={**figs, "object_scale_vs_hand": ratio}, notes=tuple(notes))
        return build_result(FORMAT, motion, scene=scene, object_instance=object_instance, instruction=instruction,
                            options=options, source=str(path))
