"""real-photo-v1 trial specs: deterministic, hash-derived, independent of workers; the store's schema."""

import concurrent.futures as cf
import math
import multiprocessing as mp

import numpy as np
import pytest

from photohoi_bench.core.errors import SchemaError
from photohoi_bench.core.types import TrialConditions, TrialResult, TrialSpec
from photohoi_bench.protocol.spec import PROTOCOLS, REAL_PHOTO_V1, Protocol, parse_trial_id, scene_pool
from photohoi_bench.protocol.store import RESULT_COLUMNS, ResultsStore, RunNotFoundError
from photohoi_bench.recover.scene_files import load_scene


def _specs(n_per: int = 3) -> list[dict]:
    return [s.to_dict() for s in REAL_PHOTO_V1.trial_specs(n_per)]


def _spec_dict(args) -> dict:
    obj, i = args
    return REAL_PHOTO_V1.trial_spec(obj, i).to_dict()


def test_specs_identical_across_derivations_and_do_not_touch_the_global_rng():
    np.random.seed(123)
    expected_next = np.random.RandomState(123).random_sample()
    a = _specs()
    assert np.random.random_sample() == expected_next  # the derivation used no global RNG
    fresh = Protocol(REAL_PHOTO_V1.protocol_id, REAL_PHOTO_V1.seed, REAL_PHOTO_V1.objects)
    b = [s.to_dict() for s in fresh.trial_specs(3)]
    assert a == b
    assert len(a) == 20 * 3 and len({s["trial_id"] for s in a}) == len(a)


def test_specs_independent_of_worker_count_and_order():
    keys = [(o, i) for o in REAL_PHOTO_V1.objects[:6] for i in range(2)]
    serial = [_spec_dict(k) for k in keys]
    with cf.ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("spawn")) as pool:
        parallel = list(pool.map(_spec_dict, reversed(keys)))[::-1]
    assert serial == parallel


def test_trial_ids_and_pool():
    spec = REAL_PHOTO_V1.trial_spec("mug", 7, method="heuristic-grasp-v1")
    assert spec.trial_id == "real-photo-v1/mug/007" and spec.method == "heuristic-grasp-v1"
    assert parse_trial_id(spec.trial_id) == ("real-photo-v1", "mug", 7)
    assert REAL_PHOTO_V1.spec_for("real-photo-v1/mug/007", "heuristic-grasp-v1").to_dict() == spec.to_dict()
    with pytest.raises(SchemaError):
        parse_trial_id("mug-7")
    with pytest.raises(SchemaError):
        REAL_PHOTO_V1.trial_spec("teapot", 0)
    assert "real-photo-v1" in PROTOCOLS and len(REAL_PHOTO_V1.objects) == 20
    pool = scene_pool()
    for obj in REAL_PHOTO_V1.objects:
        assert len(pool[obj]) >= 2, obj
    # the chosen scene/instruction really has the object as its interaction object
    for s in REAL_PHOTO_V1.trial_specs(4):
        scene = load_scene(s.scene_id)
        task = scene.instruction(s.instruction_id).task
        assert scene.object(task.interaction_object).object_id == s.object_id


def test_randomisation_ranges_and_variety():
    r = REAL_PHOTO_V1.randomization
    specs = list(REAL_PHOTO_V1.trial_specs(10))
    c = [s.conditions for s in specs]
    assert all(isinstance(x, TrialConditions) for x in c)
    assert all(abs(x.object_position_jitter[:2]).max() <= r.position_jitter_m and x.object_position_jitter[2] == 0 for x in c)
    assert all(abs(math.degrees(x.object_yaw_jitter)) <= r.yaw_jitter_deg for x in c)
    assert {x.scale_factor for x in c} <= set(r.scale_factors) and len({x.scale_factor for x in c}) > 1
    assert all(r.mass_range[0] <= x.mass_factor <= r.mass_range[1] for x in c)
    assert all(r.friction_range[0] <= x.friction <= r.friction_range[1] for x in c)
    assert all(abs(x.recovery_position_noise).max() <= r.recovery_clip_sd * r.recovery_position_sd_m + 1e-12 for x in c)
    assert len({x.sampler_seed for x in c}) == len(c)
    assert len({(s.object_id, s.scene_id, s.instruction_id) for s in specs}) > 40  # scenes and variants vary
    assert len({s.seed for s in specs}) == len(specs)


def test_store_schema_roundtrip_and_idempotent_put(tmp_path):
    spec = REAL_PHOTO_V1.trial_spec("can", 0, "m")
    ok = TrialResult(spec.trial_id, "m", True, True, {"iv_cm3": 0.5, "id_mm": float("nan")})
    with ResultsStore(tmp_path / "r.sqlite") as store:
        store.create_run("r1", protocol="real-photo-v1", methods=["m"], seed=1, trials_per_object=1, objects=["can", "mug"],
                         config={}, versions={}, git_commit=None)
        assert store.put_result("r1", spec, ok) is True
        assert store.put_result("r1", spec, ok) is False  # primary key: never duplicated
        spec2 = REAL_PHOTO_V1.trial_spec("mug", 0, "m")
        bad = TrialResult(spec2.trial_id, "m", False, False, {}, "synthesis", "boom")
        store.put_result("r1", spec2, bad, "trials/m/mug/000.json")
        df = store.to_dataframe("r1")
        assert list(df.columns) == list(RESULT_COLUMNS) and len(df) == 2
        assert df["tsr"].dtype == bool and df["seed"].dtype == np.int64 and df["iv_cm3"].dtype == np.float64
        row = df.set_index("object_id")
        assert row.loc["can", "failure_category"] is None and row.loc["can", "recording_path"] is None
        assert row.loc["can", "iv_cm3"] == 0.5 and math.isnan(row.loc["can", "id_mm"]) and math.isnan(row.loc["mug", "sp_mm"])
        assert row.loc["mug", "failure_category"] == "synthesis" and row.loc["mug", "recording_path"].endswith("000.json")
        assert store.runs()[0]["stored"] == 2 and store.runs()[0]["expected"] == 2
        with pytest.raises(RunNotFoundError):
            store.to_dataframe("nope")
    assert isinstance(spec, TrialSpec)


def _stored_run(store, run_id, method, objects=("can", "mug"), tsr=True, trials_per_object=1):
    store.create_run(run_id, protocol="real-photo-v1", methods=[method], seed=REAL_PHOTO_V1.seed,
                     trials_per_object=trials_per_object, objects=list(objects), config={"run_dir": f"/tmp/{run_id}"},
                     versions={}, git_commit=f"commit-{run_id}")
    for o in objects:
        spec = REAL_PHOTO_V1.trial_spec(o, 0, method)
        result = (TrialResult(spec.trial_id, method, True, True, {"iv_cm3": 0.5}) if tsr
                  else TrialResult(spec.trial_id, method, False, True, {"iv_cm3": 2.0}, "dropped", "fell"))
        store.put_result(run_id, spec, result)


def test_runs_of_the_same_trials_join_into_one_comparison(tmp_path, capsys):
    from photohoi_bench.cli.main import main
    from photohoi_bench.core.errors import SchemaError
    from photohoi_bench.protocol.commands import load_runs

    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        _stored_run(store, "ra", "method-a", tsr=True)
        _stored_run(store, "rb", "method-b", tsr=False)
        _stored_run(store, "rc", "method-a", tsr=False)  # the same method again
        _stored_run(store, "rd", "method-d", objects=("can",))  # other trials
    df, meta = load_runs(["ra", "rb"], db)
    assert meta["run_id"] == "ra+rb" and meta["methods"] == ["method-a", "method-b"]
    assert meta["git_commit"] == "commit-ra, commit-rb" and [m["run_id"] for m in meta["runs"]] == ["ra", "rb"]
    assert len(df) == 4 and set(df["method"]) == {"method-a", "method-b"}
    assert df.groupby("method")["tsr"].mean().to_dict() == {"method-a": 1.0, "method-b": 0.0}
    with pytest.raises(SchemaError, match="method-a"):
        load_runs(["ra", "rc"], db)
    with pytest.raises(SchemaError, match="objects"):
        load_runs(["ra", "rd"], db)
    # --common-trials: runs of different objects join on the objects they share
    df, meta = load_runs(["ra", "rd"], db, shared_objects=True)
    assert meta["objects"] == ["can"] and set(df["object_id"]) == {"can"} and len(df) == 2
    assert main(["results", "ra", "rd", "--common-trials", "--db", str(db), "--json"]) == 0
    assert '"method-d"' in capsys.readouterr().out
    assert load_runs(["ra"], db)[1]["run_id"] == "ra"  # one run: as stored
    out = tmp_path / "report"
    assert main(["report", "ra", "rb", "--db", str(db), "--out", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "method-a" in text and "method-b" in text and "run ra" in text and "run rb" in text
    capsys.readouterr()
    assert main(["results", "ra", "rb", "--db", str(db), "--json"]) == 0
    assert "method-b" in capsys.readouterr().out


def test_a_run_selector_takes_some_of_a_runs_methods(tmp_path, capsys):
    """``RUN:A,B``: a table takes each method from the run that has it complete."""
    from photohoi_bench.cli.main import main
    from photohoi_bench.core.errors import SchemaError
    from photohoi_bench.protocol.commands import load_runs, split_run_selector

    assert split_run_selector("ra") == ("ra", None) and split_run_selector("ra:m1, m2") == ("ra", ["m1", "m2"])
    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        store.create_run("rab", protocol="real-photo-v1", methods=["method-a", "method-x"], seed=REAL_PHOTO_V1.seed,
                         trials_per_object=1, objects=["can", "mug"], config={}, versions={}, git_commit="c1")
        for method, tsr in (("method-a", False), ("method-x", True)):
            for o in ("can", "mug"):
                spec = REAL_PHOTO_V1.trial_spec(o, 0, method)
                store.put_result("rab", spec, TrialResult(spec.trial_id, method, tsr, True, {}, None if tsr else "dropped", ""))
        _stored_run(store, "rc", "method-a", tsr=True)
    with pytest.raises(SchemaError, match="method-a"):  # without a selector the method is in both runs
        load_runs(["rab", "rc"], db)
    df, meta = load_runs(["rab:method-x", "rc"], db)
    assert meta["methods"] == ["method-x", "method-a"] and meta["runs"][0]["all_methods"] == ["method-a", "method-x"]
    assert df.groupby("method")["tsr"].mean().to_dict() == {"method-a": 1.0, "method-x": 1.0} and len(df) == 4
    df, meta = load_runs(["rab:method-a"], db)
    assert set(df["method"]) == {"method-a"} and not df["tsr"].any()
    for bad_selector in ("rab:method-z", "rab:"):
        with pytest.raises(SchemaError, match="some of the run's methods"):
            load_runs([bad_selector], db)
    out = tmp_path / "report"
    assert main(["report", "rab:method-x", "rc", "--db", str(db), "--out", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "method-x" in text and "method-a" in text
    capsys.readouterr()


def test_common_trials_compare_unfinished_runs_fairly(tmp_path):
    from photohoi_bench.protocol.commands import common_trials, load_runs

    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        _stored_run(store, "full", "method-a", tsr=True)
        store.create_run("part", protocol="real-photo-v1", methods=["method-b"], seed=REAL_PHOTO_V1.seed,
                         trials_per_object=1, objects=["can", "mug"], config={}, versions={}, git_commit=None)
        spec = REAL_PHOTO_V1.trial_spec("can", 0, "method-b")  # mug/000 not run yet
        store.put_result("part", spec, TrialResult(spec.trial_id, "method-b", False, False, {}, "dropped", "fell"))
    df, meta = load_runs(["full", "part"], db)
    assert len(df) == 3 and meta["status"] == "incomplete"
    fair, fmeta = common_trials(df, meta)
    assert sorted(fair["trial_id"].unique()) == ["real-photo-v1/can/000"] and len(fair) == 2
    assert "1 trials every method has (2 of 3 rows)" in fmeta["common_trials"]


def test_first_trials_sample_every_object_before_the_next_index():
    """Protocol.first_trials is the runner's order (index 0 of every object, then index 1, ...)."""
    k = len(REAL_PHOTO_V1.objects)
    specs = REAL_PHOTO_V1.first_trials(3, k - 1)
    assert [(s.object_id, s.trial_index) for s in specs] == [
        (REAL_PHOTO_V1.objects[-1], 0), (REAL_PHOTO_V1.objects[0], 1), (REAL_PHOTO_V1.objects[1], 1)]
    assert [s.trial_id for s in REAL_PHOTO_V1.first_trials(2)] == [
        REAL_PHOTO_V1.trial_spec(o, 0).trial_id for o in REAL_PHOTO_V1.objects[:2]]
