"""ObMan-style simulation displacement in MuJoCo, and the metric registry."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from photohoi_bench.hand import default_rig, make_params
from photohoi_bench.metrics.registry import METRICS
from photohoi_bench.metrics.simulation_displacement import (
    free_fall_distance,
    grasp_simulation_displacement,
    simulation_displacement,
)

BLOCK = trimesh.creation.box((0.04, 0.04, 0.04))


def _cage(offset=(0.0, 0.0, 0.0)):
    """Capsules (r = 5 mm) under and on two sides of the 4 cm block centred at the origin."""
    r, h = 0.005, 0.025
    start, end = [], []
    for y in (-0.015, 0.0, 0.015):
        start.append([-0.03, y, -h])
        end.append([0.03, y, -h])
    for x in (-h, h):
        for z in (-0.01, 0.01):
            start.append([x, -0.03, z])
            end.append([x, 0.03, z])
    o = np.asarray(offset)
    return np.array(start) + o, np.array(end) + o, np.full(len(start), r)


def test_no_hand_is_free_fall():
    res = simulation_displacement([BLOCK], object_mesh=BLOCK)
    assert res.displacement_m == pytest.approx(free_fall_distance(), rel=0.02)
    assert res.displacement_cm == pytest.approx(10.73, abs=0.2)


def test_enclosing_capsules_hold_the_block():
    assert simulation_displacement([BLOCK], object_mesh=BLOCK, hand_capsules=_cage()).displacement_cm < 0.5
    pose = np.eye(4)
    pose[:3, 3] = [0.3, 0.1, 0.8]
    moved = simulation_displacement([BLOCK], object_mesh=BLOCK, object_pose=pose, hand_capsules=_cage(pose[:3, 3]))
    assert moved.displacement_cm < 0.5


def test_rig_far_away_does_not_hold():
    rig = default_rig()
    res = grasp_simulation_displacement(rig, make_params(transl=np.array([0.0, 0.0, 0.5])), BLOCK, object_hulls=[BLOCK])
    assert res.displacement_m == pytest.approx(free_fall_distance(), rel=0.02)


def test_registry_declares_units_and_direction():
    expected = {"iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm", "sim_displacement_cm", "tsr", "scr"}
    assert expected <= set(METRICS.names())
    for name in METRICS.names():
        meta = METRICS.metadata(name)
        assert isinstance(meta["unit"], str) and meta["unit"]
        assert isinstance(meta["higher_is_better"], bool)
        assert meta["description"]
        assert callable(METRICS.get(name))
    assert METRICS.metadata("iv_cm3")["higher_is_better"] is False
    assert METRICS.metadata("tsr")["higher_is_better"] is True
