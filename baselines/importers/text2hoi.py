"""Text2HOI (JunukCha/Text2HOI) and OpenHOI (a Text2HOI fork for its diffusion part) outputs.

Facts (``../shared/reference/peers.md``; Text2HOI ``lib/utils/rot.py``, ``lib/utils/proc_output.py``):

- ``demo/demo.py`` writes per-frame OBJ meshes ``.../obj_file/batch{b}_{i}_sample{s}/{object,lhand,rhand}/{frame:03d}.obj``,
  every mesh shifted in x/y by the object's frame-0 centroid (a common shift: it drops out of the
  placement, :mod:`baselines.importers.common`). 30 fps, at most 150 frames. Hands are 778-vertex
  MANO meshes.
- Internally a hand is ``[T, 99]`` = translation (3) + 16 joints x 6D (global first), MANO with
  ``use_pca=False``, ``flat_hand_mean=True``, betas 0; the 6D is ``R[:, :2].reshape(6)`` (the
  first two columns, interleaved by rows), and the mesh is ``MANO(pose) + transl``, so the wrist is
  ``transl + J0``. The object is ``[T, 9]`` = translation + 6D, applied ``R v + t`` (H2O, ARCTIC)
  or ``v @ R + t`` (GRAB; ``--option dataset=grab``).

Layouts read here:

- ``*-obj-v1``: PATH is the sample folder holding ``object/``, ``lhand/``, ``rhand/`` (each
  ``000.obj``, ``001.obj``, ...). The object's motion is the Kabsch fit of each frame's object
  vertices to frame 0's (object frame: frame 0's axes, origin at frame 0's bounding-box centre,
  placed on the scene instance's bounding-box centre). The hand: with ``--mano-model`` the MANO
  joints (J_regressor on the posed mesh) and fingertips -> rig IK; without, the rig is fitted to
  the mesh (:func:`baselines.importers.fit.fit_rig_to_mesh`). Fit errors are reported.
- ``*-npy-v1``: PATH is an ``.npz`` with arrays ``lhand`` and/or ``rhand`` (T, 99) and ``obj``
  (T, 9), or a folder with ``lhand.npy``, ``rhand.npy``, ``obj.npy``. The wrist needs J0: from
  ``--mano-model`` or ``--option j0=x,y,z`` (the zero-pose wrist of the side imported).

Options: ``hand=auto|right|left`` (auto: the hand nearer the object on average; one hand per
sequence), ``dataset=h2o|arctic|grab`` (object rotation convention, npy), ``fps=F``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from photohoi_bench.core.errors import SchemaError

from baselines.importers.common import PeerMotion, build_result, check_options, load_mano, opt_vec3
from baselines.importers.contract import ImportResult, SequenceImporter
from baselines.importers.mano import mano_hand_to_rig, mano_keypoints_from_vertices, mano_rest_joints, pick_model, rot6d_text2hoi_to_matrix
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.hand.ik import kabsch

FPS = 30.0
MAX_FRAMES = 150


def read_obj_vertices(path: Path) -> np.ndarray:
    """(V, 3) vertex positions of an OBJ file ('v' lines only)."""
    verts = []
    try:
        with open(path) as fh:
            for line in fh:
                if line.startswith("v "):
                    verts.append([float(x) for x in line.split()[1:4]])
    except (OSError, ValueError) as exc:
        raise SchemaError(f"{path}: cannot read OBJ vertices ({exc})") from exc
    if not verts:
        raise SchemaError(f"{path}: no vertices")
    return np.asarray(verts, np.float64)


def read_obj_sequence(folder: Path) -> np.ndarray:
    """(T, V, 3) from ``folder/{frame:03d}.obj``."""
    files = sorted((p for p in folder.glob("*.obj") if re.fullmatch(r"\d+", p.stem)), key=lambda p: int(p.stem))
    if not files:
        raise SchemaError(f"{folder}: no per-frame OBJ files (expected 000.obj, 001.obj, ...)")
    if [int(p.stem) for p in files] != list(range(len(files))):
        raise SchemaError(f"{folder}: frame files are not numbered 0..{len(files) - 1} without gaps")
    arrs = [read_obj_vertices(p) for p in files]
    if len({a.shape for a in arrs}) != 1:
        raise SchemaError(f"{folder}: frames have different vertex counts")
    return np.stack(arrs)


def _choose_hand(fmt: str, options: dict, available: dict, object_positions) -> str:
    want = options.get("hand", "auto")
    if want not in ("auto", "right", "left"):
        raise SchemaError(f"--option hand={want}: expected auto, right or left")
    if want != "auto":
        if want not in available:
            raise SchemaError(f"{fmt}: no {want} hand in the input (have: {', '.join(sorted(available)) or 'none'})")
        return want
    if not available:
        raise SchemaError(f"{fmt}: no hand in the input")
    return min(available, key=lambda s: float(np.mean(np.linalg.norm(available[s] - object_positions, axis=-1))))


class Text2HOIObjImporter(SequenceImporter):
    name = "text2hoi-obj-v1"
    peer = "Text2HOI"
    description = "per-frame OBJ meshes object/lhand/rhand/{frame:03d}.obj"
    needs_mano = "optional (with it: J_regressor keypoints + IK; without: mesh fit)"
    options = {"hand": "auto | right | left", "fps": "resample to this rate"}

    def read(self, path, *, scene, object_instance=None, instruction=None, mano_model=None, options=None) -> ImportResult:
        fmt = self.name
        options = check_options(fmt, options, self.options)
        root = Path(path)
        if not root.is_dir():
            raise SchemaError(f"{root}: expected the sample folder holding object/, lhand/, rhand/")
        if not (root / "object").is_dir():
            raise SchemaError(f"{root}: no object/ folder of per-frame OBJ meshes")
        obj = read_obj_sequence(root / "object")
        hands = {s: read_obj_sequence(root / d) for s, d in (("left", "lhand"), ("right", "rhand")) if (root / d).is_dir()}
        for s, v in hands.items():
            if len(v) != len(obj):
                raise SchemaError(f"{root}: {s} hand has {len(v)} frames, the object {len(obj)}")
            if v.shape[1] != 778:
                raise SchemaError(f"{root}: {s} hand meshes have {v.shape[1]} vertices, expected MANO's 778")
        notes = []
        if len(obj) > MAX_FRAMES:
            notes.append(f"{len(obj)} frames: more than Text2HOI's {MAX_FRAMES}")
        # object motion: frame t = R_t frame0 + p_t (same vertex order)
        r, p, _ = kabsch(np.broadcast_to(obj[0], obj.shape), obj)
        c0 = 0.5 * (obj[0].min(0) + obj[0].max(0))
        opos = np.einsum("tij,j->ti", r, c0) + p
        resid = np.linalg.norm(np.einsum("tij,vj->tvi", r, obj[0]) + p[:, None] - obj, axis=-1) * 1e3
        centres = {s: v.mean(1) for s, v in hands.items()}
        side = _choose_hand(fmt, options, centres, opos)
        verts = hands[side]
        model = load_mano(pick_model(mano_model, side), fmt)
        if model is not None:
            from baselines.importers.fit import fit_rig_to_keypoints

            from baselines.importers.mano import mano_rest_points, mano_shape, mano_to_rig_rotation

            prior = mano_shape(mano_to_rig_rotation(model, side)[0], mano_rest_points(model), side)
            go, hp, wrist, err, shape = fit_rig_to_keypoints(side, mano_keypoints_from_vertices(model, verts), fit_shape=True,
                                                             prior_mean=prior, return_shape=True)
            notes.append("hand: MANO joints (J_regressor on the posed mesh) + fingertip vertices -> rig pose and shape fit")
        else:
            from baselines.importers.fit import fit_rig_to_mesh

            go, hp, wrist, err = fit_rig_to_mesh(side, verts)
            shape = None
            notes.append("hand: rig fitted to the MANO mesh (fingertip ids + nearest-neighbour surface; no MANO file)")
        err = {**err, "object_rigid_mean": float(resid.mean())}
        motion = PeerMotion(go, hp, wrist, r, opos, side, FPS, fit_error_mm=err,
                            figures={"hands_in_file": float(len(hands))},
                            notes=tuple(notes + [f"imported the {side} hand of {sorted(hands)}"]), shape=shape)
        # the peer object's origin is its bounding-box centre: put it on the scene instance's
        offset = opt_vec3(options, "object_offset")
        if offset is None:
            options = {**options, "object_offset": ",".join(f"{x:.9g}" for x in _scene_box_centre(scene, object_instance, instruction))}
        return build_result(fmt, motion, scene=scene, object_instance=object_instance, instruction=instruction,
                            options=options, source=str(root))


def _scene_box_centre(scene, object_instance, instruction) -> np.ndarray:
    """Bounding-box centre of the interaction object's canonical mesh (unscaled canonical frame)."""
    from baselines.importers.common import choose_task
    from photohoi_bench.objects import object_geometry

    task, _ = choose_task(scene, object_instance, instruction)
    o = scene.object(task.interaction_object)
    b = object_geometry(o.object_id, o.params).mesh.bounds
    return 0.5 * (b[0] + b[1])


class Text2HOINpyImporter(SequenceImporter):
    name = "text2hoi-npy-v1"
    peer = "Text2HOI"
    description = "[T, 99] hand + [T, 9] object tensors"
    needs_mano = "for J0 (or --option j0=x,y,z)"
    options = {"hand": "auto | right | left", "dataset": "h2o (default) | arctic: R v + t; grab: v @ R + t",
               "j0": "x,y,z zero-pose wrist of the imported side's MANO (instead of --mano-model)",
               "fit": "angles | keypoints", "fps": "resample to this rate"}

    def read(self, path, *, scene, object_instance=None, instruction=None, mano_model=None, options=None) -> ImportResult:
        fmt = self.name
        options = check_options(fmt, options, self.options)
        path = Path(path)
        arrays = {}
        if path.is_dir():
            for k in ("lhand", "rhand", "obj"):
                f = path / f"{k}.npy"
                if f.exists():
                    arrays[k] = np.load(f, allow_pickle=False)
        elif path.exists():
            try:
                arrays = dict(np.load(path, allow_pickle=False))
            except (ValueError, OSError) as exc:
                raise SchemaError(f"{path}: not a readable .npz ({exc})") from exc
        else:
            raise SchemaError(f"{path}: not found")
        if "obj" not in arrays:
            raise SchemaError(f"{path}: missing the object tensor 'obj' (T, 9)")
        o = np.asarray(arrays["obj"], np.float64)
        if o.ndim != 2 or o.shape[1] != 9:
            raise SchemaError(f"{path}: 'obj' must have shape (T, 9) = translation + 6D, got {o.shape}")
        t = len(o)
        hands = {}
        for k, s in (("lhand", "left"), ("rhand", "right")):
            if k in arrays:
                h = np.asarray(arrays[k], np.float64)
                if h.shape != (t, 99):
                    raise SchemaError(f"{path}: '{k}' must have shape ({t}, 99) = transl 3 + 16 x 6D, got {h.shape}")
                hands[s] = h
        if not hands:
            raise SchemaError(f"{path}: no hand tensor ('lhand' or 'rhand', (T, 99))")
        ds = options.get("dataset", "h2o")
        if ds not in ("h2o", "arctic", "grab"):
            raise SchemaError(f"--option dataset={ds}: expected h2o, arctic or grab")
        r = rot6d_text2hoi_to_matrix(o[:, 3:9])
        if ds == "grab":
            r = np.swapaxes(r, -1, -2)  # v @ R + t  ==  R^T v + t
        opos = o[:, :3]
        side = _choose_hand(fmt, options, {s: h[:, :3] for s, h in hands.items()}, opos)
        h = hands[side]
        model = load_mano(pick_model(mano_model, side), fmt)
        j0 = opt_vec3(options, "j0")
        if j0 is None:
            if model is None:
                raise SchemaError(f"{fmt}: the [T, 99] translation is MANO's transl (wrist = transl + J0); J0 needs "
                                  "--mano-model MANO_RIGHT.pkl / MANO_LEFT.pkl or --option j0=x,y,z")
            j0 = mano_rest_joints(model)[0]
        rm = rot6d_text2hoi_to_matrix(h[:, 3:].reshape(t, 16, 6))
        aa = rot.matrix_to_axis_angle(rm)
        go, hp, wrist, err, figs, notes = mano_hand_to_rig(fmt, side, aa[:, 0], aa[:, 1:].reshape(t, 45), h[:, :3] + j0, model,
                                                           fit=options.get("fit", "angles"))
        motion = PeerMotion(go, hp, wrist, r, opos, side, FPS, fit_error_mm=err, figures=figs,
                            notes=tuple(notes + [f"imported the {side} hand; object convention {ds}"]))
        return build_result(fmt, motion, scene=scene, object_instance=object_instance, instruction=instruction,
                            options=options, source=str(path))


class OpenHOIObjImporter(Text2HOIObjImporter):
    name = "openhoi-obj-v1"
    peer = "OpenHOI"


class OpenHOINpyImporter(Text2HOINpyImporter):
    name = "openhoi-npy-v1"
    peer = "OpenHOI"
