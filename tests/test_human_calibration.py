"""The human-grasp calibration of the judge (metrics/human_calibration.py) on two real grasps."""

from __future__ import annotations

import json

import pytest

from photohoi_bench.metrics.human_calibration import failure_reasons, run_calibration, summarize, write_report
from photohoi_bench.sim.grip import JUDGE_VERSION

pytest.importorskip("mujoco")

#: one grasp each of two boxes (008_pudding_box, 009_gelatin_box): few CoACD hulls, fast when cold
GRASPS = (116, 134)
#: the shape fit's error on captured labels is a couple of millimetres; 5 mm would mean a broken fit
MAX_FIT_ERROR_MM = 5.0


def test_failure_reasons_name_the_failing_test():
    ok_hold = {"passed": True, "diverged": False, "squeeze_contacts": 9, "squeeze_displacement_m": 0.001,
               "directions": ["+x"], "per_direction_passed": [True]}
    row = {"hold": ok_hold, "shake": {"passed": True},
           "pickup": {"passed": False, "diverged": False, "approach_displacement_m": 0.05, "rise_m": 0.0}}
    assert failure_reasons(row) == ["pick-up: the approaching hand knocked the object"]
    row["hold"] = dict(ok_hold, passed=False, per_direction_passed=[False])
    assert failure_reasons(row)[0] == "hold: slips under load (+x)"
    row["hold"] = dict(ok_hold, passed=False, squeeze_contacts=0)
    assert failure_reasons(row)[0] == "hold: no contact after the squeeze"


def test_calibration_runs_on_two_human_grasps(human_grasps_dir, tmp_path):
    doc = run_calibration(human_grasps_dir, indices=GRASPS, grips=("judge",))
    assert doc["judge_version"] == JUDGE_VERSION and doc["n_grasps"] == len(GRASPS)
    rows = doc["rows"]
    assert [r["grasp"] for r in rows] == list(GRASPS) and all("error" not in r for r in rows)
    for r in rows:
        assert r["fit_error_mm"] < MAX_FIT_ERROR_MM
        assert r["cr_percent"] >= 0 and r["iv_cm3"] >= 0 and r["id_mm"] >= 0
        g = r["grips"]["judge"]
        all_passed = g["hold"]["passed"] and g["shake"]["passed"] and g["pickup"]["passed"]
        assert (g["reasons"] == []) == all_passed  # every failure has a reason, a pass none
        assert g["hold"]["mass_kg"] == pytest.approx(r["mass_kg"], rel=1e-6)  # the real mass
    s = summarize(doc)["judge"]
    assert s["overall"]["n"] == len(GRASPS) and set(s["per_object"]) == {"008_pudding_box", "009_gelatin_box"}
    out = tmp_path / "human.md"
    write_report(doc, out, "test")
    text = out.read_text()
    assert f"judge: {JUDGE_VERSION}" in text and "| 008_pudding_box |" in text
    assert json.loads(out.with_suffix(".json").read_text())["summary"]["judge"]["overall"]["n"] == len(GRASPS)
