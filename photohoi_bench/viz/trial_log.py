"""rerun recording of one protocol trial: what the method produced, what the physics did, and the
judge's verdict, on one time line, with a blueprint that shows them side by side.

Entities (all under the recording's root)::

    world                                   view coordinates (right-handed, z up)
    world/scene/...                         table, static scene objects, camera, instructions (log_scene)
    world/hand                              the sequence's hand mesh, every frame (kinematic, planned)
    world/planned/object                    the planned interaction object (ghost mesh + pose per frame)
    world/planned/path                      the planned object path (static line strip)
    world/sim/objects/<instance>            the simulated interaction object and other dynamic objects
    world/sim/object_path, world/sim/wrist_path, world/sim/wrist
    plots/contacts/{hand_object,object_support,hand_other,object_other}   contact points per sample
    plots/force/hand_object                 summed hand-object normal force (N)
    plots/height/{planned,simulated}        the interaction object's height (m)
    log/phases                              a text log line at each phase start
    log/events                              the simulator's events (drop, collision, ...) at their time
    summary                                 Markdown: outcome, failure reason, measures, conditions

Time lines: ``time`` (seconds from the first sequence frame; simulated samples at their time) and
``frame`` (the sequence frame index, ``round(time * fps)``, running on through settling). The
scene objects that the simulator moves are cleared from ``world/scene`` and shown under
``world/sim`` instead. The caller gives finished data; nothing here computes a measure.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from photohoi_bench.core.types import HOISequence, ReplayResult, Scene
from photohoi_bench.viz.colors import object_rgba
from photohoi_bench.viz.preview import TABLE_RGBA
from photohoi_bench.viz.rerun_log import log_camera_and_instructions, new_recording, table_mesh

logger = logging.getLogger(__name__)

__all__ = ["ASSETS_DIR_NAME", "ENTITY", "FRAME_TIMELINE", "TIME_TIMELINE", "hand_keyframes", "hand_wrist_frames",
           "read_assets_pointer", "run_assets_dir", "summary_markdown", "trial_blueprint", "trial_recording_relpath",
           "write_trial_recording"]

TIME_TIMELINE = "time"
FRAME_TIMELINE = "frame"

#: the entity paths of a trial recording (stable: tests and the blueprint use them)
ENTITY = {
    "hand": "world/hand",
    "hand_fingers": "world/hand/fingers",
    "planned_object": "world/planned/object",
    "planned_path": "world/planned/path",
    "sim_objects": "world/sim/objects",
    "sim_object_path": "world/sim/object_path",
    "sim_wrist_path": "world/sim/wrist_path",
    "sim_wrist": "world/sim/wrist",
    "contacts": "plots/contacts",
    "force": "plots/force",
    "height": "plots/height",
    "phases": "log/phases",
    "events": "log/events",
    "summary": "summary",
    "assets": "assets",
}
#: the folder of a run's shared meshes, beside its ``trials`` folder
ASSETS_DIR_NAME = "assets"
#: the run's trial blueprint, in its assets folder
BLUEPRINT_FILE_NAME = "trial.rbl"
#: the run folder's subfolder that holds the trials' artefacts (protocol.worker.trial_stem)
TRIALS_DIR_NAME = "trials"

HAND_RGBA8 = [217, 178, 153, 255]
PLANNED_RGBA8 = [60, 160, 255, 90]
PLANNED_PATH_RGBA8 = [40, 160, 255, 255]
SIM_PATH_RGBA8 = [255, 80, 60, 255]
WRIST_RGBA8 = [255, 140, 40, 255]
WRIST_RADIUS_M = 0.008

#: a hand keyframe is logged when the hand's shape in its wrist frame has moved more than this
#: (m, any vertex) since the last one; between keyframes the viewer shows the last keyframe
#: carried by the exact per-frame wrist transform, so no vertex is ever off by more than this
HAND_KEYFRAME_TOL_M = 5e-4
#: while the fingers move (grasp closing, release: ~0.4 s each) their shape is logged at most at
#: this rate (a decimated time series); the pose where they come to rest is always logged exactly
HAND_KEYFRAME_MAX_FPS = 10.0
#: an object's pose is logged when it moved more than this (m) at its centre or at
#: OBJECT_LEVER_M from it since the last logged pose: objects at rest cost one sample, not one
#: per physics record
OBJECT_POSE_TOL_M = 5e-4
OBJECT_LEVER_M = 0.1
#: a vertex whose skinning weight on the wrist is at least this moves rigidly with the wrist: the
#: palm, logged once (in the run's assets) and carried by the wrist transform
PALM_WEIGHT_MIN = 1.0 - 1e-9
#: measured size of one recorded protocol trial (MB): the .rrd and the trial's artefacts (npz,
#: json), mean of 20 heuristic-grasp-v1 trials of real-photo-v1 (docs/cli.md, "Recordings");
#: ``run`` prints its disk estimate from it
RECORDED_TRIAL_MB = 0.50

#: text-log level of each simulator event kind
_EVENT_LEVEL = {"drop": "WARN", "collision": "WARN", "divergence": "ERROR"}


def trial_recording_relpath(method: str, trial_id: str) -> str:
    """The suggested ``recording_path`` of a trial, relative to the run's folder:
    ``recordings/<method>/<trial_id>.rrd`` (what ``inspect`` resolves against the run folder)."""
    for name, v in (("method", method), ("trial_id", trial_id)):
        if not v or "/" in v or "\\" in v or v in (".", ".."):
            raise ValueError(f"trial_recording_relpath: {name} {v!r} is not a plain file name")
    return f"recordings/{method}/{trial_id}.rrd"


def _rgba8(rgba) -> list[int]:
    return [int(round(255 * c)) for c in rgba]


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    from photohoi_bench.geometry import rotations as rot

    return rot.quat_to_matrix(np.asarray(q, dtype=np.float64))


def _vertex_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(T, V, 3) area-weighted unit vertex normals of (T, V, 3) vertices."""
    a, b, c = verts[:, faces[:, 0]], verts[:, faces[:, 1]], verts[:, faces[:, 2]]
    fn = np.cross(b - a, c - a)
    vn = np.zeros_like(verts)
    for k in range(3):
        np.add.at(vn, (slice(None), faces[:, k]), fn)
    norm = np.linalg.norm(vn, axis=-1, keepdims=True)
    return vn / np.where(norm > 0, norm, 1.0)


def _local_mesh(scene: Scene, instance_id: str):
    """(vertices (V, 3) in the object's own frame, unscaled; faces; vertex normals; the scene
    object): the same for every trial of a run, whatever the trial's scale (its transforms carry it)."""
    from photohoi_bench.objects import object_geometry

    obj = scene.object(instance_id)
    mesh = object_geometry(obj.object_id, obj.params).mesh
    return np.asarray(mesh.vertices), np.asarray(mesh.faces), np.asarray(mesh.vertex_normals), obj


class _Statics:
    """The static meshes of a recording: logged into the file itself, or once per run into an
    asset file that every trial of the same scene shares (:func:`run_assets_dir`)."""

    def __init__(self) -> None:
        self.items: list[tuple[str, bool, dict]] = []

    def mesh(self, entity: str, *, partial: bool = False, **fields) -> None:
        """``partial``: Mesh3D.from_fields (e.g. faces and colour only, positions logged per frame)."""
        self.items.append((entity, partial, fields))

    @staticmethod
    def digest(item: tuple[str, bool, dict]) -> str:
        entity, partial, fields = item
        h = hashlib.sha256(f"{entity}|{partial}".encode())
        for k in sorted(fields):
            v = np.asarray(fields[k])
            h.update(f"|{k}:{v.dtype.str}:{v.shape}".encode())
            h.update(np.ascontiguousarray(v).tobytes())
        return h.hexdigest()

    def log(self, rec, items=None) -> None:
        import rerun as rr

        for entity, partial, fields in self.items if items is None else items:
            rec.log(entity, rr.Mesh3D.from_fields(**fields) if partial else rr.Mesh3D(**fields), static=True)


def run_assets_dir(path: str | os.PathLike) -> Path | None:
    """``<run>/assets`` when ``path`` lies under a run's ``<run>/trials/`` folder (where the protocol
    writes its recordings), else None (a stand-alone recording holds its own meshes)."""
    p = Path(path).absolute()
    for parent in p.parents:
        if parent.name == TRIALS_DIR_NAME:
            return parent.parent / ASSETS_DIR_NAME
    return None


def _write_assets(statics: _Statics, assets_dir: Path) -> list[Path]:
    """One asset file per mesh (named by its entity and content hash: the hand's parts are shared
    by every trial of the run, an object's mesh by every trial with that instance), each written
    once (atomically: concurrent workers may race; the content is the same)."""
    out = []
    for item in statics.items:
        key = _Statics.digest(item)[:20]
        path = assets_dir / f"{item[0].replace('/', '.')}-{key}.rrd"
        if not path.is_file():
            tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
            rec = new_recording(f"assets-{key}", tmp)
            try:
                statics.log(rec, [item])
                rec.flush()
            finally:
                rec.disconnect()
            os.replace(tmp, path)
        out.append(path)
    return out


def _write_blueprint(assets_dir: Path) -> Path:
    """``assets/trial.rbl``: the trial blueprint, once per run (~60 KB a trial otherwise)."""
    from photohoi_bench.viz.rerun_log import APPLICATION_ID

    out = assets_dir / BLUEPRINT_FILE_NAME
    if not out.is_file():
        assets_dir.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".tmp-{os.getpid()}-{out.name}")
        trial_blueprint().save(APPLICATION_ID, tmp)
        os.replace(tmp, out)
    return out


def read_assets_pointer(path: str | os.PathLike) -> dict | None:
    """``{"assets": [paths relative to the recording's folder], "recording_id", "blueprint": path}``
    of a recording whose meshes (and blueprint) are in its run's assets folder, else None."""
    from rerun.chunk import RrdReader

    try:
        for chunk in RrdReader(Path(path)).stream():
            if chunk.entity_path.lstrip("/") != ENTITY["assets"]:
                continue
            batch = chunk.to_record_batch()
            col = next(c for c in batch.schema.names if c.endswith("text"))
            return json.loads(str(batch.column(col).to_pylist()[0][0]))
    except Exception as exc:  # noqa: BLE001 - not a readable recording: the viewer will say so
        logger.debug("%s: no assets pointer read (%s)", path, exc)
    return None


def pose_keyframes(positions: np.ndarray, rotations: np.ndarray, tol_m: float = OBJECT_POSE_TOL_M) -> np.ndarray:
    """Indices of the samples to log of a rigid pose track ((T, 3), (T, 3, 3)): the rule of
    :func:`hand_keyframes` on the centre and two points OBJECT_LEVER_M away along the body's
    axes, so the shown pose is never off by more than ``tol_m`` there."""
    p = np.asarray(positions, dtype=np.float64)
    if len(p) == 0:
        return np.zeros(0, dtype=np.int64)
    R = np.asarray(rotations, dtype=np.float64)
    pts = np.stack([p, p + OBJECT_LEVER_M * R[:, :, 0], p + OBJECT_LEVER_M * R[:, :, 1]], axis=1)
    return hand_keyframes(pts, tol_m)


def _send_object_poses(rec, rr, path: str, times: np.ndarray, fps: float, positions, rotations, scale: float) -> None:
    """The pose track at its keyframes (:func:`pose_keyframes`), scale in every row."""
    keep = pose_keyframes(positions, rotations)
    if len(keep) == 0:
        return
    pos, rot = np.asarray(positions)[keep], np.asarray(rotations)[keep]
    rec.send_columns(path, indexes=_time_columns(rr, np.asarray(times)[keep], fps),
                     columns=rr.Transform3D.columns(translation=pos, mat3x3=rot, scale=np.full((len(keep), 3), float(scale))))


def _log_trial_scene(rec, statics: _Statics, scene: Scene, skip: Iterable[str]) -> None:
    """The table, the objects that stay put (their own-frame mesh plus a static pose) and the camera."""
    import rerun as rr

    prefix = "world/scene"
    table = table_mesh(scene)
    statics.mesh(f"{prefix}/{scene.support.instance_id}", vertex_positions=table.vertices, triangle_indices=table.faces,
                 albedo_factor=_rgba8(TABLE_RGBA))
    skip = set(skip)
    for obj in scene.objects:
        if obj.instance_id in skip:
            continue
        path = f"{prefix}/objects/{obj.instance_id}"
        try:
            v, f, n, _ = _local_mesh(scene, obj.instance_id)
        except Exception as exc:  # noqa: BLE001 - an object the library cannot build is left out
            logger.warning("trial recording: no mesh for scene object %s (%s)", obj.instance_id, exc)
            continue
        statics.mesh(path, vertex_positions=v, triangle_indices=f, vertex_normals=n, albedo_factor=_rgba8(object_rgba(obj)))
        pose = obj.pose
        rec.log(path, rr.Transform3D(translation=pose.translation, mat3x3=pose.rotation_matrix, scale=float(pose.scale)),
                static=True)
    log_camera_and_instructions(rec, scene, prefix)


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (float, np.floating)):
        return "n/a" if not math.isfinite(float(v)) else f"{float(v):.4g}"
    return str(v)


def _md(s: Any) -> str:
    return _fmt(s).replace("|", "\\|").replace("\n", " ")


def _evaluation_dict(evaluation: Any) -> dict:
    if evaluation is None:
        return {}
    if isinstance(evaluation, Mapping):
        return dict(evaluation)
    return dict(evaluation.to_dict())


def summary_markdown(evaluation: Any, *, measures: Mapping[str, float] | None = None, trial: Mapping[str, Any] | None = None,
                     failure: tuple[str, str] | None = None) -> str:
    """The ``summary`` document: outcome, failure reason, TSR/SCR, measures, conditions, trial."""
    ev = _evaluation_dict(evaluation)
    trial = dict(trial or {})
    cat = ev.get("failure_category") if ev else None
    msg = ev.get("failure_message", "") if ev else ""
    if failure is not None:
        cat, msg = failure
    title = " / ".join(str(trial[k]) for k in ("method", "trial_id") if trial.get(k)) or "trial"
    L = [f"# {title}", ""]
    if cat is None and ev and ev.get("tsr") and ev.get("scr"):
        L += ["**Outcome: success** (TSR and SCR hold)", ""]
    else:
        L += [f"**Outcome: FAILED** — category `{cat or 'unknown'}`", "", f"> {msg or '(no message)'}", ""]
    reasons = [f"- `{c['name']}`: {c.get('reason', '')}" for c in ev.get("conditions", []) if not c.get("passed")]
    if reasons:
        L += ["Failed conditions:", "", *reasons, ""]
    L += ["## Measures", "", "| measure | value | unit |", "|---|---:|---|"]
    if ev:
        L += [f"| TSR | {_md(ev.get('tsr'))} | |", f"| SCR | {_md(ev.get('scr'))} | |"]
    units = {}
    try:
        from photohoi_bench.metrics.registry import METRICS

        for name in measures or {}:
            try:
                md = METRICS.metadata(name)
                units[name] = f"{md.get('unit', '')} {'↑' if md.get('higher_is_better') else '↓'}"
            except Exception:  # noqa: BLE001 - a measure outside the registry is shown without a unit
                units[name] = ""
    except ImportError:  # pragma: no cover
        pass
    L += [f"| {name} | {_md(v)} | {units.get(name, '')} |" for name, v in (measures or {}).items()]
    for name, v in sorted((ev.get("figures") or {}).items()):
        L.append(f"| {name} | {_md(v)} | (judge figure) |")
    if ev.get("conditions"):
        L += ["", "## Success conditions", "", "| condition | passed | counts for | category | value | reason |",
              "|---|---|---|---|---:|---|"]
        for c in ev["conditions"]:
            L.append(f"| {_md(c['name'])} | {'✓' if c.get('passed') else '✗'} | {_md(', '.join(c.get('measures', [])))} | "
                     f"{_md(c.get('category') or '')} | {_md(c.get('value'))} | {_md(c.get('reason', ''))} |")
    if trial:
        L += ["", "## Trial", "", "| field | value |", "|---|---|"]
        L += [f"| {_md(k)} | {_md(v)} |" for k, v in trial.items()]
    return "\n".join(L) + "\n"


def trial_blueprint():
    """3D view on the left; contacts, force and height plots and the summary / logs on the right."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="trial", origin="world"),
            rrb.Vertical(
                rrb.TimeSeriesView(name="contacts (points)", origin=ENTITY["contacts"]),
                rrb.Horizontal(
                    rrb.TimeSeriesView(name="hand-object force (N)", origin=ENTITY["force"]),
                    rrb.TimeSeriesView(name="object height (m)", origin=ENTITY["height"]),
                ),
                rrb.Tabs(
                    rrb.TextDocumentView(name="measures & failure", origin=ENTITY["summary"]),
                    rrb.TextLogView(name="phases & events", origin="log"),
                    active_tab=0,
                ),
                row_shares=[1.0, 1.0, 1.6],
            ),
            column_shares=[3.0, 2.0],
        ),
        rrb.TimePanel(timeline=TIME_TIMELINE, state="expanded"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def _time_columns(rr, times: np.ndarray, fps: float):
    times = np.asarray(times, dtype=np.float64)
    frames = np.round(times * fps).astype(np.int64)
    return [rr.TimeColumn(TIME_TIMELINE, duration=times), rr.TimeColumn(FRAME_TIMELINE, sequence=frames)]


def hand_keyframes(local_vertices: np.ndarray, tol_m: float = HAND_KEYFRAME_TOL_M, min_gap: int = 1) -> np.ndarray:
    """Indices of the frames to log of a wrist-frame hand (K, V, 3): the first; then a frame whose
    hand moved more than ``tol_m`` (any vertex) since the previous kept one, at least ``min_gap``
    frames after it, or where the motion ends (the next frame is within ``tol_m`` of it, or it is
    the last), so that every pose the hand rests in is logged exactly."""
    v = np.asarray(local_vertices)
    K = len(v)
    keep = [0]
    for k in range(1, K):
        if np.abs(v[k] - v[keep[-1]]).max() <= tol_m:
            continue
        at_rest = k == K - 1 or np.abs(v[k + 1] - v[k]).max() <= tol_m
        if at_rest or k - keep[-1] >= min_gap:
            keep.append(k)
    return np.asarray(keep, dtype=np.int64)


@dataclass(frozen=True)
class HandPart:
    """A submesh of the rig: ``vertices`` (N,) rig vertex ids, ``faces`` (F, 3) uint32 into them."""

    vertices: np.ndarray
    faces: np.ndarray


def split_hand(rig) -> tuple[HandPart, HandPart]:
    """(palm, fingers): the palm's faces have every vertex skinned to the wrist alone
    (:data:`PALM_WEIGHT_MIN`), so it moves rigidly with the wrist; the fingers are the other
    faces (with the palm vertices they share). Together they are the rig's surface."""
    faces = np.asarray(rig.faces, dtype=np.int64)
    rigid = np.asarray(rig.weights)[:, 0] >= PALM_WEIGHT_MIN
    palm_face = rigid[faces].all(axis=1)
    parts = []
    for sel in (palm_face, ~palm_face):
        verts, inverse = np.unique(faces[sel], return_inverse=True)
        parts.append(HandPart(verts, inverse.reshape(-1, 3).astype(np.uint32)))
    return parts[0], parts[1]


def hand_wrist_frames(rig, hand, frames: np.ndarray):
    """The hand of ``frames`` split into a rigid part and a shape: (local (K, V, 3) vertices posed
    with the finger joints only, rotation (K, 3, 3), translation (K, 3)) such that the world
    vertices are ``local @ R.T + t`` (the root rotation turns about the wrist joint J0:
    V = R (s v - s J0) + s J0 + t, kinematics.forward with ``s v`` its zero-root pose)."""
    from photohoi_bench.geometry import rotations as rot
    from photohoi_bench.hand import forward, make_params

    K = len(frames)
    s = float(hand.scale)
    local = forward(rig, make_params(hand_pose=hand.hand_pose[frames], global_orient=np.zeros((K, 3)),
                                     transl=np.zeros((K, 3)), scale=np.full(K, s))).vertices
    R = rot.axis_angle_to_matrix(np.asarray(hand.global_orient[frames], dtype=np.float64))
    j0 = s * np.asarray(rig.joints[0], dtype=np.float64)
    t = np.asarray(hand.transl[frames], dtype=np.float64) + j0 - R @ j0
    return np.asarray(local, dtype=np.float64), R, t


def _log_sequence(rec, statics: _Statics, scene: Scene, sequence: HOISequence, hand_stride: int) -> None:
    import rerun as rr

    from photohoi_bench.hand import default_rig

    fps = float(sequence.hand.fps)
    T = sequence.num_frames
    frames = np.arange(0, T, max(1, int(hand_stride)))
    if frames[-1] != T - 1:
        frames = np.append(frames, T - 1)
    hand = sequence.hand
    rig = default_rig(hand.side)
    # the wrist's rigid motion every frame (12 numbers) and the hand's shape in the wrist frame only
    # when it changes (grasp closing, release): the same picture as a mesh per frame at a tenth
    # of the bytes (a mesh per frame was ~85% of a recording)
    local, R, t = hand_wrist_frames(rig, hand, frames)
    stride = max(1, int(hand_stride))
    keys = hand_keyframes(local, min_gap=max(1, int(round(fps / HAND_KEYFRAME_MAX_FPS / stride))))
    s = float(hand.scale)  # in the wrist transform: the logged shapes are those of the unit hand
    palm, fingers = split_hand(rig)
    rest_normals = _vertex_normals(np.asarray(rig.vertices, dtype=np.float64)[None], np.asarray(rig.faces))[0]
    statics.mesh(ENTITY["hand"], vertex_positions=np.asarray(rig.vertices)[palm.vertices], triangle_indices=palm.faces,
                 vertex_normals=rest_normals[palm.vertices], albedo_factor=HAND_RGBA8)
    statics.mesh(ENTITY["hand_fingers"], partial=True, triangle_indices=fingers.faces, albedo_factor=HAND_RGBA8)
    rec.send_columns(ENTITY["hand"], indexes=_time_columns(rr, frames / fps, fps),
                     columns=rr.Transform3D.columns(translation=t, mat3x3=R, scale=np.full((len(frames), 3), s)))
    normals = _vertex_normals(local[keys], np.asarray(rig.faces))[:, fingers.vertices]
    shapes = local[keys][:, fingers.vertices] / s
    n = len(fingers.vertices)
    rec.send_columns(ENTITY["hand_fingers"], indexes=_time_columns(rr, frames[keys] / fps, fps),
                     columns=rr.Mesh3D.columns(vertex_positions=shapes.reshape(-1, 3).astype(np.float32),
                                               vertex_normals=normals.reshape(-1, 3).astype(np.float32)).partition([n] * len(keys)))

    traj = sequence.object_trajectory
    scale = 1.0
    try:
        v, f, n, obj = _local_mesh(scene, traj.instance_id)
        scale = float(obj.pose.scale)
        statics.mesh(ENTITY["planned_object"], vertex_positions=v, triangle_indices=f, vertex_normals=n, albedo_factor=PLANNED_RGBA8)
    except Exception as exc:  # noqa: BLE001 - an object the library cannot build: poses still logged
        logger.warning("trial recording: no mesh for planned object %s (%s)", traj.instance_id, exc)
    t_all = np.arange(traj.num_frames) / float(traj.fps)
    _send_object_poses(rec, rr, ENTITY["planned_object"], t_all, fps, traj.positions, traj.rotation_matrices, scale)
    rec.log(ENTITY["planned_path"], rr.LineStrips3D([traj.positions], colors=[PLANNED_PATH_RGBA8]), static=True)
    rec.send_columns(f"{ENTITY['height']}/planned", indexes=_time_columns(rr, t_all, fps),
                     columns=rr.Scalars.columns(scalars=traj.positions[:, 2]))
    rec.log(f"{ENTITY['height']}/planned", rr.SeriesLines(names="planned", colors=[PLANNED_PATH_RGBA8]), static=True)

    for ph in sequence.phases:
        rec.set_time(TIME_TIMELINE, duration=ph.start / fps)
        rec.set_time(FRAME_TIMELINE, sequence=int(ph.start))
        rec.log(ENTITY["phases"], rr.TextLog(f"phase {ph.name}: frames {ph.start}-{ph.end - 1} "
                                            f"({ph.start / fps:.2f}-{ph.end / fps:.2f} s)", level="INFO"))


def _log_replay(rec, statics: _Statics, scene: Scene, replay: ReplayResult, fps: float) -> None:
    import rerun as rr

    idx = _time_columns(rr, replay.times, fps)
    movers = [(replay.object_id, replay.object_positions, replay.object_quat_wxyz)]
    movers += [(oid, replay.other_positions[:, k], replay.other_quat_wxyz[:, k]) for k, oid in enumerate(replay.other_ids)]
    for oid, pos, quat in movers:
        path = f"{ENTITY['sim_objects']}/{oid}"
        scale = 1.0
        try:
            v, f, n, obj = _local_mesh(scene, oid)
            scale = float(obj.pose.scale)
            statics.mesh(path, vertex_positions=v, triangle_indices=f, vertex_normals=n, albedo_factor=_rgba8(object_rgba(obj)))
        except Exception as exc:  # noqa: BLE001
            logger.warning("trial recording: no mesh for simulated object %s (%s)", oid, exc)
        mats = _quat_to_matrix(quat) if len(quat) else np.zeros((0, 3, 3))  # (T, 4) -> (T, 3, 3) at once
        _send_object_poses(rec, rr, path, replay.times, fps, pos, mats, scale)
    rec.log(ENTITY["sim_object_path"], rr.LineStrips3D([replay.object_positions], colors=[SIM_PATH_RGBA8]), static=True)
    rec.log(ENTITY["sim_wrist_path"], rr.LineStrips3D([replay.wrist_positions], colors=[WRIST_RGBA8]), static=True)
    rec.log(ENTITY["sim_wrist"], rr.Points3D.from_fields(radii=[WRIST_RADIUS_M], colors=[WRIST_RGBA8]), static=True)
    n = replay.num_samples
    rec.send_columns(ENTITY["sim_wrist"], indexes=idx,
                     columns=rr.Points3D.columns(positions=replay.wrist_positions).partition([1] * n))

    K = len(replay.other_ids)
    series = {
        f"{ENTITY['contacts']}/hand_object": replay.hand_object_contacts,
        f"{ENTITY['contacts']}/object_support": replay.object_support_contacts,
        f"{ENTITY['contacts']}/hand_other": replay.hand_other_contacts.sum(axis=1) if K else np.zeros(n),
        f"{ENTITY['contacts']}/object_other": replay.object_other_contacts.sum(axis=1) if K else np.zeros(n),
        f"{ENTITY['force']}/hand_object": replay.hand_object_force,
        f"{ENTITY['height']}/simulated": replay.object_positions[:, 2],
    }
    for path, values in series.items():
        rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)))
        rec.log(path, rr.SeriesLines(names=path.rsplit("/", 1)[-1]), static=True)

    for e in sorted(replay.events, key=lambda e: e.time):
        rec.set_time(TIME_TIMELINE, duration=float(e.time))
        rec.set_time(FRAME_TIMELINE, sequence=int(round(e.time * fps)))
        text = " ".join(s for s in (e.kind, e.other, e.detail) if s)
        rec.log(ENTITY["events"], rr.TextLog(text, level=_EVENT_LEVEL.get(e.kind, "INFO")))
    end = float(replay.sequence_end_time)
    rec.set_time(TIME_TIMELINE, duration=end)
    rec.set_time(FRAME_TIMELINE, sequence=int(round(end * fps)))
    rec.log(ENTITY["events"], rr.TextLog(f"sequence ends; settling ({replay.backend})", level="DEBUG"))
    if replay.diverged:
        rec.log(ENTITY["events"], rr.TextLog(f"simulation diverged: {replay.message}", level="ERROR"))


def write_trial_recording(scene: Scene, sequence: HOISequence | None, replay: ReplayResult | None, evaluation: Any,
                          path: str | os.PathLike, *, measures: Mapping[str, float] | None = None,
                          trial: Mapping[str, Any] | None = None, failure: tuple[str, str] | None = None,
                          recording_id: str | None = None, hand_stride: int = 1,
                          assets_dir: str | os.PathLike | None | bool = True) -> Path:
    """Write the ``.rrd`` of one trial and return its path.

    ``sequence`` or ``replay`` may be None (a trial that failed before synthesis / simulation):
    the recording then holds what exists plus the failure. ``evaluation`` is a
    :class:`~photohoi_bench.metrics.task.TaskEvaluation` (or its ``to_dict()``), or None;
    ``measures`` the geometric measures (name -> value); ``trial`` identifying fields shown in
    the summary (trial_id, method, seed, ...); ``failure`` = (category, message) overrides the
    evaluation's (for failures before the judge ran). ``hand_stride`` logs every k-th hand frame
    (the last always); the default logs all (the hand's shape only when it changes,
    :data:`HAND_KEYFRAME_TOL_M`).

    ``assets_dir``: where the static meshes (table, objects in their own frames, the hand's
    faces) go. True (default): the run's ``assets/`` folder when ``path`` lies under a run's
    ``trials/`` (:func:`run_assets_dir`), so that the meshes are stored once per run and scene,
    not once per trial; the recording then names its asset file (entity ``assets``) and
    ``inspect`` joins the two for the viewer. False or None: the meshes go into this file
    (stand-alone; also when ``path`` is outside a run). A folder: that folder.
    """
    import rerun as rr

    trial = dict(trial or {})
    rid = recording_id or "-".join(str(trial[k]) for k in ("run_id", "method", "trial_id") if trial.get(k)) or f"trial-{scene.scene_id}"
    shared = run_assets_dir(path) if assets_dir is True else (Path(assets_dir) if assets_dir else None)
    rec = new_recording(rid, path)
    try:
        if shared is None:  # in a run, the blueprint is stored once (assets/trial.rbl) and inspect opens it
            rec.send_blueprint(trial_blueprint(), make_active=True, make_default=True)
        # the objects the simulator moves are shown under world/sim only (each mesh once per file)
        if replay is not None:
            moved = (replay.object_id, *replay.other_ids)
        elif sequence is not None:
            moved = (sequence.object_trajectory.instance_id,)
        else:
            moved = ()
        statics = _Statics()
        _log_trial_scene(rec, statics, scene, skip=moved)
        fps = float(sequence.hand.fps) if sequence is not None else 30.0
        if sequence is not None:
            _log_sequence(rec, statics, scene, sequence, hand_stride)
        if replay is not None:
            _log_replay(rec, statics, scene, replay, fps)
        rec.log(ENTITY["summary"], rr.TextDocument(summary_markdown(evaluation, measures=measures, trial=trial, failure=failure),
                                                   media_type=rr.MediaType.MARKDOWN), static=True)
        if shared is None:
            statics.log(rec)
        else:
            here = Path(path).absolute().parent
            pointer = {"assets": [os.path.relpath(a, here) for a in _write_assets(statics, shared)], "recording_id": rid,
                       "blueprint": os.path.relpath(_write_blueprint(shared), here)}
            rec.log(ENTITY["assets"], rr.TextDocument(json.dumps(pointer)), static=True)
        rec.flush()
    finally:
        rec.disconnect()
    logger.info("wrote trial recording %s", path)
    return Path(path)
