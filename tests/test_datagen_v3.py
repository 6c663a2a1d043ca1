"""grasps-v3 (issue 19 part 1): grasp types per shape, tabletop validation at the hard corner of
the protocol's randomisation, the mix against human grasps."""

from __future__ import annotations

import types

import numpy as np
import pytest

from photohoi_bench.core.types import ACTIONS
from photohoi_bench.datagen import GeneratorConfig
from photohoi_bench.datagen.dataset import V2, V3, DatasetError, _tabletop_validator, _type_plan, grasps_v3_config, \
    process_shape, shape_order
from photohoi_bench.datagen.grasp_types import TYPE_PLANS, select_grasp_type
from photohoi_bench.datagen.labels import sample_surface
from photohoi_bench.datagen.synthesis import OptConfig
from photohoi_bench.objects import build_object, get_object
from photohoi_bench.objects.affordance import affordance_classes, applicable_actions
from photohoi_bench.protocol.spec import Randomization



def _geom_and_plan(object_id: str):
    from photohoi_bench.datagen.corpus import ShapeSpec

    model = get_object(object_id)
    geom = build_object(object_id)
    spec = ShapeSpec(f"0-{object_id}", "library", object_id, model.category, dict(geom.params), 1.0)
    pts, nrm, parts = sample_surface(geom.mesh, geom.face_labels, 1024, np.random.default_rng(0))
    classes = {a: affordance_classes(a, pts, nrm, parts, geom.part_names, tuple(model.grasp_parts)) for a in ACTIONS}
    actions = applicable_actions(object_id, classes)
    shape_type, action_type, targets = _type_plan(spec, geom, parts, classes, actions, True)
    return geom, parts, shape_type, action_type, targets


@pytest.mark.parametrize("object_id, expected", [
    ("mug", "handle"), ("plate", "rim"), ("tray", "rim"), ("bowl", "rim"), ("can", "wrap"), ("bottle", "wrap"),
    ("apple", "wrap"), ("knife", "precision"), ("spoon", "precision"), ("marker", "precision"),
])
def test_grasp_type_is_chosen_per_shape_from_parts_and_geometry(object_id, expected):
    geom = build_object(object_id)
    assert select_grasp_type(geom, tuple(get_object(object_id).grasp_parts)) == expected


def test_a_mug_is_held_by_its_handle_and_a_plate_by_its_rim():
    geom, parts, shape_type, action_type, targets = _geom_and_plan("mug")
    names = np.array(geom.part_names)[parts]
    assert shape_type == "handle"
    for action in ("pick_up", "place", "pour"):
        assert action_type[action] == "handle" and targets[action].any()
        assert set(names[targets[action]]) == {"handle"}
    # hand-over leaves the handle to the receiver: the giver wraps the body
    assert action_type["hand_over"] == "wrap" and "handle" not in set(names[targets["hand_over"]])
    assert action_type["push"] == "push"
    geom, parts, shape_type, action_type, targets = _geom_and_plan("plate")
    names = np.array(geom.part_names)[parts]
    assert shape_type == "rim" and set(names[targets["pick_up"]]) == {"rim"}
    assert TYPE_PLANS["rim"].pairs and not TYPE_PLANS["rim"].wraps


def test_v3_validates_at_the_hard_corner_of_the_protocol(monkeypatch):
    corner = Randomization()
    cfg = grasps_v3_config()
    assert cfg.version == V3
    assert cfg.friction == min(corner.friction_range) and cfg.mass_factor == max(corner.mass_range)
    seen = []

    def fake_pickup(rig, params, geom, pose, *, friction, config):
        seen.append(("pickup", friction, geom.density_kg_m3))
        return types.SimpleNamespace(passed=True)

    def fake_shake(rig, params, geom, pose, *, friction, config):
        seen.append(("shake", friction, geom.density_kg_m3))
        return types.SimpleNamespace(passed=True)

    import photohoi_bench.sim.grasp_tests as gt

    monkeypatch.setattr(gt, "pickup_test", fake_pickup)
    monkeypatch.setattr(gt, "lift_and_shake_test", fake_shake)
    geom = build_object("can")
    _tabletop_validator(cfg.friction, cfg.mass_factor, None)(None, None, geom)
    assert [s[0] for s in seen] == ["pickup", "shake"]  # on the table first, then carried
    for _, friction, density in seen:
        assert friction == pytest.approx(0.7)
        assert density == pytest.approx(geom.density_kg_m3 * 1.25)


def test_v2_config_is_unchanged_so_its_shards_stay_reproducible():
    d = GeneratorConfig().to_dict()
    assert "version" not in d and "mass_factor" not in d and d["friction"] == 1.0
    assert grasps_v3_config().to_dict()["version"] == V3
    with pytest.raises(DatasetError):
        GeneratorConfig(version="grasps-v9")
    with pytest.raises(DatasetError):
        GeneratorConfig(version=V2, mass_factor=1.25)


def _fake_pickup_validator(calls):
    """Every third call fails the pick-up, every fourth the carry (no physics: fast); records
    (picked up, carried) per call."""
    def validate(rig, params, geom):
        k = len(calls) + 1
        picked, carried = k % 3 != 0, k % 4 != 0
        calls.append((picked, picked and carried))
        pick = types.SimpleNamespace(passed=picked, rise_m=0.1, approach_displacement_m=0.0,
                                     grasp_displacement_m=0.0, max_slip_m=0.0)
        shake = types.SimpleNamespace(passed=carried, max_displacement_m=0.0, final_displacement_m=0.0)
        return pick, (shake if picked else None)
    return validate


def test_a_wrap_shape_slice_keeps_palm_grasps_and_accounts_for_its_candidates(tmp_path):
    # few optimiser steps: the wraps are what this test is about
    cfg = grasps_v3_config(opt=OptConfig(steps=10), n_points=256, object_filter=("primitive:box",),
                           cache_dir=str(tmp_path / "c"), grasps_per_shape=2, pairs_per_shape=6, wraps_per_shape=12)
    index, spec = shape_order(cfg)[1]  # a 4 x 7 x 14 cm box
    rejections: dict = {}
    calls: list = []
    out = process_shape(spec, index, cfg, validator=_fake_pickup_validator(calls), rejections=rejections)
    assert str(out["shape_grasp_type"]) == "wrap"
    # a wrap shape gets no antipodal pinches; its grasps are wraps and power grasps
    assert "pair" not in rejections and set(rejections) == {"optimised", "wrap"}
    n = len(calls)
    assert n == out["prefiltered"].sum() >= 2
    total = {k: sum(r.get(k, 0) for r in rejections.values()) for k in ("pickup_test", "shake_test", "prefilter_rejected")}
    assert total["pickup_test"] == sum(not p for p, _ in calls) == out["prefiltered"].sum() - out["held"].sum()
    assert total["shake_test"] == sum(p and not c for p, c in calls)
    assert out["kept"].sum() == sum(c for _, c in calls) == n - total["pickup_test"] - total["shake_test"]
    dropped = sum(v for r in rejections.values() for k, v in r.items() if k.startswith("dropped:"))
    assert out["attempted"].sum() == dropped + total["prefilter_rejected"] + n == 2 + 12
    k = len(out["grasp_type"])
    assert k == out["kept"].sum() > 0
    wraps = out["grasp_type"] == "wrap"
    assert wraps.any() and out["palm_capsule_contact"][wraps].all()  # a wrap touches with the palm
    assert out["digits_in_contact"].shape == (k, 5)
    assert float(out["validation_friction"]) == pytest.approx(0.7)
    assert float(out["validation_mass_kg"]) == pytest.approx(1.25 * float(out["mass_kg"]))
    assert "hold_displacement_m" not in out and out["pickup_rise_m"].shape == (k,)


def test_human_link_contacts_finger_order_matches_the_keypoints(human_grasps_dir):
    from photohoi_bench.datagen.mix import LINK_DIGITS, human_digits, link_order_check, mix_of

    order = link_order_check(human_grasps_dir)
    assert all(order[d] == d for d in LINK_DIGITS if order[d] != "constant")
    assert sum(order[d] == d for d in LINK_DIGITS) >= 4
    z = np.load(human_grasps_dir / "dexycb-train.npz")
    mix = mix_of(z["link_contacts"][:, 0] > 0, human_digits(z["link_contacts"]))
    assert mix["n"] == len(z["link_contacts"]) and sum(mix["digits_histogram"]) == mix["n"]
    assert mix["digits_mean"] > 3  # people hold with most of their fingers
