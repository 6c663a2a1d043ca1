"""GraspTTA (hwjiang1510/GraspTTA): ``obj_id_*.json``, static grasps.

Facts (``../shared/reference/peers.md``; GraspTTA ``vis_diverse_grasp.py``): keys
``recon_params`` (N grasps, each ``[1, 61]`` or ``[61]``: betas 0:10, global axis-angle 10:13, 45
PCA 13:58, transl 58:61; smplx-style MANO with ``use_pca=True``, 45 components,
``flat_hand_mean=True``: decoding needs the licensed ``hands_components``), ``R_list`` (per grasp
the object's pose ``[R | t]`` (3 x 4 or 4 x 4) in the grasp's frame: x = R x_obj + t),
``trans_list``, ``r_list``. GraspTTA applies a ``diag(1, -1, -1)`` frame flip to hand and object
before evaluating; a flip of both is a rotation of the whole scene and does not change the
placed sequence (``--option flip=true`` applies it, for completeness).

The wrist is ``J0(betas) + transl``. The hand is converted joint by joint (betas change MANO's
bone lengths, not its angles; the rig keeps its own size; the rig-vs-MANO keypoint difference is
reported). The grasp becomes a sequence with the static-grasp timeline.
Options: ``grasp=i`` (default 0), ``flip``, ``fit``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.geometry import rotations as rot

from baselines.importers.common import PeerMotion, build_result, check_options, load_mano, opt_bool, opt_int
from baselines.importers.contract import ImportResult, SequenceImporter
from baselines.importers.mano import mano_hand_to_rig, mano_required, mano_rest_joints, pca_to_full_pose, pick_model

FORMAT = "grasptta-json-v1"
FLIP = np.diag([1.0, -1.0, -1.0])


class GraspTTAImporter(SequenceImporter):
    name = FORMAT
    peer = "GraspTTA"
    description = "obj_id_*.json: recon_params N x 61 + R_list object poses"
    needs_mano = "always (45 PCA coefficients)"
    options = {"grasp": "index into recon_params (default 0)", "flip": "apply diag(1,-1,-1) to hand and object",
               "fit": "angles | keypoints"}

    def read(self, path, *, scene, object_instance=None, instruction=None, mano_model=None, options=None) -> ImportResult:
        options = check_options(FORMAT, options, self.options)
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise SchemaError(f"{path}: file not found") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise SchemaError(f"{path}: not valid JSON ({exc})") from exc
        if not isinstance(data, dict) or "recon_params" not in data:
            raise SchemaError(f"{path}: missing key 'recon_params' (GraspTTA obj_id_*.json)")
        k = opt_int(options, "grasp", 0)
        try:
            p = np.asarray(data["recon_params"][k], np.float64).reshape(-1)
        except (IndexError, TypeError, ValueError) as exc:
            raise SchemaError(f"{path}: recon_params[{k}] not found ({exc})") from exc
        if p.shape != (61,):
            raise SchemaError(f"{path}: recon_params[{k}] must have 61 values (betas 10, global 3, PCA 45, transl 3), got {p.size}")
        if "R_list" in data:
            try:
                m = np.asarray(data["R_list"][k], np.float64)
            except (IndexError, TypeError, ValueError) as exc:
                raise SchemaError(f"{path}: R_list[{k}] not found ({exc})") from exc
            if m.shape not in ((3, 4), (4, 4)):
                raise SchemaError(f"{path}: R_list[{k}] must be a 3 x 4 or 4 x 4 [R | t], got {m.shape}")
            r_o, t_o = m[:3, :3], m[:3, 3]
            notes = []
        else:
            r_o, t_o = np.eye(3), np.zeros(3)
            notes = ["no R_list: the hand is taken in the object's canonical frame"]
        model_path = pick_model(mano_model, "right")
        if model_path is None:
            raise mano_required(FORMAT, f"the 45 PCA coefficients of recon_params ({path})")
        model = load_mano(model_path, FORMAT)
        betas, go, pca, tr = p[:10], p[10:13], p[13:58], p[58:61]
        hp = pca_to_full_pose(pca[None], model, fmt=FORMAT, flat_hand_mean=True)
        wrist = tr + mano_rest_joints(model, betas)[0]
        g = rot.axis_angle_to_matrix(go)
        if opt_bool(options, "flip", False):
            g, wrist, r_o, t_o = FLIP @ g, FLIP @ wrist, FLIP @ r_o, FLIP @ t_o
            notes.append("diag(1,-1,-1) flip applied to hand and object (no effect on the placed sequence)")
        go_r, hp_r, wrist_r, err, figs, n2 = mano_hand_to_rig(FORMAT, "right", rot.matrix_to_axis_angle(g)[None], hp, wrist[None],
                                                              model, betas=betas, fit=options.get("fit", "angles"))
        motion = PeerMotion(go_r, hp_r, wrist_r, r_o[None], t_o[None], "right", 30.0, static=True, fit_error_mm=err,
                            figures={**figs, "grasps_in_file": float(len(data["recon_params"])),
                                     "betas_norm": float(np.linalg.norm(betas))}, notes=tuple(notes + n2 + [f"grasp {k}"]))
        return build_result(FORMAT, motion, scene=scene, object_instance=object_instance, instruction=instruction,
                            options=options, source=str(path))
