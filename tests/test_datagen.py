"""The grasp data engine (issue 5): corpus, energies, generation, resume, physics re-check."""

from __future__ import annotations

import json
import types
from dataclasses import replace

import numpy as np
import pytest

from photohoi_bench.datagen import GeneratorConfig, dataset_stats, generate_dataset, load_shard
from photohoi_bench.datagen.corpus import build_corpus, build_shape, is_held_out, protocol_instances, ShapeSpec
from photohoi_bench.datagen.dataset import DATASET_FORMAT, DATASET_VERSION, DatasetError, STAGES, shape_order
from photohoi_bench.datagen.labels import sample_surface
from photohoi_bench.datagen.synthesis import GraspProblem, OptConfig, optimise_grasps
from photohoi_bench.objects.affordance import AFFORDANCE_AVOID, AFFORDANCE_TARGET, affordance_classes
from photohoi_bench.objects import get_object

FAST = OptConfig(steps=30)
PRIMS = ("primitive:box", "primitive:cylinder", "primitive:sphere")


def test_corpus_has_1000_distinct_shapes_without_protocol_instances():
    corpus = build_corpus()
    assert len(corpus) >= 1000
    assert len({s.key for s in corpus}) == len(corpus)
    assert {s.category for s in corpus} >= {"container", "utensil", "primitive"}
    instances = protocol_instances()
    assert instances
    keys = {s.key for s in corpus}
    for object_id, params, scale in instances:
        assert ShapeSpec("x", "library", object_id, "", params, scale).key not in keys
        assert is_held_out(ShapeSpec("x", "library", object_id, "", params, scale), instances)
    assert not any(is_held_out(s, instances) for s in corpus)


def test_shapes_carry_part_labels():
    corpus = build_corpus(variants_per_object=1, primitives_per_kind=1)
    for spec in corpus[::5]:
        g = build_shape(spec)
        assert g.mesh.is_watertight and g.mesh.volume > 0
        assert g.face_labels.shape == (len(g.mesh.faces),) and g.face_labels.max() < len(g.part_names)
        assert abs(g.mesh.bounds[0, 2]) < 1e-9


def test_affordance_rules_follow_parts():
    g = build_shape(ShapeSpec("m", "library", "mug", "container", get_object("mug").default_params(), 1.0))
    pts, nrm, lab = sample_surface(g.mesh, g.face_labels, 2048, np.random.default_rng(0))
    names = np.array(g.part_names)[lab]
    use = affordance_classes("use", pts, nrm, lab, g.part_names, get_object("mug").grasp_parts)
    pour = affordance_classes("pour", pts, nrm, lab, g.part_names, get_object("mug").grasp_parts)
    place = affordance_classes("place", pts, nrm, lab, g.part_names, get_object("mug").grasp_parts)
    assert np.all(names[use == AFFORDANCE_TARGET] == "handle")
    assert np.all(pour[names == "rim"] == AFFORDANCE_AVOID)
    assert np.all(place[pts[:, 2] < 0.005] == AFFORDANCE_AVOID)


def _problem(spec):
    from photohoi_bench.metrics.geometric import prepare_object

    g = build_shape(spec)
    obj = prepare_object(g.mesh)
    pts, nrm, lab = sample_surface(g.mesh, g.face_labels, 1024, np.random.default_rng(1))
    s = g.mesh.bounding_sphere.primitive
    return g, GraspProblem(obj.sdf, pts, nrm, np.asarray(s.center), float(s.radius), float(np.sqrt(g.mesh.area / 1024))), lab


def test_energy_decreases_over_optimisation():
    spec = next(s for _, s in shape_order(GeneratorConfig(object_filter=("primitive:box",))))
    g, problem, lab = _problem(spec)
    cls = affordance_classes("pick_up", problem.points, problem.normals, lab, g.part_names, ())
    res = optimise_grasps(__import__("photohoi_bench.hand", fromlist=["default_rig"]).default_rig(), problem,
                          cls == AFFORDANCE_TARGET, cls == AFFORDANCE_AVOID, 6, np.random.default_rng(0), FAST)
    assert res.history.shape == (FAST.steps + 1, 6)
    # history rows are the full-weight energy (force closure included from step 0), so they compare
    assert np.all(res.history[-1] < res.history[0])
    assert np.median(res.history[-1]) < 0.5 * np.median(res.history[0])


def _fake_validator(calls):
    """Accept every pre-filtered candidate (keeps these tests fast and independent of physics)."""
    def validate(rig, params, geom):
        calls.append(1)
        hold = types.SimpleNamespace(passed=True, per_direction_displacement_m=np.zeros(6), squeeze_displacement_m=0.0,
                                     squeeze_contacts=1)
        shake = types.SimpleNamespace(passed=True, max_displacement_m=0.0, final_displacement_m=0.0)
        return hold, shake
    return validate


def _config(tmp_path):
    return GeneratorConfig(opt=FAST, n_points=512, object_filter=PRIMS, cache_dir=str(tmp_path / "cache"), wraps_per_shape=0,
                           pairs_per_shape=4)


def test_generation_is_deterministic_valid_and_resumable(tmp_path):
    cfg = _config(tmp_path)
    calls: list = []
    a = generate_dataset(tmp_path / "a", shapes=3, grasps_per_shape=6, seed=3, progress=False, config=cfg,
                         validator=_fake_validator(calls))
    b = generate_dataset(tmp_path / "b", shapes=3, grasps_per_shape=6, seed=3, progress=False, config=cfg,
                         validator=_fake_validator([]))
    files_a = sorted((tmp_path / "a" / "shards").glob("*.npz"))
    assert len(files_a) == 3
    for fa in files_a:
        assert fa.read_bytes() == (tmp_path / "b" / "shards" / fa.name).read_bytes()
    # a valid manifest
    man = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert man["format"] == DATASET_FORMAT and man["version"] == DATASET_VERSION
    assert man["config"]["seed"] == 3 and man["config"]["grasps_per_shape"] == 6
    assert man["counts"]["shapes"] == 3 and man["counts"]["attempted"] == 3 * (6 + 4)  # pairs not found count too
    kept = 0
    for s in man["shards"]:
        z = load_shard(tmp_path / "a" / s["file"])
        assert sum(s["kept"]) == len(z["action"]) == len(z["hand_pose"]) == len(z["contact_prob"])
        assert z["contact_prob"].shape[1:] == (512,) and z["affordance"].shape == (6, 512)
        assert np.all(z["max_penetration_m"] <= cfg.opt.max_penetration)
        assert np.all((z["contact_prob"] >= 0) & (z["contact_prob"] <= 1))
        kept += len(z["action"])
    assert kept == man["counts"]["kept"] == a.counts["kept"] == len(calls)
    assert a.to_dict() == b.to_dict()
    # interruption: a lost shard (and a stale manifest) -> only that shape is recomputed
    lost = files_a[1]
    before = {f.name: f.stat().st_mtime_ns for f in files_a if f != lost}
    original = lost.read_bytes()
    lost.unlink()
    calls.clear()
    c = generate_dataset(tmp_path / "a", shapes=3, grasps_per_shape=6, seed=3, progress=False, config=cfg,
                         validator=_fake_validator(calls))
    assert lost.read_bytes() == original
    assert {f.name: f.stat().st_mtime_ns for f in files_a if f != lost} == before
    assert c.to_dict() == a.to_dict() and len(c.shards) == 3
    # extending resumes too; another config is refused
    generate_dataset(tmp_path / "a", shapes=4, grasps_per_shape=6, seed=3, progress=False, config=cfg,
                     validator=_fake_validator([]))
    assert len(list((tmp_path / "a" / "shards").glob("*.npz"))) == 4
    # training on the extended dataset's first 3 shapes sees exactly the 3-shape dataset
    from photohoi_bench.training.photohoi_data import load_training_set

    first = load_training_set(tmp_path / "a", max_shapes=3)
    assert len(first.shape_ids) == 3 and first.num_grasps == a.counts["kept"]
    assert first.manifest["counts"] == a.counts and first.manifest["shards"] == a.shards
    assert load_training_set(tmp_path / "a").manifest["counts"]["shapes"] == 4
    with pytest.raises(DatasetError, match="fewer than the 5 asked"):
        load_training_set(tmp_path / "a", max_shapes=5)
    with pytest.raises(DatasetError):
        generate_dataset(tmp_path / "a", shapes=4, grasps_per_shape=7, seed=3, progress=False, config=cfg)
    stats = dataset_stats(tmp_path / "a")
    assert stats["shapes"] == 4 and set(stats["by_action"]) >= {"pick_up", "place"}
    # the generation log: one line per session that made shards (the refused call made none)
    gen = stats["generation"]
    assert [r["shapes"] for r in gen["sessions"]] == [3, 1, 1] and all(r["complete"] for r in gen["sessions"])
    assert gen["sessions"][0]["kept"] == a.counts["kept"] and gen["sessions"][0]["attempted"] == 3 * (6 + 4)
    assert gen["wall_s"] > 0 and gen["kept_per_min"] == pytest.approx(60.0 * gen["kept"] / gen["wall_s"])
    assert {"shape", "hulls", "optimise", "close", "figures", "physics", "labels"} <= set(gen["stage_seconds"]) <= set(STAGES)
    assert sum(gen["stage_share"].values()) == pytest.approx(1.0)


def test_kept_grasps_pass_the_hold_test_when_rechecked(tmp_path):
    from photohoi_bench.hand import default_rig, make_params
    from photohoi_bench.sim.grasp_tests import hold_test, lift_and_shake_test

    cfg = replace(_config(tmp_path), opt=OptConfig(steps=60), object_filter=("primitive:box", "primitive:cylinder"),
                  wraps_per_shape=12)
    man = generate_dataset(tmp_path / "d", shapes=2, grasps_per_shape=12, seed=1, progress=False, config=cfg)
    assert man.counts["attempted"] == 2 * (12 + 12 + 4)  # optimised, scripted wraps and antipodal pairs per shape
    rig = default_rig()
    n = 0
    for s in man.shards:
        z = load_shard(tmp_path / "d" / s["file"])
        geom = build_shape(ShapeSpec.from_dict(json.loads(str(z["shape"]))))
        for i in range(len(z["action"])):
            p = make_params(z["hand_pose"][i:i + 1], z["global_orient"][i:i + 1], z["transl"][i:i + 1])
            hold = hold_test(rig, p, geom, np.eye(4))
            assert hold.passed
            # the stored validation figures are the re-check's (the tests are deterministic)
            assert np.allclose(hold.per_direction_displacement_m, z["hold_displacement_m"][i])
            assert z["max_penetration_m"][i] <= cfg.opt.max_penetration
            assert z["capsule_penetration_m"][i] <= cfg.opt.max_capsule_penetration
            n += 1
        if len(z["action"]):
            p = make_params(z["hand_pose"][:1], z["global_orient"][:1], z["transl"][:1])
            assert lift_and_shake_test(rig, p, geom, np.eye(4)).passed
    assert n >= 3, f"only {n} of 48 candidates on a box and a cylinder were kept"
    assert man.counts["kept"] == n
    templates = {str(t) for s in man.shards for t in load_shard(tmp_path / "d" / s["file"])["template"]}
    assert templates & {"wrap_side", "wrap_top"}, f"no scripted wrap kept ({templates})"
    assert templates - {"wrap_side", "wrap_top"}, f"no optimised grasp kept ({templates})"


def test_prefilter_failures_name_exactly_the_candidates_the_prefilter_rejects():
    from photohoi_bench.datagen.synthesis import passes_prefilter, prefilter_failures

    rng = np.random.default_rng(0)
    n = 400
    fig = {"max_penetration_m": rng.uniform(0, 0.008, n), "self_penetration_m": rng.uniform(0, 0.004, n),
           "capsule_penetration_m": rng.uniform(0, 0.006, n), "min_height_m": rng.uniform(-0.004, 0.01, n),
           "hull_penetration_m": rng.uniform(0, 0.004, n), "capsule_contacts": rng.integers(0, 5, n),
           "opposition": rng.uniform(0, 1, n)}
    fig["opposition"][:3] = np.nan  # an undefined figure fails, as in the plain comparison
    fails = prefilter_failures(fig)
    ok = passes_prefilter(fig)
    assert np.array_equal(ok, ~np.logical_or.reduce(list(fails.values())))
    assert 0 < ok.sum() < n and not ok[:3].any() and fails["opposition"][:3].all()
    o = OptConfig()
    plain = ((fig["max_penetration_m"] <= o.max_penetration) & (fig["self_penetration_m"] <= o.max_self_penetration)
             & (fig["capsule_penetration_m"] <= o.max_capsule_penetration) & (fig["min_height_m"] >= o.min_height)
             & (fig["hull_penetration_m"] <= o.max_hull_penetration) & (fig["capsule_contacts"] >= o.min_capsule_contacts)
             & (fig["opposition"] <= o.max_opposition))
    assert np.array_equal(ok, plain)
    # the figures without the hulls' (grasp_figures only): anchors and an opposing contact instead
    bare = {k: fig[k] for k in ("max_penetration_m", "self_penetration_m", "capsule_penetration_m", "min_height_m")}
    bare["max_penetration_m"] = bare["max_penetration_m"].copy()
    bare["max_penetration_m"][3] = np.nan
    bare.update(anchors_in_contact=rng.integers(0, 4, n), tips_in_contact=rng.random((n, 5)) < 0.5,
                palm_in_contact=rng.random(n) < 0.3)
    fails = prefilter_failures(bare)
    assert {"anchor_contacts", "no_opposing_contact"} <= set(fails) and "opposition" not in fails
    ok = passes_prefilter(bare)
    assert np.array_equal(ok, ~np.logical_or.reduce(list(fails.values()))) and not ok[3] and fails["penetration"][3]
    plain = ((bare["max_penetration_m"] <= o.max_penetration) & (bare["self_penetration_m"] <= o.max_self_penetration)
             & (bare["capsule_penetration_m"] <= o.max_capsule_penetration) & (bare["min_height_m"] >= o.min_height)
             & (bare["anchors_in_contact"] >= o.min_contacts) & (bare["tips_in_contact"][:, 0] | bare["palm_in_contact"]))
    assert np.array_equal(ok, plain) and 0 < ok.sum() < n


def test_rejections_account_for_every_candidate_that_reached_physics(tmp_path):
    from photohoi_bench.datagen.dataset import process_shape

    cfg = replace(_config(tmp_path), wraps_per_shape=8, grasps_per_shape=8)
    index, spec = shape_order(cfg)[0]

    def validator(calls):
        def validate(rig, params, geom):  # odd calls fail the hold test, calls 2, 6, 10, ... the shake test
            calls.append(1)
            k = len(calls)
            hold = types.SimpleNamespace(passed=k % 2 == 0, per_direction_displacement_m=np.zeros(6),
                                         squeeze_displacement_m=0.0, squeeze_contacts=1)
            shake = types.SimpleNamespace(passed=k % 4 != 2, max_displacement_m=0.0, final_displacement_m=0.0)
            return hold, (shake if hold.passed else None)
        return validate

    rejections: dict = {}
    calls: list = []
    out = process_shape(spec, index, cfg, validator=validator(calls), rejections=rejections)
    assert set(rejections) == {"optimised", "wrap", "pair"}
    n = len(calls)
    assert n == out["prefiltered"].sum() >= 2
    total = {k: sum(r.get(k, 0) for r in rejections.values()) for k in ("hold_test", "shake_test", "prefilter_rejected")}
    assert total["hold_test"] == (n + 1) // 2 and total["shake_test"] == (n + 2) // 4 > 0
    assert out["kept"].sum() + total["hold_test"] + total["shake_test"] == n
    # every attempted candidate is accounted for: dropped before physics, rejected by the pre-filter, or replayed
    dropped = sum(v for r in rejections.values() for k, v in r.items() if k.startswith("dropped:"))
    assert out["attempted"].sum() == dropped + total["prefilter_rejected"] + n
    assert rejections["optimised"]["prefilter_rejected"] <= cfg.grasps_per_shape
    for source in rejections.values():  # a rejected candidate fails at least one criterion
        criteria = sum(v for k, v in source.items() if k not in ("prefilter_rejected", "hold_test", "shake_test", "unplaced")
                       and not k.startswith("dropped:"))
        assert criteria >= source["prefilter_rejected"]
    # the shard does not depend on whether the reasons were collected
    again = process_shape(spec, index, cfg, validator=validator([]))
    assert out.keys() == again.keys()
    for k in out:
        nan_ok = out[k].dtype.kind == "f"  # the wraps' energy terms are NaN (not optimised)
        assert np.array_equal(out[k], again[k], equal_nan=nan_ok), k


def test_benchmark_slice_accounts_for_its_candidates_by_source(tmp_path):
    from photohoi_bench.datagen.benchmark import run_slice

    cfg = replace(_config(tmp_path), object_filter=("primitive:sphere",), grasps_per_shape=2, pairs_per_shape=6,
                  wraps_per_shape=4)
    res = run_slice(cfg, 0, 1)
    (row,) = res["rows"]
    assert row["attempted"] == res["attempted"] == 2 + 6 + 4
    assert res["kept"] == row["kept"] == sum(row["kept_by_action"].values())
    assert 0 <= res["kept_pairs"] + res["kept_wraps"] <= res["kept"] <= res["held"] <= res["prefiltered"]
    assert res["kept_pairs"] > 0  # a sphere within the hand's span: its antipodal pinches hold
    assert set(res["rejections"]) == {"optimised", "pair", "wrap"}
    assert res["wall_s"] > 0 and res["stages"]["pairs"] > 0
