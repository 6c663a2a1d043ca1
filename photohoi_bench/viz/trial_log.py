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

import logging
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from photohoi_bench.core.types import HOISequence, ReplayResult, Scene
from photohoi_bench.viz.colors import object_rgba
from photohoi_bench.viz.rerun_log import log_scene, new_recording

logger = logging.getLogger(__name__)

__all__ = ["ENTITY", "FRAME_TIMELINE", "TIME_TIMELINE", "summary_markdown", "trial_blueprint", "trial_recording_relpath",
           "write_trial_recording"]

TIME_TIMELINE = "time"
FRAME_TIMELINE = "frame"

#: the entity paths of a trial recording (stable: tests and the blueprint use them)
ENTITY = {
    "hand": "world/hand",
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
}

HAND_RGBA8 = [217, 178, 153, 255]
PLANNED_RGBA8 = [60, 160, 255, 90]
PLANNED_PATH_RGBA8 = [40, 160, 255, 255]
SIM_PATH_RGBA8 = [255, 80, 60, 255]
WRIST_RGBA8 = [255, 140, 40, 255]
WRIST_RADIUS_M = 0.008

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
    from photohoi_bench.objects import build_object

    obj = scene.object(instance_id)
    geo = build_object(obj.object_id, obj.params)
    return np.asarray(geo.mesh.vertices) * obj.pose.scale, np.asarray(geo.mesh.faces), obj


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


def _log_sequence(rec, scene: Scene, sequence: HOISequence, hand_stride: int) -> None:
    import rerun as rr

    from photohoi_bench.hand import default_rig, forward, make_params

    fps = float(sequence.hand.fps)
    T = sequence.num_frames
    frames = np.arange(0, T, max(1, int(hand_stride)))
    if frames[-1] != T - 1:
        frames = np.append(frames, T - 1)
    hand = sequence.hand
    rig = default_rig(hand.side)
    out = forward(rig, make_params(hand_pose=hand.hand_pose[frames], global_orient=hand.global_orient[frames],
                                   transl=hand.transl[frames], scale=np.full(len(frames), float(hand.scale))))
    verts = np.asarray(out.vertices, dtype=np.float64)
    faces = np.asarray(rig.faces, dtype=np.int64)
    normals = _vertex_normals(verts, faces)
    V = verts.shape[1]
    rec.log(ENTITY["hand"], rr.Mesh3D.from_fields(triangle_indices=faces.astype(np.uint32), albedo_factor=HAND_RGBA8), static=True)
    rec.send_columns(ENTITY["hand"], indexes=_time_columns(rr, frames / fps, fps),
                     columns=rr.Mesh3D.columns(vertex_positions=verts.reshape(-1, 3).astype(np.float32),
                                               vertex_normals=normals.reshape(-1, 3).astype(np.float32)).partition([V] * len(frames)))

    traj = sequence.object_trajectory
    try:
        v, f, _ = _local_mesh(scene, traj.instance_id)
        rec.log(ENTITY["planned_object"], rr.Mesh3D(vertex_positions=v, triangle_indices=f, albedo_factor=PLANNED_RGBA8), static=True)
    except Exception as exc:  # noqa: BLE001 - an object the library cannot build: poses still logged
        logger.warning("trial recording: no mesh for planned object %s (%s)", traj.instance_id, exc)
    t_all = np.arange(traj.num_frames) / float(traj.fps)
    rec.send_columns(ENTITY["planned_object"], indexes=_time_columns(rr, t_all, fps),
                     columns=rr.Transform3D.columns(translation=traj.positions, mat3x3=traj.rotation_matrices))
    rec.log(ENTITY["planned_path"], rr.LineStrips3D([traj.positions], colors=[PLANNED_PATH_RGBA8]), static=True)
    rec.send_columns(f"{ENTITY['height']}/planned", indexes=_time_columns(rr, t_all, fps),
                     columns=rr.Scalars.columns(scalars=traj.positions[:, 2]))
    rec.log(f"{ENTITY['height']}/planned", rr.SeriesLines(names="planned", colors=[PLANNED_PATH_RGBA8]), static=True)

    for ph in sequence.phases:
        rec.set_time(TIME_TIMELINE, duration=ph.start / fps)
        rec.set_time(FRAME_TIMELINE, sequence=int(ph.start))
        rec.log(ENTITY["phases"], rr.TextLog(f"phase {ph.name}: frames {ph.start}-{ph.end - 1} "
                                            f"({ph.start / fps:.2f}-{ph.end / fps:.2f} s)", level="INFO"))


def _log_replay(rec, scene: Scene, replay: ReplayResult, fps: float) -> None:
    import rerun as rr

    idx = _time_columns(rr, replay.times, fps)
    movers = [(replay.object_id, replay.object_positions, replay.object_quat_wxyz)]
    movers += [(oid, replay.other_positions[:, k], replay.other_quat_wxyz[:, k]) for k, oid in enumerate(replay.other_ids)]
    for oid, pos, quat in movers:
        path = f"{ENTITY['sim_objects']}/{oid}"
        try:
            v, f, obj = _local_mesh(scene, oid)
            rec.log(path, rr.Mesh3D(vertex_positions=v, triangle_indices=f, albedo_factor=_rgba8(object_rgba(obj))), static=True)
        except Exception as exc:  # noqa: BLE001
            logger.warning("trial recording: no mesh for simulated object %s (%s)", oid, exc)
        mats = _quat_to_matrix(quat) if len(quat) else np.zeros((0, 3, 3))  # (T, 4) -> (T, 3, 3) at once
        rec.send_columns(path, indexes=idx, columns=rr.Transform3D.columns(translation=pos, mat3x3=mats))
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
                          recording_id: str | None = None, hand_stride: int = 1) -> Path:
    """Write the ``.rrd`` of one trial and return its path.

    ``sequence`` or ``replay`` may be None (a trial that failed before synthesis / simulation):
    the recording then holds what exists plus the failure. ``evaluation`` is a
    :class:`~photohoi_bench.metrics.task.TaskEvaluation` (or its ``to_dict()``), or None;
    ``measures`` the geometric measures (name -> value); ``trial`` identifying fields shown in
    the summary (trial_id, method, seed, ...); ``failure`` = (category, message) overrides the
    evaluation's (for failures before the judge ran). ``hand_stride`` logs every k-th hand frame
    (the last always) to keep files small; the default logs all.
    """
    import rerun as rr

    trial = dict(trial or {})
    rid = recording_id or "-".join(str(trial[k]) for k in ("run_id", "method", "trial_id") if trial.get(k)) or f"trial-{scene.scene_id}"
    rec = new_recording(rid, path)
    try:
        rec.send_blueprint(trial_blueprint(), make_active=True, make_default=True)
        log_scene(rec, scene)
        if replay is not None:
            for oid in (replay.object_id, *replay.other_ids):
                rec.log(f"world/scene/objects/{oid}", rr.Clear(recursive=False), static=True)
        elif sequence is not None:
            rec.log(f"world/scene/objects/{sequence.object_trajectory.instance_id}", rr.Clear(recursive=False), static=True)
        fps = float(sequence.hand.fps) if sequence is not None else 30.0
        if sequence is not None:
            _log_sequence(rec, scene, sequence, hand_stride)
        if replay is not None:
            _log_replay(rec, scene, replay, fps)
        rec.log(ENTITY["summary"], rr.TextDocument(summary_markdown(evaluation, measures=measures, trial=trial, failure=failure),
                                                   media_type=rr.MediaType.MARKDOWN), static=True)
        rec.flush()
    finally:
        rec.disconnect()
    logger.info("wrote trial recording %s", path)
    return Path(path)
