"""The grasp data engine: shapes -> optimised grasps -> physics validation -> labelled NPZ shards.

:func:`generate_dataset` walks the corpus (:mod:`~photohoi_bench.datagen.corpus`, interleaved
round-robin over objects and primitive kinds so that any prefix covers every category) and, per
shape:

1. builds the shape, its SDF grid (``metrics.geometric.prepare_object``: 2 mm, cached) and M
   area-uniform surface samples with normals and part labels;
2. derives the coarse affordance class of every sample for every action (``objects.affordance``) and the
   actions that apply to the shape;
3. spreads ``grasps_per_shape`` candidates over those actions and optimises them all in one
   batch (``synthesis.optimise_grasp_groups``, E_cpen against the object's CoACD hulls), then
   closes them onto the hulls (``synthesis.close_grasps``); ``pairs_per_shape`` more are
   placed across antipodal thumb-index pairs of the action's target parts and optimised with the
   thumb and index tips assigned to them (``synthesis.optimise_pair_groups``,
   :mod:`~photohoi_bench.datagen.pairs`), and ``wraps_per_shape`` scripted wraps are closed onto
   the hulls (:mod:`~photohoi_bench.datagen.wraps`);
4. measures every candidate (``synthesis.candidate_figures``); those that pass the geometric
   pre-filter (penetration of the skin <= 4 mm, of the collision capsules into the SDF <= 3 mm
   and into the hulls <= 2 mm, self-penetration <= 2 mm, above the table, >= 2 capsules
   touching the hulls with contact normals that can balance, ``opposition`` <= 0.5) are
   replayed in MuJoCo: the hold test, and for those that hold, the lift-and-shake test
   (``sim.grasp_tests``, object at the identity pose); the rest are rejected unreplayed;
5. keeps the grasps that pass both tests, with their validation figures, their geometric
   measures (IV cm^3 at 5 mm voxels, ID mm, CR %, the benchmark's own definitions) and their
   per-point contact maps (``labels.contact_map``);
6. writes one shard ``shards/<shape_id>.npz`` (atomically) and updates ``manifest.json``.

**Determinism**: shape i draws everything from ``SeedSequence([seed, i])`` (i = corpus index), the
optimiser uses no other randomness, and shards are written with fixed zip timestamps, so a shard
is byte-identical for a seed whatever the order, the number of workers, or interruptions.

**Resume**: a shape whose shard exists is not recomputed; the manifest is rebuilt from the shards.
A directory made with another generator config (anything but ``shapes``) is refused.

Shard arrays (M surface samples, K kept grasps, A = 6 actions in ``ACTIONS`` order):
``points`` (M, 3) f32, ``normals`` (M, 3) f32, ``point_parts`` (M,) i32, ``part_names`` (P,),
``affordance`` (A, M) i8 (0 avoid, 1 neutral, 2 target), ``actions_applicable`` (A,) bool,
``attempted`` (A,) / ``prefiltered`` (A,) / ``held`` (A,) / ``kept`` (A,) i64 counts,
``global_orient`` (K, 3), ``hand_pose`` (K, 45), ``transl`` (K, 3), ``scale`` (K,) f64 (MANO-style
params in the object's canonical frame), ``action`` (K,) i64, ``template`` (K,) str,
``contact_distance`` (K, M) f32 m, ``contact_prob`` (K, M) f32, ``energy_terms`` (K, T) f64
(``energy.TERM_NAMES`` order), ``energy_final`` (K,), ``iv_cm3`` / ``id_mm`` / ``cr_percent`` (K,),
``contact_points`` (K,) count of samples with contact_prob > 0.5, ``anchors_in_contact`` (K,),
``tips_in_contact`` (K, 5), ``palm_in_contact`` (K,), ``hold_displacement_m`` (K, 6),
``squeeze_displacement_m`` (K,), ``squeeze_contacts`` (K,), ``shake_max_displacement_m`` (K,),
``shake_final_displacement_m`` (K,), ``mass_kg`` (), ``shape`` () JSON of the ShapeSpec.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import math
import os
import time
import zipfile
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from photohoi_bench.core.errors import PhotoHOIError
from photohoi_bench.core.types import ACTIONS
from photohoi_bench.datagen.corpus import ShapeSpec, build_corpus, build_shape
from photohoi_bench.datagen.energy import TERM_NAMES
from photohoi_bench.datagen.labels import contact_map, sample_surface
from photohoi_bench.datagen.closing import _resolve_self, hull_set
from photohoi_bench.geometry import rotations as rot
from photohoi_bench.datagen.synthesis import (
    GraspProblem, OptConfig, OptResult, candidate_figures, close_grasps, optimise_grasp_groups, optimise_pair_groups,
    passes_prefilter, prefilter_failures,
)
from photohoi_bench.objects.affordance import AFFORDANCE_AVOID, AFFORDANCE_TARGET, affordance_classes, applicable_actions
from photohoi_bench.datagen.grasp_types import PUSH_TYPE, TYPE_PLANS, select_grasp_type
from photohoi_bench.datagen.pairs import PairConfig
from photohoi_bench.datagen.wraps import WrapConfig, support_plane, wrap_candidates

logger = logging.getLogger(__name__)

__all__ = [
    "DATASET_FORMAT", "DATASET_VERSION", "DATASET_VERSIONS", "DatasetError", "GENERATION_LOG", "GeneratorConfig",
    "Manifest", "STAGES", "V2", "V3", "dataset_stats", "generate_dataset", "generation_summary", "grasps_v3_config",
    "load_shard", "process_shape", "shape_order", "shard_counts",
]

DATASET_FORMAT = "photohoi-grasps"
DATASET_VERSION = "1.0"
#: generator versions (``GeneratorConfig.version``); v2 is the default so that its shards regenerate
V2, V3 = "grasps-v2", "grasps-v3"
DATASET_VERSIONS = (V2, V3)
MANIFEST = "manifest.json"
GENERATION_LOG = "generation_log.jsonl"  # one line per generate session (wall time, throughput)
SHARD_DIR = "shards"


class DatasetError(PhotoHOIError, ValueError):
    """A dataset directory that cannot be written or read as asked."""


@dataclass(frozen=True)
class GeneratorConfig:
    """Everything that decides a shard's content (``shapes`` only decides how many).

    grasps_per_shape: candidates optimised per shape (spread evenly over its applicable actions;
    the kept ones are those that pass physics). wraps_per_shape: scripted wrap candidates per
    shape (:mod:`~photohoi_bench.datagen.wraps`, spread the same way; 0 = none). sdf_pitch: of the
    shape's SDF grid (the energy's E_pen and the kept grasps' ID). n_points: M surface samples. corpus_*: corpus sizes
    (``build_corpus``). object_filter: restrict to these object ids (``"mug"``,
    ``"primitive:box"``); empty = all. friction: of the grasp tests. cache_dir: SDF/CoACD cache.

    version: the dataset version. ``"grasps-v2"`` (the default, so that v2 shards regenerate):
    candidates from every source on every shape, validated by the hold and lift-and-shake tests
    floating in the air. ``"grasps-v3"`` (:func:`grasps_v3_config`): the grasp type of each shape
    chosen from its parts and geometry (:mod:`~photohoi_bench.datagen.grasp_types`) decides the
    sources, their contact templates and target parts; validated on a table (the tabletop
    pick-up from the approach pre-shape with the judge's grip, then lift-and-shake) at
    ``friction`` and the object's mass x ``mass_factor``.
    """

    seed: int = 0
    grasps_per_shape: int = 32
    wraps_per_shape: int = 32
    pairs_per_shape: int = 64
    n_points: int = 2048
    sdf_pitch: float = 0.003  # 3 mm: 3.4x fewer cells than the measures' 2 mm; its exact band still covers 9 mm
    opt: OptConfig = field(default_factory=OptConfig)
    wrap: WrapConfig = field(default_factory=WrapConfig)
    pair: PairConfig = field(default_factory=PairConfig)
    corpus_variants_per_object: int = 40
    corpus_primitives_per_kind: int = 60
    object_filter: tuple[str, ...] = ()
    friction: float = 1.0
    cache_dir: str | None = None
    version: str = "grasps-v2"
    mass_factor: float = 1.0

    def __post_init__(self) -> None:
        if self.version not in DATASET_VERSIONS:
            raise DatasetError(f"GeneratorConfig.version: {self.version!r} not in {DATASET_VERSIONS}")
        if self.version == V2 and self.mass_factor != 1.0:
            raise DatasetError("GeneratorConfig.mass_factor: grasps-v2 validates at the object's own mass (1.0)")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["opt"] = self.opt.to_dict()
        d["wrap"] = self.wrap.to_dict()
        d["pair"] = self.pair.to_dict()
        d["object_filter"] = list(self.object_filter)
        d.pop("cache_dir")  # where the cache lives does not change the data
        if self.version == V2:
            # v2 manifests were written before these fields: a v2 config keeps its old dict
            d.pop("version")
            d.pop("mass_factor")
        return d


def grasps_v3_config(**overrides) -> GeneratorConfig:
    """The grasps-v3 generator config: grasp types per shape, validated at the hard corner of the
    protocol's randomisation (its lowest friction and heaviest mass factor,
    ``protocol.spec.Randomization``). ``overrides``: other GeneratorConfig fields."""
    from photohoi_bench.protocol.spec import Randomization

    corner = Randomization()
    base = {"version": V3, "friction": float(corner.friction_range[0]), "mass_factor": float(corner.mass_range[1]),
            # a shape uses two of the three sources (its type decides which): fewer of each than v2
            "grasps_per_shape": 16, "pairs_per_shape": 32, "wraps_per_shape": 32,
            # a wrap's palm must touch (a capsule within the contact distance): place it no farther off
            "wrap": replace(WrapConfig(), palm_gap=(WrapConfig().palm_gap[0], OptConfig().hull_contact_distance))}
    return GeneratorConfig(**(base | overrides))


@dataclass
class Manifest:
    """``manifest.json``: format, version, generator config, counts and the shard list."""

    format: str
    version: str
    config: dict
    shapes_requested: int
    counts: dict
    shards: list[dict]

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def load(path: str | os.PathLike) -> Manifest:
        path = Path(path)
        try:
            d = json.loads(path.read_text())
            if d.get("format") != DATASET_FORMAT:
                raise DatasetError(f"{path}: format {d.get('format')!r}, expected {DATASET_FORMAT!r}")
            return Manifest(d["format"], d["version"], d["config"], int(d["shapes_requested"]), d["counts"], d["shards"])
        except (OSError, json.JSONDecodeError, KeyError) as e:
            raise DatasetError(f"{path}: not a readable dataset manifest ({e})") from None


# ----------------------------------------------------------------------------------------------
# shards
# ----------------------------------------------------------------------------------------------
def _write_npz(path: Path, arrays: dict[str, np.ndarray]) -> str:
    """Write an NPZ with fixed timestamps (byte-identical for identical arrays), atomically;
    returns its sha256."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            data = io.BytesIO()
            np.lib.format.write_array(data, np.asarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, data.getvalue())
    raw = buf.getvalue()
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(raw)
    os.replace(tmp, path)
    return hashlib.sha256(raw).hexdigest()


def load_shard(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """All arrays of one shard (no pickles)."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


# ----------------------------------------------------------------------------------------------
# one shape
# ----------------------------------------------------------------------------------------------
def _grasp_parts(spec: ShapeSpec) -> tuple[str, ...]:
    if spec.source != "library":
        return ()
    from photohoi_bench.objects import get_object

    return tuple(get_object(spec.object_id).grasp_parts)


def _split(total: int, k: int) -> list[int]:
    return [total // k + (1 if i < total % k else 0) for i in range(k)]


#: the stages of :func:`process_shape` whose seconds ``timings`` collects
STAGES = ("shape", "hulls", "optimise", "close", "pairs", "wraps", "figures", "physics", "labels")


class _StageClock:
    """Adds the seconds since the last mark to ``timings[stage]`` (no-op without a dict)."""

    def __init__(self, timings: dict | None) -> None:
        self.timings, self.t = timings, time.perf_counter()

    def mark(self, stage: str) -> None:
        now = time.perf_counter()
        if self.timings is not None:
            self.timings[stage] = self.timings.get(stage, 0.0) + now - self.t
        self.t = now


def process_shape(spec: ShapeSpec, index: int, config: GeneratorConfig, *, validator=None,
                  timings: dict | None = None, rejections: dict | None = None) -> dict[str, np.ndarray]:
    """The shard arrays of one shape (module docstring). ``validator(rig, params, geom) ->
    (hold_result, shake_result or None)`` replaces the MuJoCo tests (for tests of this module).
    ``timings``, when given, gains the seconds spent in each of :data:`STAGES` (never in the shard:
    the shard is byte-identical for a seed, the clock is not). ``rejections``, when given, gains
    why candidates were not kept, per source (``"optimised"``, ``"pair"``, ``"wrap"``): a Counter of reason ->
    candidates, the reasons being ``"prefilter_rejected"`` (distinct candidates the pre-filter
    rejected), each of its criteria (``synthesis.prefilter_failures``; one candidate may fail
    several), ``"hold_test"``, ``"shake_test"``, ``"dropped:<reason>"`` for the draws dropped
    before physics (wraps: ``wraps.WrapCandidates.dropped``; pairs: ``no_pair``) and, for pairs,
    ``"unplaced"`` (placed without a clear roll, still optimised)."""
    import torch

    from photohoi_bench.hand import default_rig, forward, make_params
    from photohoi_bench.metrics.geometric import (
        contact_ratio, interpenetration_depth, interpenetration_volume, prepare_object,
    )

    torch.set_num_threads(1)
    clock = _StageClock(timings)
    if validator is None:
        validator = (_tabletop_validator(config.friction, config.mass_factor, _sim_config(config))
                     if config.version == V3 else _physics_validator(config.friction, _sim_config(config)))
    rig = default_rig()
    geom = build_shape(spec)
    obj = prepare_object(geom.mesh, sdf_pitch=config.sdf_pitch, cache_dir=config.cache_dir, name=spec.shape_id)
    rng = np.random.default_rng(np.random.SeedSequence([int(config.seed), int(index)]))
    pts, nrm, parts = sample_surface(geom.mesh, geom.face_labels, config.n_points, rng)
    sphere = geom.mesh.bounding_sphere.primitive
    problem = GraspProblem(obj.sdf, pts, nrm, np.asarray(sphere.center, dtype=np.float64), float(sphere.radius),
                           float(math.sqrt(geom.mesh.area / config.n_points)))
    clock.mark("shape")
    hulls = _collision_hulls(spec, geom, config)
    clock.mark("hulls")
    classes = {a: affordance_classes(a, pts, nrm, parts, geom.part_names, _grasp_parts(spec)) for a in ACTIONS}
    actions = applicable_actions(spec.object_id, classes)
    counts = {k: np.zeros(len(ACTIONS), dtype=np.int64) for k in ("attempted", "prefiltered", "held", "kept")}
    kept: dict[str, list] = {k: [] for k in ("params", "action", "template", "terms", "energy", "fig", "hold", "shake",
                                             "type")}
    v3 = config.version == V3
    shape_type, action_type, targets = _type_plan(spec, geom, parts, classes, actions, v3)
    groups, group_action, group_templates = [], [], []
    for action, n in zip(actions, _split(config.grasps_per_shape, max(1, len(actions)))):
        if n == 0:
            continue
        groups.append((targets[action], classes[action] == AFFORDANCE_AVOID, n, action == "push"))
        group_action.append(ACTIONS.index(action))
        plan = TYPE_PLANS.get(action_type[action])
        group_templates.append(plan.templates if plan is not None else None)
    batches = []  # (OptResult, per-candidate action index, pre-filter settings, source)
    if groups:
        res = optimise_grasp_groups(rig, problem, groups, rng, config.opt, hulls=hulls,
                                    group_templates=group_templates if v3 else None)
        clock.mark("optimise")
        res = close_grasps(rig, problem, res, groups, hulls, config.opt)
        clock.mark("close")
        batches.append((res, np.concatenate([np.full(g[2], a) for g, a in zip(groups, group_action)]), config.opt,
                        "optimised"))
    grasp_actions = [a for a in actions if a != "push" and (not v3 or TYPE_PLANS[action_type[a]].pairs)]
    if config.pairs_per_shape > 0 and grasp_actions:
        pair_groups, pair_action = [], []
        for action, n in zip(grasp_actions, _split(config.pairs_per_shape, len(grasp_actions))):
            if n:
                pair_groups.append((targets[action], classes[action] == AFFORDANCE_AVOID, n, False))
                pair_action.append(ACTIONS.index(action))
        res, made, dropped = optimise_pair_groups(rig, problem, pair_groups, rng, config.opt, config.pair, hulls=hulls)
        # requested pairs without a partner point count as attempted (their action's), like dropped wraps
        for (_, _, asked, _), (_, _, k, _), a in zip(pair_groups, made, pair_action):
            counts["attempted"][a] += asked - k
        if rejections is not None:
            # unplaced candidates are still optimised: they are counted, not dropped
            rejections.setdefault("pair", Counter()).update({"dropped:no_pair": dropped["no_pair"],
                                                             "unplaced": dropped["unplaced"]})
        if res is not None:
            res = close_grasps(rig, problem, res, made, hulls, config.opt)
            batches.append((res, np.concatenate([np.full(m[2], a) for m, a in zip(made, pair_action)]), config.opt, "pair"))
        clock.mark("pairs")
    wrap_actions = [a for a in actions if not v3 or _wraps_for(a, shape_type, action_type)]
    if config.wraps_per_shape > 0 and wrap_actions:
        res = _wrap_batch(rig, spec, geom, problem, classes, wrap_actions, config, rng, counts, hulls,
                          None if rejections is None else rejections.setdefault("wrap", Counter()),
                          targets=targets if v3 else None)
        if res is not None:
            # the opposition test predicts the hold test of optimised candidates, not of wraps
            # (6 of 7 cup wraps held with opposition up to 0.75): physics decides for them
            batches.append((*res, replace(config.opt, max_opposition=float("inf")), "wrap"))
        clock.mark("wraps")
    for res, cand_action, prefilter, source in batches:
        fig = candidate_figures(rig, problem, res, hulls, config.opt)
        ok = passes_prefilter(fig, prefilter)
        why = None if rejections is None else rejections.setdefault(source, Counter())
        if why is not None:
            why.update({reason: int(failed.sum()) for reason, failed in prefilter_failures(fig, prefilter).items()})
        cand_type = [action_type[ACTIONS[int(a)]] for a in cand_action]
        if v3:
            # a wrap is a power grasp: its palm must be on the object
            palmless = np.array([TYPE_PLANS[t].require_palm if t in TYPE_PLANS else False for t in cand_type]) \
                & ~fig["palm_contact"]
            if why is not None:
                why["no_palm_contact"] += int(palmless.sum())
            ok = ok & ~palmless
        if why is not None:
            why["prefilter_rejected"] += int((~ok).sum())
        clock.mark("figures")
        np.add.at(counts["attempted"], cand_action, 1)
        np.add.at(counts["prefiltered"], cand_action[ok], 1)
        for b in np.flatnonzero(ok):
            a = int(cand_action[b])
            p = make_params(res.params.hand_pose[b:b + 1], res.params.global_orient[b:b + 1], res.params.transl[b:b + 1])
            hold, shake = validator(rig, p, geom)
            counts["held"][a] += int(hold.passed)
            if not (hold.passed and shake is not None and shake.passed):
                if why is not None:
                    why[("pickup_test" if v3 else "hold_test") if not hold.passed else "shake_test"] += 1
                continue
            counts["kept"][a] += 1
            kept["params"].append(p)
            kept["action"].append(a)
            kept["template"].append(res.templates[b])
            kept["terms"].append([float(res.terms[t][b]) if t in res.terms else float("nan") for t in TERM_NAMES])
            kept["energy"].append(float(res.history[-1, b]))
            kept["fig"].append({k: v[b] for k, v in fig.items()})
            kept["hold"].append(hold)
            kept["shake"].append(shake)
            kept["type"].append(cand_type[b])
        clock.mark("physics")
    k = len(kept["params"])
    m = config.n_points
    out: dict[str, np.ndarray] = {
        "shape": np.array(json.dumps(spec.to_dict(), sort_keys=True)),
        "corpus_index": np.array(index, dtype=np.int64),
        "points": pts.astype(np.float32), "normals": nrm.astype(np.float32), "point_parts": parts.astype(np.int32),
        "part_names": np.array(geom.part_names, dtype=str),
        "affordance": np.stack([classes[a] for a in ACTIONS]).astype(np.int8),
        "actions_applicable": np.array([a in actions for a in ACTIONS]),
        "mass_kg": np.array(geom.mass_kg),
        **counts,
    }
    if k:
        gop = np.concatenate([p.global_orient for p in kept["params"]])
        hp = np.concatenate([p.hand_pose for p in kept["params"]])
        tr = np.concatenate([p.transl for p in kept["params"]])
        params = make_params(hp, gop, tr)
        verts = forward(rig, params).vertices
        faces = np.asarray(rig.faces)
        dist = np.zeros((k, m), dtype=np.float32)
        prob = np.zeros((k, m), dtype=np.float32)
        for i in range(k):
            d, c = contact_map(pts, verts[i], faces)
            dist[i], prob[i] = d, c
        iv = interpenetration_volume(verts, faces, obj) * 1e6
        idm = interpenetration_depth(verts, obj) * 1e3
        cr = contact_ratio(verts, obj) * 100.0
    else:
        gop = hp = tr = None
        dist = prob = np.zeros((0, m), dtype=np.float32)
        iv = idm = cr = np.zeros(0)
    fig = kept["fig"]
    out.update({
        "global_orient": gop if k else np.zeros((0, 3)), "hand_pose": hp if k else np.zeros((0, 45)),
        "transl": tr if k else np.zeros((0, 3)), "scale": np.ones(k),
        "action": np.array(kept["action"], dtype=np.int64), "template": np.array(kept["template"], dtype="<U16"),
        "contact_distance": dist, "contact_prob": prob,
        "energy_terms": np.array(kept["terms"], dtype=np.float64).reshape(k, len(TERM_NAMES)),
        "energy_final": np.array(kept["energy"], dtype=np.float64),
        "iv_cm3": np.asarray(iv, np.float64), "id_mm": np.asarray(idm, np.float64), "cr_percent": np.asarray(cr, np.float64),
        "contact_points": (prob > 0.5).sum(axis=1).astype(np.int64),
        "anchors_in_contact": np.array([f["anchors_in_contact"] for f in fig], dtype=np.int64),
        "tips_in_contact": np.array([f["tips_in_contact"] for f in fig], dtype=bool).reshape(k, 5),
        "palm_in_contact": np.array([f["palm_in_contact"] for f in fig], dtype=bool),
        "max_penetration_m": np.array([f["max_penetration_m"] for f in fig], dtype=np.float64),
        "capsule_penetration_m": np.array([f["capsule_penetration_m"] for f in fig], dtype=np.float64),
        "shake_max_displacement_m": np.array([s.max_displacement_m for s in kept["shake"]], dtype=np.float64),
        "shake_final_displacement_m": np.array([s.final_displacement_m for s in kept["shake"]], dtype=np.float64),
    })
    if not v3:
        out.update({
            "hold_displacement_m": np.array([h.per_direction_displacement_m for h in kept["hold"]], dtype=np.float64).reshape(k, 6),
            "squeeze_displacement_m": np.array([h.squeeze_displacement_m for h in kept["hold"]], dtype=np.float64),
            "squeeze_contacts": np.array([h.squeeze_contacts for h in kept["hold"]], dtype=np.int64),
        })
    else:  # the first test is the tabletop pick-up: there are no hold-test figures
        pick = kept["hold"]
        out.update({
            "shape_grasp_type": np.array(shape_type),
            "grasp_type": np.array(kept["type"], dtype="<U16"),
            "digits_in_contact": np.array([f["digit_contacts"] for f in fig], dtype=bool).reshape(k, 5),
            "palm_capsule_contact": np.array([f["palm_contact"] for f in fig], dtype=bool),
            "pickup_rise_m": np.array([r.rise_m for r in pick], dtype=np.float64),
            "pickup_approach_displacement_m": np.array([r.approach_displacement_m for r in pick], dtype=np.float64),
            "pickup_grasp_displacement_m": np.array([r.grasp_displacement_m for r in pick], dtype=np.float64),
            "pickup_max_slip_m": np.array([r.max_slip_m for r in pick], dtype=np.float64),
            "validation_friction": np.array(config.friction), "validation_mass_factor": np.array(config.mass_factor),
            "validation_mass_kg": np.array(geom.mass_kg * config.mass_factor),
        })
    clock.mark("labels")
    return out


def _type_plan(spec: ShapeSpec, geom, parts: np.ndarray, classes: dict, actions, v3: bool):
    """(shape's grasp type or "", action -> grasp type or "", action -> (M,) target mask).

    v2: no types, the action's targets. v3: push candidates are of type ``PUSH_TYPE``; the other
    actions get the shape's type (:func:`~photohoi_bench.datagen.grasp_types.select_grasp_type`)
    with the action's targets narrowed to the type's parts; an action whose targets hold none of
    them (a mug's hand-over leaves the handle free) takes the type of the shape without its
    handle, on its own targets."""
    targets = {a: classes[a] == AFFORDANCE_TARGET for a in ACTIONS}
    if not v3:
        return "", {a: "" for a in ACTIONS}, targets
    grasp_parts = _grasp_parts(spec)
    shape_type = select_grasp_type(geom, grasp_parts)
    names = np.array(geom.part_names)[parts]
    types = {}
    for a in ACTIONS:
        if a == "push":
            types[a] = PUSH_TYPE
            continue
        t = shape_type
        narrowed = targets[a] & np.isin(names, TYPE_PLANS[t].parts) if TYPE_PLANS[t].parts else targets[a]
        if not narrowed.any():
            t = select_grasp_type(geom, grasp_parts, exclude_handle=True)
            narrowed = targets[a] & np.isin(names, TYPE_PLANS[t].parts) if TYPE_PLANS[t].parts else targets[a]
            if not narrowed.any():
                narrowed = targets[a]
        types[a], targets[a] = t, narrowed
    return shape_type, types, targets


def _wraps_for(action: str, shape_type: str, action_type: dict) -> bool:
    """v3: scripted wraps for the actions whose type uses them, and for push on a shape a hand wraps."""
    t = shape_type if action == "push" else action_type[action]
    return bool(TYPE_PLANS[t].wraps) if t in TYPE_PLANS else False


def _wrap_batch(rig, spec: ShapeSpec, geom, problem: GraspProblem, classes: dict, actions, config: GeneratorConfig,
                rng: np.random.Generator, counts: dict, hulls, dropped: Counter | None = None, targets: dict | None = None):
    """The scripted wrap candidates of every applicable action as one OptResult (energy terms
    are not optimised: history/terms hold NaN) and their action indices; draws dropped before
    physics count as attempted (and, by reason, in ``dropped`` as ``"dropped:<reason>"``)."""
    from photohoi_bench.hand import euler_to_hand_pose, make_params
    from photohoi_bench.hand.grasping import hull_planes
    from photohoi_bench.sim.scene_model import geometry_body_spec

    body = geometry_body_spec(spec.shape_id, geom.mesh, geom.density_kg_m3, np.eye(3), np.zeros(3), _sim_config(config))
    verts = np.vstack(body.hull_vertices)
    planes = hull_planes(body.hull_vertices, body.hull_faces) + [support_plane(config.wrap.table_clearance)]
    parts = []
    for action, n in zip(actions, _split(config.wraps_per_shape, len(actions))):
        if n == 0:
            continue
        target = classes[action] == AFFORDANCE_TARGET if targets is None else targets[action]
        c = wrap_candidates(rig, verts, planes, problem.points, problem.normals, target, n, rng, config.wrap)
        a = ACTIONS.index(action)
        counts["attempted"][a] += sum(c.dropped.values())
        if dropped is not None:
            dropped.update({f"dropped:{reason}": k for reason, k in c.dropped.items()})
        parts.append((c, a))
    parts = [(c, a) for c, a in parts if len(c.templates)]
    if not parts:
        return None
    euler = np.concatenate([c.euler for c, _ in parts])
    go = np.concatenate([c.global_orient for c, _ in parts])
    tr = np.concatenate([c.transl for c, _ in parts])
    if config.version == V3:
        euler, tr = _palm_first(rig, body, rot.axis_angle_to_matrix(go), tr, hulls, config.opt.close)
    else:
        # close_fingers closes each finger alone: open the ones that closed into a neighbour
        euler = _resolve_self(rig, euler, rot.axis_angle_to_matrix(go), tr, hulls, config.opt.close)
    params = make_params(euler_to_hand_pose(rig, euler), go, tr)
    n = len(euler)
    res = OptResult(params, euler, tuple(t for c, _ in parts for t in c.templates), np.full((1, n), np.nan), {})
    return res, np.concatenate([np.full(len(c.templates), a) for c, a in parts])


def _palm_first(rig, body, wrist_r: np.ndarray, wrist_t: np.ndarray, hulls, close) -> tuple[np.ndarray, np.ndarray]:
    """grasps-v3 power grasps: (euler (n, 15, 3), wrist positions (n, 3)) of n wraps re-closed
    palm first. The flat hand moves along its palm normal until its palm capsules are
    ``close.palm_gap`` from the object's hulls (no other capsule closer than ``close.finger_gap``;
    curled fingers would touch first and hold the palm off), then every finger closes onto the
    hulls and the support (``closing``'s step 3 and self-collision pass)."""
    from photohoi_bench.datagen.closing import _cap_meta, _close, _open, capsule_clearance
    from photohoi_bench.hand.constants import FINGER_JOINTS

    obj = hull_set(body.hull_vertices, body.hull_faces, table=False)
    lim = rig.limits[1:]
    flat = np.broadcast_to(np.clip(np.zeros((15, 3)), lim[..., 0], lim[..., 1]), (len(wrist_t), 15, 3)).copy()
    clear = capsule_clearance(rig, flat, wrist_r, wrist_t, obj)  # (n, C)
    joint = _cap_meta(rig)[0]
    palm, thumb = joint == 0, np.isin(joint, FINGER_JOINTS["thumb"])
    shift = np.minimum(clear[:, palm].min(1) - close.palm_gap, clear[:, ~palm & ~thumb].min(1) - close.finger_gap)
    wrist_t = wrist_t + shift[:, None] * -wrist_r[:, :, 1]  # along the palm normal (hand -y)
    # the thumb (in front of the flat palm) opens out of the object first, then everything closes
    euler = _close(rig, _open(rig, flat, wrist_r, wrist_t, hulls, close), wrist_r, wrist_t, hulls, close)
    return _resolve_self(rig, euler, wrist_r, wrist_t, hulls, close), wrist_t


def _sim_config(config: GeneratorConfig):
    """The physics settings of the grasp tests: the defaults, with the generator's cache (where
    the CoACD hulls are kept does not change them)."""
    from photohoi_bench.sim.contract import SimConfig

    return SimConfig(cache_dir=config.cache_dir)


def _collision_hulls(spec: ShapeSpec, geom, config: GeneratorConfig):
    """The halfspaces of the hulls the grasp tests collide (the same CoACD pieces, memoised)."""
    from photohoi_bench.sim.scene_model import geometry_body_spec

    body = geometry_body_spec(spec.shape_id, geom.mesh, geom.density_kg_m3, np.eye(3), np.zeros(3), _sim_config(config))
    return hull_set(body.hull_vertices, body.hull_faces, config.opt.close.table_clearance)


def _tabletop_validator(friction: float, mass_factor: float, sim_config):
    """grasps-v3: the grasp as the protocol uses it. The object rests on a table; the hand comes
    in from the approach pre-shape, closes, engages the judge's grip and lifts
    (``sim.grasp_tests.pickup_test``); a grasp that picked the object up is then carried:
    lift-and-shake (10 cm up, 2 cm at 2 Hz along x and y). Both at ``friction`` and the object's
    mass x ``mass_factor`` (its density scaled: mass and inertia scale together)."""
    def validate(rig, params, geom):
        from photohoi_bench.sim.grasp_tests import lift_and_shake_test, pickup_test

        heavy = replace(geom, density_kg_m3=geom.density_kg_m3 * mass_factor)
        pick = pickup_test(rig, params, heavy, np.eye(4), friction=friction, config=sim_config)
        if not pick.passed:
            return pick, None
        return pick, lift_and_shake_test(rig, params, heavy, np.eye(4), friction=friction, config=sim_config)
    return validate


def _physics_validator(friction: float, sim_config):
    def validate(rig, params, geom):
        from photohoi_bench.sim.grasp_tests import hold_test, lift_and_shake_test

        # a failing grasp's figures are not kept: stop at its first failing direction
        hold = hold_test(rig, params, geom, np.eye(4), friction=friction, config=sim_config, fail_fast=True)
        if not hold.passed:
            return hold, None
        return hold, lift_and_shake_test(rig, params, geom, np.eye(4), friction=friction, config=sim_config)
    return validate


# ----------------------------------------------------------------------------------------------
# the dataset
# ----------------------------------------------------------------------------------------------
def shape_order(config: GeneratorConfig) -> list[tuple[int, ShapeSpec]]:
    """(corpus index, spec) in generation order: round-robin over object ids / primitive kinds."""
    corpus = build_corpus(seed=config.seed, variants_per_object=config.corpus_variants_per_object,
                          primitives_per_kind=config.corpus_primitives_per_kind)
    groups: dict[str, list[tuple[int, ShapeSpec]]] = {}
    for i, s in enumerate(corpus):
        if config.object_filter and s.object_id not in config.object_filter:
            continue
        groups.setdefault(s.object_id, []).append((i, s))
    out = []
    for r in range(max((len(g) for g in groups.values()), default=0)):
        for g in groups.values():
            if r < len(g):
                out.append(g[r])
    return out


def _summary(arrays: dict[str, np.ndarray], spec: ShapeSpec, file: str, sha: str) -> dict:
    return {"file": file, "sha256": sha, "shape_id": spec.shape_id, "object_id": spec.object_id,
            "category": spec.category, "attempted": arrays["attempted"].tolist(), "prefiltered": arrays["prefiltered"].tolist(),
            "held": arrays["held"].tolist(), "kept": arrays["kept"].tolist()}


def shard_counts(shards: list[dict]) -> dict:
    """Totals of per-shard summaries (as the manifest holds them): shapes, shapes with grasps,
    attempted / pre-filtered / held / kept, and the same per category and per action."""
    def per(key: str, field_: str) -> dict:
        out: dict = {}
        for s in shards:
            for a, action in enumerate(ACTIONS):
                name = s[key] if key != "action" else action
                row = out.setdefault(name, {"attempted": 0, "prefiltered": 0, "held": 0, "kept": 0})
                row[field_] += int(s[field_][a])
        return out

    by_cat: dict = {}
    by_action: dict = {}
    for f in ("attempted", "prefiltered", "held", "kept"):
        for k, v in per("category", f).items():
            by_cat.setdefault(k, {}).update({f: v[f]})
        for k, v in per("action", f).items():
            by_action.setdefault(k, {}).update({f: v[f]})
    total = {f: sum(sum(s[f]) for s in shards) for f in ("attempted", "prefiltered", "held", "kept")}
    return {"shapes": len(shards), "shapes_with_grasps": sum(1 for s in shards if sum(s["kept"]) > 0),
            **total, "by_category": by_cat, "by_action": by_action}


def _work(args):
    index, spec, config, path = args
    timings: dict = {}
    arrays = process_shape(spec, index, config, timings=timings)
    sha = _write_npz(Path(path), arrays)
    return index, _summary(arrays, spec, f"{SHARD_DIR}/{Path(path).name}", sha), timings


@dataclass
class _SessionLog:
    """One line of ``generation_log.jsonl``: what one call of :func:`generate_dataset` made and how
    long it took (wall clock, with its worker count). Not part of the data (shards and manifest are
    deterministic; this is not), but the throughput figure comes from it."""

    workers: int
    started_at: str
    git_commit: str | None
    t0: float = field(default_factory=time.perf_counter)
    shapes: int = 0
    attempted: int = 0
    kept: int = 0
    stage_seconds: dict = field(default_factory=dict)

    def add(self, summary: dict, timings: dict) -> None:
        self.shapes += 1
        self.attempted += int(sum(summary["attempted"]))
        self.kept += int(sum(summary["kept"]))
        for k, v in timings.items():
            self.stage_seconds[k] = self.stage_seconds.get(k, 0.0) + float(v)

    def write(self, path: Path, *, complete: bool) -> None:
        from photohoi_bench.core.provenance import utc_now

        wall = time.perf_counter() - self.t0
        row = {"started_at": self.started_at, "finished_at": utc_now(),
               "complete": complete, "workers": self.workers, "git_commit": self.git_commit, "wall_s": round(wall, 3),
               "shapes": self.shapes, "attempted": self.attempted, "kept": self.kept,
               "kept_per_min": round(60.0 * self.kept / wall, 3) if wall > 0 else None,
               "stage_seconds": {k: round(v, 3) for k, v in sorted(self.stage_seconds.items())}}
        with open(path, "a") as f:
            f.write(json.dumps(row, sort_keys=True) + "\n")


def generate_dataset(out_dir: str | os.PathLike, *, shapes: int, grasps_per_shape: int, seed: int,
                     resume: bool = True, progress: bool = True, workers: int = 1,
                     config: GeneratorConfig | None = None, validator=None) -> Manifest:
    """Generate (or resume) a dataset of the first ``shapes`` shapes of the generation order.

    ``config`` overrides the other generator settings (its seed / grasps_per_shape are replaced
    by the arguments). ``validator`` replaces the MuJoCo tests (tests only; needs workers=1).
    Raises :class:`DatasetError` when ``out_dir`` holds a dataset of another config, or holds
    shards and ``resume`` is False.
    """
    from dataclasses import replace

    if shapes < 1 or grasps_per_shape < 1:
        raise DatasetError(f"shapes and grasps_per_shape must be >= 1, got {shapes}, {grasps_per_shape}")
    config = replace(config or GeneratorConfig(), seed=int(seed), grasps_per_shape=int(grasps_per_shape))
    out = Path(out_dir)
    (out / SHARD_DIR).mkdir(parents=True, exist_ok=True)
    manifest_path = out / MANIFEST
    if manifest_path.exists():
        old = Manifest.load(manifest_path)
        if old.config != json.loads(json.dumps(config.to_dict())):
            raise DatasetError(f"{manifest_path}: made with another generator config; use a new directory")
        if not resume:
            raise DatasetError(f"{out}: already holds a dataset and resume=False")
    order = shape_order(config)[:shapes]
    if len(order) < shapes:
        logger.warning("only %d shapes match the corpus/filter (asked %d)", len(order), shapes)
    summaries: dict[int, dict] = {}
    todo = []
    for index, spec in order:
        path = out / SHARD_DIR / f"{spec.shape_id}.npz"
        if resume and path.exists():
            try:
                arrays = load_shard(path)
                sha = hashlib.sha256(path.read_bytes()).hexdigest()
                summaries[index] = _summary(arrays, spec, f"{SHARD_DIR}/{path.name}", sha)
                continue
            except (OSError, ValueError, KeyError, zipfile.BadZipFile):
                logger.warning("recomputing unreadable shard %s", path)
        todo.append((index, spec, config, str(path)))

    def write_manifest() -> Manifest:
        shards = [summaries[i] for i, _ in order if i in summaries]
        man = Manifest(DATASET_FORMAT, DATASET_VERSION, config.to_dict(), shapes, shard_counts(shards), shards)
        tmp = manifest_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(man.to_dict(), indent=1, sort_keys=True))
        os.replace(tmp, manifest_path)
        return man

    bar = None
    if progress:
        try:
            import sys

            from tqdm import tqdm

            bar = tqdm(total=len(order), initial=len(order) - len(todo), desc="shapes", unit="shape", file=sys.stderr)
        except ImportError:
            bar = None
    from photohoi_bench.core.provenance import git_commit, utc_now

    session = _SessionLog(workers=max(1, workers if validator is None else 1), started_at=utc_now(),
                          git_commit=git_commit())
    complete = False
    write_manifest()
    try:
        if workers <= 1 or validator is not None:
            for index, spec, cfg, path in todo:
                timings: dict = {}
                arrays = process_shape(spec, index, cfg, validator=validator, timings=timings)
                sha = _write_npz(Path(path), arrays)
                summaries[index] = _summary(arrays, spec, f"{SHARD_DIR}/{Path(path).name}", sha)
                session.add(summaries[index], timings)
                write_manifest()
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(kept=sum(sum(s["kept"]) for s in summaries.values()))
        else:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
                futures = [pool.submit(_work, t) for t in todo]
                for fut in as_completed(futures):
                    index, summary, timings = fut.result()
                    summaries[index] = summary
                    session.add(summary, timings)
                    write_manifest()
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix(kept=sum(sum(s["kept"]) for s in summaries.values()))
        complete = True
    finally:
        if bar is not None:
            bar.close()
        if session.shapes:
            session.write(out / GENERATION_LOG, complete=complete)
    man = write_manifest()
    if session.shapes:
        wall = time.perf_counter() - session.t0
        logger.info("generated %d shapes in %.1f s: %d valid grasps (%.1f per min on %d workers)", session.shapes, wall,
                    session.kept, 60.0 * session.kept / max(wall, 1e-9), session.workers)
    return man


# ----------------------------------------------------------------------------------------------
# stats
# ----------------------------------------------------------------------------------------------
def _dist(x: np.ndarray) -> dict:
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return {"n": 0}
    q = np.percentile(x, [5, 25, 50, 75, 95])
    return {"n": int(x.size), "mean": float(x.mean()), "std": float(x.std()), "min": float(x.min()),
            "p5": float(q[0]), "p25": float(q[1]), "median": float(q[2]), "p75": float(q[3]), "p95": float(q[4]),
            "max": float(x.max())}


def generation_summary(dir: str | os.PathLike) -> dict:
    """Totals of ``generation_log.jsonl`` (every generate session that made shards): wall seconds,
    shapes, attempted and kept candidates, valid grasps per minute of wall time, and the seconds
    (summed over workers) and share of each stage of :func:`process_shape`. Empty sessions list
    for a dataset made before the log existed."""
    path = Path(dir) / GENERATION_LOG
    sessions = [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []
    wall = sum(r["wall_s"] for r in sessions)
    kept = sum(r["kept"] for r in sessions)
    stages: dict[str, float] = {}
    for r in sessions:
        for k, v in r["stage_seconds"].items():
            stages[k] = stages.get(k, 0.0) + v
    busy = sum(stages.values())
    return {"sessions": sessions, "wall_s": wall, "shapes": sum(r["shapes"] for r in sessions),
            "attempted": sum(r["attempted"] for r in sessions), "kept": kept,
            "kept_per_min": 60.0 * kept / wall if wall > 0 else None,
            "stage_seconds": stages, "stage_share": {k: v / busy for k, v in stages.items()} if busy > 0 else {}}


def dataset_stats(dir: str | os.PathLike) -> dict:
    """Yield per category and action, distributions of IV / ID / CR / contact counts of the kept
    grasps, and grasp types per action (JSON-ready)."""
    root = Path(dir)
    man = Manifest.load(root / MANIFEST)
    cols: dict[str, list] = {k: [] for k in ("iv_cm3", "id_mm", "cr_percent", "contact_points", "anchors_in_contact",
                                             "action", "palm_in_contact", "fingers", "shake_max_displacement_m")}
    templates: list[str] = []
    for s in man.shards:
        z = load_shard(root / s["file"])
        for k in ("iv_cm3", "id_mm", "cr_percent", "contact_points", "anchors_in_contact", "action", "palm_in_contact",
                  "shake_max_displacement_m"):
            cols[k].append(z[k])
        cols["fingers"].append(z["tips_in_contact"].sum(axis=1))
        templates.extend(z["template"].tolist())
    cat = {k: np.concatenate(v) if v else np.zeros(0) for k, v in cols.items()}

    def with_yield(rows: dict) -> dict:
        return {k: {**v, "yield": (v["kept"] / v["attempted"]) if v.get("attempted") else 0.0} for k, v in rows.items()}

    by_action_type = {}
    for a, action in enumerate(ACTIONS):
        sel = cat["action"] == a
        tmpl = [t for t, s in zip(templates, sel) if s]
        by_action_type[action] = {
            "kept": int(sel.sum()),
            "fingers_in_contact_mean": float(cat["fingers"][sel].mean()) if sel.any() else None,
            "palm_contact_share": float(cat["palm_in_contact"][sel].mean()) if sel.any() else None,
            "cr_percent_mean": float(cat["cr_percent"][sel].mean()) if sel.any() else None,
            "templates": {t: tmpl.count(t) for t in sorted(set(tmpl))},
        }
    c = man.counts
    extra = {}
    if man.config.get("version") == V3:
        from photohoi_bench.datagen.mix import dataset_mix

        extra["grasp_mix"] = dataset_mix(root)  # palm share and digits in contact, overall and per grasp type
    return extra | {
        "generation": generation_summary(root),
        "format": man.format, "version": man.version, "shapes": c["shapes"], "shapes_with_grasps": c["shapes_with_grasps"],
        "attempted": c["attempted"], "prefiltered": c["prefiltered"], "held": c["held"], "kept": c["kept"],
        "yield": c["kept"] / c["attempted"] if c["attempted"] else 0.0,
        "by_category": with_yield(c["by_category"]), "by_action": with_yield(c["by_action"]),
        "iv_cm3": _dist(cat["iv_cm3"]), "id_mm": _dist(cat["id_mm"]), "cr_percent": _dist(cat["cr_percent"]),
        "contact_points": _dist(cat["contact_points"]), "anchors_in_contact": _dist(cat["anchors_in_contact"]),
        "shake_max_displacement_mm": _dist(cat["shake_max_displacement_m"] * 1e3),
        "grasp_types_by_action": by_action_type,
    }
