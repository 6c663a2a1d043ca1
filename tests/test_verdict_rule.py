"""The verdict rules (protocol.trial.VERDICT_RULES): "majority3"'s votes, adoption, store and report;
"auto" by the measured flip rate of the kind of method; runs stored without a rule stay "single"."""

from types import SimpleNamespace

import pytest

from photohoi_bench.core.types import TrialResult


def _ev(tsr, scr, category=None):
    return SimpleNamespace(tsr=tsr, scr=scr, failure_category=category, failure_message=category or "")


def test_majority_adopts_the_first_perturbed_judgement_that_gave_it(monkeypatch):
    from photohoi_bench.protocol import trial

    perturbed = [("scene-a", "seq-a", "rep-a", _ev(True, True), {"id_mm": 1.0}),
                 ("scene-b", "seq-b", "rep-b", _ev(True, True), {"id_mm": 2.0})]
    monkeypatch.setattr(trial, "perturbed_judgements", lambda *a, **k: perturbed)
    state = {"evaluation": _ev(False, True, "dropped"), "true_scene": "scene", "sequence": "seq", "replay": "rep",
             "task": None}
    metrics = {"id_mm": 0.0}
    trial._majority_of_three(SimpleNamespace(), "m", state, metrics, "mujoco")
    assert state["verdict_votes"] == ((False, True), (True, True), (True, True))
    assert (state["true_scene"], state["sequence"], state["replay"]) == ("scene-a", "seq-a", "rep-a")
    assert state["evaluation"].tsr and metrics["id_mm"] == 1.0
    # a majority equal to the trial's own verdict keeps the trial's judgement
    perturbed[1] = ("scene-b", "seq-b", "rep-b", _ev(False, True, "dropped"), {"id_mm": 2.0})
    state = {"evaluation": _ev(False, True, "dropped"), "true_scene": "scene", "sequence": "seq", "replay": "rep",
             "task": None}
    metrics = {"id_mm": 0.0}
    trial._majority_of_three(SimpleNamespace(), "m", state, metrics, "mujoco")
    assert state["verdict_votes"] == ((False, True), (True, True), (False, True))
    assert state["sequence"] == "seq" and metrics["id_mm"] == 0.0


def test_a_majority3_trial_stores_its_three_votes_and_refuses_unknown_rules():
    from test_flips import _still_method

    from photohoi_bench.protocol.spec import REAL_PHOTO_V1
    from photohoi_bench.protocol.trial import execute_trial

    spec = REAL_PHOTO_V1.spec_for("real-photo-v1/block/003")
    single = execute_trial(spec, method=_still_method(), sim_displacement=False, verdict="single")
    three = execute_trial(spec, method=_still_method(), sim_displacement=False, verdict="majority3")
    auto = execute_trial(spec, method=_still_method(), sim_displacement=False)  # a policy: majority3
    assert single.result.verdict_votes == () and auto.result.verdict_votes == three.result.verdict_votes
    votes = three.result.verdict_votes
    assert len(votes) == 3 and all(v == (three.result.tsr, three.result.scr) for v in votes)
    assert (three.result.tsr, three.result.scr) == (single.result.tsr, single.result.scr)
    assert TrialResult.from_dict(three.result.to_dict()).verdict_votes == votes
    with pytest.raises(ValueError, match="verdict"):
        execute_trial(spec, method=_still_method(), verdict="best-of-3")


def test_old_results_without_votes_load_and_the_store_counts_a_runs_flips(tmp_path):
    from photohoi_bench.protocol.spec import REAL_PHOTO_V1
    from photohoi_bench.protocol.store import ResultsStore
    from photohoi_bench.report.build import _verdict_text

    old = TrialResult("t", "m", False, True, failure_category="dropped").to_dict()
    del old["verdict_votes"]
    assert TrialResult.from_dict(old).verdict_votes == ()
    specs = REAL_PHOTO_V1.trial_specs(1, objects=("can", "mug", "bowl"))
    votes = [((True, True), (True, True), (False, True)), ((False, True), (False, True), (False, True)), ()]
    with ResultsStore(tmp_path / "r.sqlite") as store:
        store.create_run("r", protocol="real-photo-v1", methods=["m"], seed=0, trials_per_object=1,
                         objects=["can", "mug", "bowl"], config={"verdict": "majority3"}, versions={}, git_commit=None)
        for spec, v in zip(specs, votes):
            tsr, scr = (v[0] if v else (False, True))
            store.put_result("r", spec, TrialResult(spec.trial_id, "m", tsr, scr, failure_category=None if tsr and scr
                                                    else "dropped", verdict_votes=v))
        assert store.verdict_flips("r") == {"m": (1, 4)}
    text = _verdict_text({"config": {"verdict": "majority3"}, "verdict_flips": {"m": (1, 4)}})
    assert text.startswith("majority3") and "m 1 / 4 (25.0 %" in text
    assert _verdict_text({"config": {}}).startswith("single")


def test_auto_judges_by_the_measured_flip_rate_of_the_kind_of_method():
    from test_flips import _still_method

    from photohoi_bench.methods.contract import get_method
    from photohoi_bench.protocol.flips import FLIP_RATE_GOAL, MEASURED_FLIP_RATES
    from photohoi_bench.protocol.trial import DEFAULT_VERDICT, STORED_VERDICT, resolve_verdict
    from photohoi_bench.sim.grip import JUDGE_VERSION

    assert DEFAULT_VERDICT == "auto" and STORED_VERDICT == "single"
    rates = MEASURED_FLIP_RATES[JUDGE_VERSION]
    # the measured rates the rule reads: kinematic 6 / 1040 under the goal of 1 %, policies 5 / 152 above it
    assert rates["kinematic"][0] <= FLIP_RATE_GOAL * rates["kinematic"][1]
    assert rates["policy"][0] > FLIP_RATE_GOAL * rates["policy"][1]
    kinematic, policy = get_method("heuristic-grasp-v1"), _still_method()
    assert resolve_verdict("auto", get_method("track-ref-v5")) == "majority3"
    assert resolve_verdict("auto", kinematic) == "single"
    assert resolve_verdict("auto", policy) == "majority3"
    assert resolve_verdict("single", policy) == "single" and resolve_verdict("majority3", kinematic) == "majority3"
    assert resolve_verdict("auto", kinematic, judge_version="judge-unmeasured") == "majority3"  # unmeasured: robust


def test_a_run_stored_without_a_rule_resumes_and_reports_as_single(tmp_path, monkeypatch):
    from photohoi_bench.protocol import runner
    from photohoi_bench.protocol.store import ResultsStore
    from photohoi_bench.report.build import _verdict_text

    seen = []
    real_job = runner.run_job
    monkeypatch.setattr(runner, "run_job", lambda job: seen.append(job.verdict) or real_job(job))
    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:  # a run as stored before the rule existed: no "verdict" in its config
        store.create_run("old", protocol="real-photo-v1", methods=["heuristic-grasp-v1"], seed=20240607,
                         trials_per_object=1, objects=["block"], config={"record": "none"}, versions={}, git_commit=None)
    runner.run(resume="old", db=db, out_dir=tmp_path / "runs", workers=0, progress=False)
    assert seen == ["single"]
    with ResultsStore(db, readonly=True) as store:
        assert store.result("old", "heuristic-grasp-v1", "real-photo-v1/block/000") is not None
    assert _verdict_text({"config": {}}).startswith("single")
    assert _verdict_text({"config": {"verdict": "auto"}}).startswith("auto")
    runner.run(protocol="real-photo-v1", methods=["heuristic-grasp-v1"], trials_per_object=1, objects=["block"],
               db=db, out_dir=tmp_path / "runs", workers=0, progress=False, record="none", run_id="new")
    assert seen[-1] == "auto"  # a new run's default


def test_a_run_is_resumed_only_by_its_own_judge(tmp_path):
    from photohoi_bench.core.errors import SchemaError
    from photohoi_bench.protocol import runner
    from photohoi_bench.protocol.store import ResultsStore

    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        store.create_run("older", protocol="real-photo-v1", methods=["heuristic-grasp-v1"], seed=20240607,
                         trials_per_object=1, objects=["block"], config={"judge_version": "judge-v2.1"}, versions={},
                         git_commit=None)
    with pytest.raises(SchemaError, match="judge-v2.1"):
        runner.run(resume="older", db=db, out_dir=tmp_path / "runs", workers=0, progress=False)
