"""Calibration of the judge (TSR / SCR) against randomised scripted controls.

    python -m photohoi_bench.metrics.calibration --trials 200 --backends mujoco,pybullet --seed 0 \\
        [--workers 2] [--kinds good,sunk] [--objects can,bottle,box] [--json] [--out FILE.md]

Every trial is a scripted grasp-and-carry (:func:`photohoi_bench.sim.controls
.scripted_grasp_and_carry`) of one control kind, replayed on every requested backend (the same
trial on each) and judged by :func:`photohoi_bench.metrics.task.evaluate_task`. The report says,
per backend and kind, how often the judge gives the verdict the kind must get, and how often
MuJoCo and PyBullet agree on TSR and SCR.

Trial draws (deterministic for a seed; drawn up front in the parent, so the worker count does not
change them):

- (object, kind): a balanced, shuffled assignment of the grid ``objects`` x :data:`KINDS` (with the
  default, the 20 library objects x 10 kinds = 200 cells: ``--trials 200`` runs each once; the
  remainder of other counts is spread over the first cells);
- object: by default every library object (``photohoi-bench ls objects``), each grasped the way
  ``controls.plan_grasp`` chooses from its hulls (side power grasp, or a pinch from above across
  its thin axis or an open container's wall). Objects a little too deep for the power wrap
  (FIT_WIDTH_M to POWER_FIT_MAX_M across their thinner horizontal axis) are scaled to FIT_WIDTH_M
  (the side power grasp wraps at most 7.5 cm, ``controls.MAX_GRASP_DEPTH``): mug 0.85, cup 0.88,
  jar 0.88, apple 0.92, orange 0.93; every other object keeps its real size (the scale is in the report).
  ``box`` (not a library id) is a mesh of density 1000 kg/m^3: half of the boxes the
  5 x 5 x 10 cm control box, the others with horizontal sides in BOX_SIDE_RANGE_M (4-6.5 cm)
  and height in BOX_HEIGHT_RANGE_M (8-14 cm: the fingers' band needs the object to reach above
  the table clearance of the lowest capsule), rounded to BOX_DIM_STEP_M;
- the object's scene pose: position jitter within OBJECT_XY_JITTER_M of the table centre, yaw
  uniform in [-pi, pi); the target TARGET_XY (+ TARGET_XY_JITTER_M); the control plans from
  this scene (it is the scene the method sees, so a good control is not made wrong by it);
- trial conditions: sliding friction in FRICTION_RANGE, mass factor in MASS_FACTOR_RANGE;
- scene: the goal block ``CONTROL_GOAL_OFFSET`` from the target (task: place the object behind
  it, as seen from the camera), a block ``obstacle`` away from the path, or, for
  ``through_obstacle``, on the path's midpoint (the hand then approaches across the path, so
  that the carried object, not the hand, runs into the block; automatic approach if the object
  is too thick that way); for ``wrong_object``, a copy ``neighbour`` of the object NEIGHBOUR_OFFSET_M
  away (same yaw and scale) and the obstacle at WRONG_OBJECT_OBSTACLE_XY.

Expected verdicts (:data:`EXPECTED`): ``good`` TSR and SCR true; ``offset`` and ``loose`` TSR false
(never grasped); ``drop_from_height`` TSR false (dropped, not set down); ``sunk`` SCR false
(hand-object penetration); ``through_obstacle`` SCR false (collision); ``one_sided`` and
``off_2cm`` TSR false (nothing opposes the palm / never touched); ``fingers_through`` SCR false
(penetration); ``wrong_object`` TSR false (the task object is never carried; SCR is not judged:
a hand that never touches the neighbour, on a flat object, collides with nothing). Only the expected fields are compared; a trial whose replay or judging
raises counts as wrong, except that a control the scripted grasp cannot build on an object (a
``SchemaError`` from the script, or a ``sunk`` / ``fingers_through`` control whose kinematic hand
penetrates the object by no more than the judge's 5 mm tolerance: :func:`check_control`) is
reported as ``not scripted`` and left out of the rates.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["EXPECTED", "KINDS", "CalibrationReport", "TrialDraw", "TrialOutcome", "draw_trials", "run_calibration",
           "run_trial"]

KINDS = ("good", "offset", "sunk", "through_obstacle", "drop_from_height", "loose", "one_sided", "off_2cm",
         "fingers_through", "wrong_object")
#: expected (TSR, SCR) per kind; None = not judged for that kind
EXPECTED: dict[str, tuple[bool | None, bool | None]] = {
    "good": (True, True),
    "offset": (False, None),
    "loose": (False, None),
    "sunk": (None, False),
    "through_obstacle": (None, False),
    "drop_from_height": (False, None),
    "one_sided": (False, None),
    "off_2cm": (False, None),
    "fingers_through": (None, False),
    "wrong_object": (False, None),
}
#: kinds whose breakage is a kinematic hand-object penetration: a control of one of them that
#: does not penetrate deeper than the judge's tolerance on some object (the script's fist or
#: sunk palm passes beside a thin knife) is not that control there and is left out (not scripted)
PENETRATING_KINDS = ("sunk", "fingers_through")
#: the objects of the calibration before it covered the library (``--objects can,bottle,box``)
LEGACY_OBJECTS = ("can", "bottle", "box")
#: objects wider than this across their thinner horizontal axis, up to POWER_FIT_MAX_M, are
#: scaled down to it (m), so that the side power grasp wraps them; wider ones keep their size
FIT_WIDTH_M = 0.07
POWER_FIT_MAX_M = 0.085
#: ``wrong_object``: where the grasped copy stands from the task object, and the obstacle
NEIGHBOUR_OFFSET_M = (0.0, 0.25)
WRONG_OBJECT_OBSTACLE_XY = (-0.25, -0.25)
DEFAULT_BOX_DIMS_M = (0.05, 0.05, 0.10)
#: share of the box draws that use DEFAULT_BOX_DIMS_M
DEFAULT_BOX_SHARE = 0.5
BOX_SIDE_RANGE_M = (0.04, 0.065)
BOX_HEIGHT_RANGE_M = (0.08, 0.14)
BOX_DIM_STEP_M = 0.005
OBJECT_XY_JITTER_M = 0.03
TARGET_XY = (0.30, 0.0)
TARGET_XY_JITTER_M = 0.02
FRICTION_RANGE = (0.8, 1.2)
MASS_FACTOR_RANGE = (0.8, 1.2)
#: the obstacle of the non-``through_obstacle`` kinds (away from the path)
FAR_OBSTACLE_XY = (0.0, 0.25)
DEFAULT_WORKERS = 2


@dataclass(frozen=True)
class TrialDraw:
    """One randomised control trial (SI units, radians)."""

    index: int
    kind: str
    object_name: str
    box_dims: tuple[float, float, float] | None
    object_xy: tuple[float, float]
    object_yaw: float
    target_xy: tuple[float, float]
    friction: float
    mass_factor: float
    object_scale: float = 1.0


@dataclass
class TrialOutcome:
    """The judge's verdict on one trial for one backend."""

    index: int
    backend: str
    kind: str
    object_name: str
    tsr: bool | None
    scr: bool | None
    failure_category: str | None
    correct: bool
    reasons: list[str] = field(default_factory=list)
    error: str = ""
    replay_s: float = 0.0
    judge_s: float = 0.0
    not_scripted: bool = False


def _uniform(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(*lo_hi))


def _box_dims(rng: np.random.Generator) -> tuple[float, float, float]:
    if rng.random() < DEFAULT_BOX_SHARE:
        return DEFAULT_BOX_DIMS_M

    def q(v: float) -> float:
        return round(round(v / BOX_DIM_STEP_M) * BOX_DIM_STEP_M, 4)

    return (q(_uniform(rng, BOX_SIDE_RANGE_M)), q(_uniform(rng, BOX_SIDE_RANGE_M)), q(_uniform(rng, BOX_HEIGHT_RANGE_M)))


def default_objects() -> tuple[str, ...]:
    """Every library object id, in catalogue order."""
    from photohoi_bench.objects import OBJECT_IDS

    return tuple(OBJECT_IDS)


def fit_scale(object_name: str) -> float:
    """The scene scale of ``object_name`` in the calibration: 1, except for objects a little
    deeper than the scripted side power grasp wraps (thinner horizontal axis in (FIT_WIDTH_M,
    POWER_FIT_MAX_M]: mug, cup, jar, apple, orange), scaled to FIT_WIDTH_M so that they keep
    the power grasp a person uses on them; wider objects are pinched at their real size
    (``controls.plan_grasp``)."""
    if object_name == "box":
        return 1.0
    from photohoi_bench.objects import build_object

    ext = np.asarray(build_object(object_name).mesh.extents, dtype=np.float64)
    thin = float(min(ext[0], ext[1]))
    if thin > POWER_FIT_MAX_M:
        return 1.0
    return float(min(1.0, FIT_WIDTH_M / thin))


def draw_trials(n: int, seed: int = 0, kinds: tuple[str, ...] = KINDS, objects: tuple[str, ...] | None = None
                ) -> list[TrialDraw]:
    """``n`` trial draws for ``seed`` (see the module docstring)."""
    unknown = set(kinds) - set(KINDS)
    if unknown:
        raise ValueError(f"unknown control kinds {sorted(unknown)}; expected some of {KINDS}")
    objects = tuple(objects) if objects else default_objects()
    rng = np.random.default_rng(seed)
    grid = [(o, k) for o in objects for k in kinds]
    assignment = [grid[i] for i in np.resize(np.arange(len(grid)), n)]
    order = rng.permutation(n)
    assignment = [assignment[i] for i in order]
    scales = {o: fit_scale(o) for o in objects}
    out = []
    for i in range(n):
        name, kind = assignment[i]
        dims = _box_dims(rng) if name == "box" else None
        oxy = tuple(float(v) for v in rng.uniform(-OBJECT_XY_JITTER_M, OBJECT_XY_JITTER_M, 2))
        yaw = float(rng.uniform(-np.pi, np.pi))
        txy = tuple(float(t + d) for t, d in zip(TARGET_XY, rng.uniform(-TARGET_XY_JITTER_M, TARGET_XY_JITTER_M, 2)))
        out.append(TrialDraw(i, kind, name, dims, oxy, yaw, txy, _uniform(rng, FRICTION_RANGE),
                             _uniform(rng, MASS_FACTOR_RANGE), scales[name]))
    return out


def _verdict_correct(kind: str, tsr: bool, scr: bool) -> bool:
    want_tsr, want_scr = EXPECTED[kind]
    return (want_tsr is None or tsr == want_tsr) and (want_scr is None or scr == want_scr)


def _object_id(draw: TrialDraw, mesh_dir: str) -> str:
    if draw.object_name != "box":
        return draw.object_name
    from photohoi_bench.sim.controls import write_box_mesh

    return "mesh:" + write_box_mesh(mesh_dir, draw.box_dims)


def build_control(draw: TrialDraw, mesh_dir: str):
    """(scene, sequence, conditions) of a trial draw."""
    from photohoi_bench.core.errors import SchemaError
    from photohoi_bench.core.types import TrialConditions
    from photohoi_bench.sim.controls import (
        CONTROL_TABLE_TOP, control_goal_xy, control_place_task, control_scene, scripted_grasp_and_carry,
    )

    oid = _object_id(draw, mesh_dir)
    target = np.array([*draw.target_xy, CONTROL_TABLE_TOP])
    kw = {}
    obstacle_xy = FAR_OBSTACLE_XY
    neighbour_xy = None
    if draw.kind == "wrong_object":
        neighbour_xy = tuple(float(a + b) for a, b in zip(draw.object_xy, NEIGHBOUR_OFFSET_M))
        obstacle_xy = WRONG_OBJECT_OBSTACLE_XY
    if draw.kind == "through_obstacle":
        obstacle_xy = tuple(0.5 * (np.asarray(draw.object_xy) + np.asarray(draw.target_xy)))
        path = np.asarray(draw.target_xy) - np.asarray(draw.object_xy)
        path /= np.linalg.norm(path)
        kw["approach_direction"] = (-path[1], path[0], 0.0)  # across the path
    scene = control_scene(oid, obstacle_xy=obstacle_xy, goal_xy=control_goal_xy(target), object_xy=draw.object_xy,
                          object_yaw=draw.object_yaw, scene_id=f"calibration-{draw.index}",
                          object_scale=draw.object_scale, neighbour_xy=neighbour_xy)
    args = dict(variant=draw.kind, obstacle_id="obstacle", task=control_place_task(),
                neighbour_id="neighbour" if neighbour_xy is not None else None)
    try:
        seq = scripted_grasp_and_carry(scene, "obj", target, **args, **kw)
    except SchemaError:
        if not kw:
            raise
        seq = scripted_grasp_and_carry(scene, "obj", target, **args)  # too thick across the path
    return scene, seq, TrialConditions(friction=draw.friction, mass_factor=draw.mass_factor)


def check_control(draw: TrialDraw, scene, seq) -> None:
    """Raise SchemaError if the built control is not the kind it claims (see PENETRATING_KINDS)."""
    from photohoi_bench.core.errors import SchemaError
    from photohoi_bench.metrics.task import HAND_OBJECT_MAX_PENETRATION_M, hand_object_penetration

    if draw.kind in PENETRATING_KINDS:
        _, depth = hand_object_penetration(scene, seq)
        worst = float(depth.max()) if len(depth) else 0.0
        if worst <= HAND_OBJECT_MAX_PENETRATION_M:
            raise SchemaError(f"{draw.kind} on {draw.object_name}: the scripted hand penetrates only "
                              f"{worst * 1000:.1f} mm (the judge tolerates {HAND_OBJECT_MAX_PENETRATION_M * 1000:.0f} mm)")


def run_trial(draw: TrialDraw, backends: tuple[str, ...], mesh_dir: str) -> list[TrialOutcome]:
    """Replay one trial on every backend and judge it."""
    from photohoi_bench.metrics.geometric import prepare_scene_object
    from photohoi_bench.metrics.task import SceneGeometry, evaluate_task
    from photohoi_bench.sim import replay

    from photohoi_bench.core.errors import SchemaError

    out = []
    try:
        scene, seq, cond = build_control(draw, mesh_dir)
        check_control(draw, scene, seq)
        geo = SceneGeometry(scene)
        measure_obj = prepare_scene_object(scene.object("obj"))
        problems = None
    except SchemaError as exc:  # the script cannot build this control on this object: no verdict to judge
        logger.info("trial %d (%s on %s): not scripted: %s", draw.index, draw.kind, draw.object_name, exc)
        return [TrialOutcome(draw.index, b, draw.kind, draw.object_name, None, None, None, False,
                             error=f"not scripted: {exc}", not_scripted=True) for b in backends]
    except Exception as exc:  # any other failure to build: every backend is wrong on it
        logger.warning("trial %d: control not built: %s", draw.index, exc)
        return [TrialOutcome(draw.index, b, draw.kind, draw.object_name, None, None, None, False,
                             error=f"{type(exc).__name__}: {exc}") for b in backends]
    for backend in backends:
        t0 = time.perf_counter()
        try:
            res = replay(scene, seq, backend=backend, conditions=cond)
            t1 = time.perf_counter()
            if problems is None:
                from photohoi_bench.recover.scene_files import check_physical_consistency

                problems = check_physical_consistency(scene)
            ev = evaluate_task(scene, seq, res, geometry=geo, scene_problems=problems, measure_object=measure_obj)
            t2 = time.perf_counter()
            out.append(TrialOutcome(draw.index, backend, draw.kind, draw.object_name, ev.tsr, ev.scr, ev.failure_category,
                                    _verdict_correct(draw.kind, ev.tsr, ev.scr), ev.reasons, "", t1 - t0, t2 - t1))
        except Exception as exc:
            logger.warning("trial %d (%s): %s", draw.index, backend, exc)
            out.append(TrialOutcome(draw.index, backend, draw.kind, draw.object_name, None, None, None, False,
                                    error=f"{type(exc).__name__}: {exc}"))
    return out


def _worker(payload) -> list[TrialOutcome]:
    draw, backends, mesh_dir = payload
    return run_trial(draw, backends, mesh_dir)


@dataclass
class CalibrationReport:
    """Per-trial outcomes and the summary tables."""

    seed: int
    backends: tuple[str, ...]
    draws: list[TrialDraw]
    outcomes: list[TrialOutcome]
    wall_s: float

    def per_kind(self) -> dict[str, dict[str, dict]]:
        """{backend: {kind: {correct, total, tsr_true, scr_true, errors, categories}}}."""
        table: dict[str, dict[str, dict]] = {}
        for b in self.backends:
            table[b] = {}
            for k in KINDS:
                every = [o for o in self.outcomes if o.backend == b and o.kind == k]
                rows = [o for o in every if not o.not_scripted]
                if not every:
                    continue
                cats: dict[str, int] = {}
                for o in rows:
                    key = o.failure_category or ("error" if o.error else "success")
                    cats[key] = cats.get(key, 0) + 1
                table[b][k] = {"correct": sum(o.correct for o in rows), "total": len(rows),
                               "tsr_true": sum(bool(o.tsr) for o in rows), "scr_true": sum(bool(o.scr) for o in rows),
                               "errors": sum(bool(o.error) for o in rows), "categories": cats,
                               "not_scripted": len(every) - len(rows)}
        return table

    def per_object(self) -> dict[str, dict[str, dict]]:
        """{backend: {object: {good_correct, good_total, broken_correct, broken_total, not_scripted}}}."""
        table: dict[str, dict[str, dict]] = {}
        for b in self.backends:
            table[b] = {}
            for name in dict.fromkeys(d.object_name for d in self.draws):
                rows = [o for o in self.outcomes if o.backend == b and o.object_name == name]
                ok = [o for o in rows if not o.not_scripted]
                good = [o for o in ok if o.kind == "good"]
                broken = [o for o in ok if o.kind != "good"]
                table[b][name] = {"good_correct": sum(o.correct for o in good), "good_total": len(good),
                                  "broken_correct": sum(o.correct for o in broken), "broken_total": len(broken),
                                  "not_scripted": len(rows) - len(ok),
                                  "wrong": sorted({o.kind for o in ok if not o.correct})}
        return table

    def agreement(self, a: str = "mujoco", b: str = "pybullet") -> dict[str, dict] | None:
        """TSR / SCR agreement of backends ``a`` and ``b`` on the trials both judged, overall and per kind."""
        if a not in self.backends or b not in self.backends:
            return None
        by = {(o.index, o.backend): o for o in self.outcomes}
        pairs = [(by[(d.index, a)], by[(d.index, b)]) for d in self.draws
                 if not by[(d.index, a)].error and not by[(d.index, b)].error]
        self._agreement_errors = sum(1 for d in self.draws if (by[(d.index, a)].error or by[(d.index, b)].error)
                                     and not by[(d.index, a)].not_scripted)

        def agree(ps):
            return {"n": len(ps), "tsr": sum(x.tsr == y.tsr for x, y in ps), "scr": sum(x.scr == y.scr for x, y in ps),
                    "both": sum(x.tsr == y.tsr and x.scr == y.scr for x, y in ps)}

        out = {"all": agree(pairs)}
        for k in KINDS:
            ps = [p for p in pairs if p[0].kind == k]
            if ps:
                out[k] = agree(ps)
        return out

    def to_dict(self) -> dict:
        return {"seed": self.seed, "backends": list(self.backends), "trials": len(self.draws), "wall_s": self.wall_s,
                "judge_version": _judge_version(), "per_kind": self.per_kind(), "per_object": self.per_object(),
                "agreement": self.agreement(),
                "draws": [asdict(d) for d in self.draws], "outcomes": [asdict(o) for o in self.outcomes]}

    def markdown(self) -> str:
        def pct(n: int, d: int) -> str:
            return f"{100.0 * n / d:.0f}%" if d else "-"

        exp = {k: " & ".join(f"{m} {'true' if v else 'false'}" for m, v in zip(("TSR", "SCR"), EXPECTED[k]) if v is not None)
               for k in KINDS}
        objects = list(dict.fromkeys(d.object_name for d in self.draws))
        scales = {d.object_name: d.object_scale for d in self.draws}
        scaled = ", ".join(f"{o} {scales[o]:.2f}" for o in objects if scales[o] != 1.0)
        lines = [f"Judge calibration: {len(self.draws)} randomised control trials, seed {self.seed}, "
                 f"backends {', '.join(self.backends)} ({self.wall_s:.0f} s wall), judge {_judge_version()}; "
                 f"{len(objects)} objects ({', '.join(objects)})" + (f", scaled to fit the scripted grasp: {scaled}" if scaled else "")
                 + ".", "",
                 "| backend | kind | expected | correct / total | TSR true | SCR true | failure categories | not scripted |",
                 "|---|---|---|---|---|---|---|---|"]
        for b, kinds in self.per_kind().items():
            tot_c = tot_n = 0
            for k, r in kinds.items():
                cats = ", ".join(f"{c} {n}" for c, n in sorted(r["categories"].items(), key=lambda x: -x[1]))
                lines.append(f"| {b} | {k} | {exp[k]} | {r['correct']} / {r['total']} ({pct(r['correct'], r['total'])}) | "
                             f"{r['tsr_true']} | {r['scr_true']} | {cats} | {r['not_scripted']} |")
                tot_c += r["correct"]
                tot_n += r["total"]
            lines.append(f"| {b} | **all** | | **{tot_c} / {tot_n} ({pct(tot_c, tot_n)})** | | | | |")
        lines += ["", "Per object (good: the good control judged a success; broken: every other kind judged as expected):", "",
                  "| object | scale | " + " | ".join(f"{b} good | {b} broken | {b} wrong kinds" for b in self.backends) + " |",
                  "|---|---|" + "---|---|---|" * len(self.backends)]
        po = self.per_object()
        for o in objects:
            cells = []
            for b in self.backends:
                r = po[b][o]
                cells += [f"{r['good_correct']} / {r['good_total']}", f"{r['broken_correct']} / {r['broken_total']}",
                          ", ".join(r["wrong"]) or "-"]
            lines.append(f"| {o} | {scales[o]:.2f} | " + " | ".join(cells) + " |")
        agr = self.agreement()
        if agr is not None:
            lines += ["", "MuJoCo-PyBullet agreement (same trials):", "",
                      "| kind | trials | TSR agree | SCR agree | both agree |", "|---|---|---|---|---|"]
            for k, r in agr.items():
                lines.append(f"| {k} | {r['n']} | {r['tsr']} ({pct(r['tsr'], r['n'])}) | {r['scr']} ({pct(r['scr'], r['n'])}) | "
                             f"{r['both']} ({pct(r['both'], r['n'])}) |")
        skipped = [o for o in self.outcomes if o.not_scripted and o.backend == self.backends[0]]
        if skipped:
            lines += ["", f"{len(skipped)} controls could not be scripted (left out of the rates): "
                      + "; ".join(f"#{o.index} {o.kind} on {o.object_name}: {o.error}" for o in skipped[:8])]
        errs = [o for o in self.outcomes if o.error and not o.not_scripted]
        if errs:
            lines += ["", f"{len(errs)} trial runs raised (counted wrong): "
                      + "; ".join(f"#{o.index} {o.backend}: {o.error}" for o in errs[:5])]
        return "\n".join(lines) + "\n"


#: log progress every this many trials
PROGRESS_EVERY = 20


def _progress(done: int, total: int, t0: float) -> None:
    if done % PROGRESS_EVERY == 0 or done == total:
        logger.info("calibration: %d / %d trials, %.0f s", done, total, time.perf_counter() - t0)


def _judge_version() -> str:
    try:
        from photohoi_bench.sim.grip import JUDGE_VERSION
    except ImportError:  # before the grip controller had a version
        return "judge-v1"
    return str(JUDGE_VERSION)


def run_calibration(trials: int = 200, backends=("mujoco", "pybullet"), seed: int = 0, *, workers: int = DEFAULT_WORKERS,
                    kinds: tuple[str, ...] = KINDS, mesh_dir: str | None = None,
                    objects: tuple[str, ...] | None = None, jsonl: str | None = None) -> CalibrationReport:
    """Run ``trials`` randomised control trials on every backend (see the module docstring).

    ``workers`` processes share the trials (1 = in this process); the draws and so the report do
    not depend on it. ``mesh_dir`` receives the box meshes (default: a temporary directory).
    ``jsonl``: every trial's outcomes are appended to this file as they come (one JSON object
    per line), so that a run stopped early still leaves its figures (:func:`report_from_jsonl`).
    """
    backends = tuple(backends)
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    draws = draw_trials(trials, seed, tuple(kinds), objects)
    tmp = None
    if mesh_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="photohoi_calibration_")
        mesh_dir = tmp.name
    t0 = time.perf_counter()
    payloads = [(d, backends, mesh_dir) for d in draws]
    sink = open(jsonl, "a") if jsonl else None

    def keep(r: list[TrialOutcome]) -> None:
        results.append(r)
        if sink is not None:
            sink.write(json.dumps({"seed": seed, "backends": list(backends), "draw": asdict(draws[r[0].index]),
                                   "outcomes": [asdict(o) for o in r]}) + "\n")
            sink.flush()
        _progress(len(results), len(payloads), t0)

    results: list[list[TrialOutcome]] = []
    try:
        if workers <= 1:
            for p in payloads:
                keep(_worker(p))
        else:
            import multiprocessing as mp

            ctx = mp.get_context("spawn")
            with ctx.Pool(workers) as pool:
                for r in pool.imap_unordered(_worker, payloads, chunksize=1):
                    keep(r)
    finally:
        if tmp is not None:
            tmp.cleanup()
        if sink is not None:
            sink.close()
    outcomes = sorted((o for r in results for o in r), key=lambda o: (o.index, backends.index(o.backend)))
    return CalibrationReport(seed, backends, draws, outcomes, time.perf_counter() - t0)


def report_from_jsonl(path: str, wall_s: float = float("nan"), mesh_dir: str | None = None) -> CalibrationReport:
    """The report of the trials recorded in ``path`` by ``run_calibration(jsonl=...)`` (a complete
    or a partial run: only the recorded draws are in it). Verdicts are re-scored against today's
    :data:`EXPECTED`, and :func:`check_control` is applied to the penetrating kinds (their
    controls are rebuilt, no physics), so a file recorded before either changed reads as a run
    of today's code would."""
    rows = [json.loads(line) for line in open(path) if line.strip()]
    if not rows:
        raise ValueError(f"{path}: no trials recorded")
    backends = tuple(rows[0]["backends"])
    draws = sorted((TrialDraw(**{**r["draw"], "object_xy": tuple(r["draw"]["object_xy"]),
                                 "target_xy": tuple(r["draw"]["target_xy"]),
                                 "box_dims": tuple(r["draw"]["box_dims"]) if r["draw"]["box_dims"] else None})
                    for r in rows), key=lambda d: d.index)
    from photohoi_bench.core.errors import SchemaError

    outcomes = [TrialOutcome(**o) for r in rows for o in r["outcomes"]]
    by_index = {d.index: d for d in draws}
    tmp = tempfile.TemporaryDirectory(prefix="photohoi_calibration_") if mesh_dir is None else None
    try:
        rejected: dict[int, str] = {}
        for d in draws:
            if d.kind in PENETRATING_KINDS:
                try:
                    scene, seq, _ = build_control(d, mesh_dir or tmp.name)
                    check_control(d, scene, seq)
                except SchemaError as exc:
                    rejected[d.index] = f"not scripted: {exc}"
    finally:
        if tmp is not None:
            tmp.cleanup()
    for o in outcomes:
        if o.index in rejected:
            o.not_scripted, o.error, o.correct = True, rejected[o.index], False
        elif not o.error:
            o.correct = _verdict_correct(by_index[o.index].kind, o.tsr, o.scr)
    outcomes.sort(key=lambda o: (o.index, backends.index(o.backend)))
    return CalibrationReport(int(rows[0]["seed"]), backends, draws, outcomes, wall_s)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--backends", default="mujoco,pybullet", help="comma-separated backend names")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    ap.add_argument("--kinds", default=",".join(KINDS), help="comma-separated control kinds")
    ap.add_argument("--objects", default="", help="comma-separated object ids or 'box' (default: every library object)")
    ap.add_argument("--json", action="store_true", help="print the full report (every trial) as JSON")
    ap.add_argument("--out", help="also write the markdown table to this file")
    ap.add_argument("--jsonl", help="append every trial's outcomes to this file as they come")
    ap.add_argument("--from-jsonl", help="no run: the report of the trials recorded in this file (a partial run too)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    logger.setLevel(logging.INFO)
    if args.from_jsonl:
        report = report_from_jsonl(args.from_jsonl)
    else:
        report = run_calibration(args.trials, tuple(b for b in args.backends.split(",") if b), args.seed,
                                 workers=args.workers, kinds=tuple(k for k in args.kinds.split(",") if k),
                                 objects=tuple(o for o in args.objects.split(",") if o) or None, jsonl=args.jsonl)
    md = report.markdown()
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w") as fh:
            fh.write(md)
    sys.stdout.write(json.dumps(report.to_dict(), indent=1) + "\n" if args.json else md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
