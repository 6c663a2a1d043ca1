"""The protocol runner end to end: workers, kill -9 + resume, Ray, failing methods, the reference method.

Every run here uses the same small trial set (TRIALS): two full trials of the reference method
(a can: planned, synthesised, replayed and judged) and two that fail fast (a plate the power
grasp cannot wrap: category synthesis). The clean in-process run is the reference table that
every other execution must reproduce (all columns but duration_s).
"""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from photohoi_bench.core.types import HOISequence
from photohoi_bench.methods.contract import Method
from photohoi_bench.methods.registry import METHODS
from photohoi_bench.protocol.commands import ls_runs_command, results_command, trial_command
from photohoi_bench.protocol.runner import run
from photohoi_bench.protocol.store import RESULT_COLUMNS, ResultsStore

pytestmark = pytest.mark.slow

METHOD = "heuristic-grasp-v1"
OBJECTS = ("can", "plate")
TRIALS_PER_OBJECT = 2
N_TRIALS = len(OBJECTS) * TRIALS_PER_OBJECT
COMPARED = [c for c in RESULT_COLUMNS if c not in ("run_id", "duration_s")]
KILL_WAIT_S = 120.0
RAISES = "test-raises-v1"
SLEEPS = "test-sleeps-v1"


class _Raises(Method):
    name = RAISES
    version = "0"

    def synthesize(self, scene, task, trajectory, *, seed):
        raise RuntimeError("this method always fails")


class _Sleeps(Method):
    name = SLEEPS
    version = "0"

    def synthesize(self, scene, task, trajectory, *, seed):
        time.sleep(30)
        raise AssertionError("unreachable: the trial times out first")


for _name, _cls in ((RAISES, _Raises), (SLEEPS, _Sleeps)):
    if _name not in METHODS:
        METHODS.register(_name, _cls)


def _table(db, rid) -> pd.DataFrame:
    with ResultsStore(db) as store:
        return store.to_dataframe(rid)


def _run(tmp_path, name, **kw):
    db = tmp_path / f"{name}.sqlite"
    kw.setdefault("workers", 0)
    rid = run("real-photo-v1", [METHOD], trials_per_object=TRIALS_PER_OBJECT, objects=OBJECTS, db=db,
              out_dir=tmp_path / name, record="all", run_id=name, progress=False, **kw)
    return db, rid


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a[COMPARED].reset_index(drop=True), b[COMPARED].reset_index(drop=True))


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("clean")
    db, rid = _run(tmp, "clean")
    return tmp, db, rid, _table(db, rid)


def test_clean_run_is_complete_and_the_reference_method_succeeds(clean):
    tmp, db, rid, df = clean
    assert list(df.columns) == list(RESULT_COLUMNS) and len(df) == N_TRIALS
    assert df["trial_id"].is_unique
    can = df[df["object_id"] == "can"]
    assert can["tsr"].any(), can[["trial_id", "failure_category", "failure_message"]]  # end to end, TSR true
    assert can["cr_percent"].notna().all()  # measured
    plate = df[df["object_id"] == "plate"]
    assert (plate["failure_category"] == "synthesis").all() and not plate["tsr"].any()
    assert (df["failure_category"].isna() == (df["tsr"] & df["scr"])).all()
    # artefacts of recorded trials load back
    row = can.iloc[0]
    stem = tmp / "clean" / rid / row["recording_path"]
    seq = HOISequence.load_npz(str(stem).removesuffix(".json") + ".sequence.npz")
    assert seq.task.interaction_object.startswith("can")
    with ResultsStore(db) as store:
        meta = store.run(rid)
    assert meta["status"] == "finished" and meta["versions"]["numpy"] == np.__version__
    assert meta["versions"]["mujoco"] and meta["seed"] and "git_commit" in meta
    summary = results_command(rid, db)
    assert summary["methods"][METHOD]["trials"] == N_TRIALS and summary["run"]["stored"] == N_TRIALS
    assert ls_runs_command(db)["items"][0]["run_id"] == rid


def test_two_workers_give_the_same_table(clean, tmp_path):
    db, rid = _run(tmp_path, "w2", workers=2)
    _same(_table(db, rid), clean[3])


def test_workers_replaced_after_every_trial_give_the_same_table(clean, tmp_path):
    # a fresh worker per trial (the bound on a long run's memory) changes no result
    db, rid = _run(tmp_path, "recycled", workers=1, max_trials_per_worker=1)
    _same(_table(db, rid), clean[3])


def test_kill_9_then_resume_loses_and_duplicates_nothing(clean, tmp_path):
    db = tmp_path / "killed.sqlite"
    cmd = [sys.executable, "-m", "photohoi_bench.protocol.runner", "--methods", METHOD, "--objects", ",".join(OBJECTS),
           "--trials-per-object", str(TRIALS_PER_OBJECT), "--workers", "1", "--db", str(db), "--out", str(tmp_path / "killed"),
           "--record", "all", "--run-id", "killed", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + KILL_WAIT_S
        stored = 0
        while time.monotonic() < deadline and proc.poll() is None:
            if db.exists():
                try:  # read-only, as a watcher would; the runner may still be writing the empty file's schema
                    with ResultsStore(db, readonly=True) as store:
                        stored = store.count("killed")
                except Exception:  # noqa: BLE001 - the file, schema or run row may not exist yet
                    stored = 0
                if stored >= 1:
                    break
            time.sleep(0.05)
        assert proc.poll() is None and 1 <= stored < N_TRIALS, f"could not catch the run mid-way (stored {stored})"
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its pool worker, as a kill -9 would
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    with ResultsStore(db) as store:
        assert store.run("killed")["status"] == "running"  # it never got to say goodbye
        partial = store.count("killed")
    assert partial < N_TRIALS
    rid = run(resume="killed", db=db, workers=1, progress=False)
    df = _table(db, rid)
    assert len(df) == N_TRIALS and df["trial_id"].is_unique
    _same(df, clean[3])
    with ResultsStore(db) as store:
        assert store.run(rid)["status"] == "finished"
    # a second resume has nothing to do
    assert run(resume="killed", db=db, workers=1, progress=False) == rid and len(_table(db, rid)) == N_TRIALS


def test_ray_and_local_executors_agree(clean, tmp_path):
    ray = pytest.importorskip("ray", reason="ray not installed (pip install 'photohoi-bench[ray]')")
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    try:
        address = ray.get_runtime_context().gcs_address
        db, rid = _run(tmp_path, "ray", executor="ray", address=address)
    finally:
        ray.shutdown()
    _same(_table(db, rid), clean[3])


def test_a_raising_method_is_a_synthesis_failure_and_the_run_goes_on(tmp_path):
    db = tmp_path / "r.sqlite"
    rid = run("real-photo-v1", [RAISES], trials_per_object=2, objects=("can",), db=db, out_dir=tmp_path, workers=0,
              progress=False, record="none")
    df = _table(db, rid)
    assert len(df) == 2 and (df["failure_category"] == "synthesis").all() and not df["tsr"].any()
    assert df["failure_message"].str.contains("this method always fails").all()
    assert df["recording_path"].isna().all()


def test_a_trial_over_its_timeout_is_recorded_as_timeout(tmp_path):
    db = tmp_path / "t.sqlite"
    rid = run("real-photo-v1", [SLEEPS], trials_per_object=1, objects=("can",), db=db, out_dir=tmp_path, workers=0,
              progress=False, timeout_s=3.0)
    df = _table(db, rid)
    assert df["failure_category"].tolist() == ["timeout"] and df["duration_s"].iloc[0] < 20


def test_trial_command_reruns_one_trial_alone(clean):
    tmp, db, rid, df = clean
    out = trial_command(rid, "real-photo-v1/plate/001", db=db)
    assert out["identical"] is True and out["result"]["failure_category"] == "synthesis"


def test_trials_run_index_major_so_any_prefix_is_balanced(tmp_path):
    """trial 0 of every object, then trial 1, ...: an interrupted run is a fair sample."""
    import sqlite3

    db = tmp_path / "order.sqlite"
    rid = run("real-photo-v1", [RAISES], trials_per_object=2, objects=("can", "plate", "mug"), db=db, out_dir=tmp_path,
              workers=0, progress=False, record="none")
    with sqlite3.connect(db) as conn:
        order = [r[0] for r in conn.execute("SELECT trial_id FROM results WHERE run_id = ? ORDER BY rowid", (rid,))]
    assert order == [f"real-photo-v1/{o}/{i:03d}" for i in range(2) for o in ("can", "plate", "mug")]


def test_a_resume_can_finish_a_subset_of_the_methods_first(tmp_path):
    """``--resume RUN --methods A``: only A's missing trials run; the run stays unfinished until
    the others' trials are in, and a method the run does not have is refused."""
    import sqlite3

    from photohoi_bench.core.errors import SchemaError

    db = tmp_path / "subset.sqlite"
    rid = run("real-photo-v1", [METHOD, RAISES], trials_per_object=2, objects=("plate",), db=db, out_dir=tmp_path,
              workers=0, progress=False, record="none", run_id="subset")
    with sqlite3.connect(db) as conn:  # as if the run had stopped after its first trial
        conn.execute("DELETE FROM results WHERE run_id = ? AND trial_id != 'real-photo-v1/plate/000'", (rid,))
    run(resume=rid, methods=[RAISES], db=db, workers=0, progress=False)
    df = _table(db, rid)
    assert sorted(df[df["method"] == RAISES]["trial_id"]) == ["real-photo-v1/plate/000", "real-photo-v1/plate/001"]
    assert df[df["method"] == METHOD]["trial_id"].tolist() == ["real-photo-v1/plate/000"]
    with ResultsStore(db) as store:
        assert store.run(rid)["status"] != "finished"
    with pytest.raises(SchemaError, match="not among the run's methods"):
        run(resume=rid, methods=[SLEEPS], db=db, workers=0, progress=False)
    run(resume=rid, db=db, workers=0, progress=False)
    assert len(_table(db, rid)) == 4
    with ResultsStore(db) as store:
        assert store.run(rid)["status"] == "finished"


def test_the_cli_says_when_a_subset_resume_is_done_and_what_remains(tmp_path, capsys):
    """``run --resume RUN --methods A`` exits 0 once A's trials are in, and names the resume that
    finishes the others; the plain resume then reports the run finished."""
    import sqlite3

    from photohoi_bench.cli.main import main

    db = tmp_path / "subset.sqlite"
    rid = run("real-photo-v1", [METHOD, RAISES], trials_per_object=2, objects=("plate",), db=db, out_dir=tmp_path,
              workers=0, progress=False, record="none", run_id="subset")
    with sqlite3.connect(db) as conn:
        conn.execute("DELETE FROM results WHERE run_id = ? AND trial_id != 'real-photo-v1/plate/000'", (rid,))
    argv = ["run", "--resume", rid, "--db", str(db), "--workers", "0", "--no-progress"]
    assert main([*argv, "--methods", RAISES]) == 0
    out = capsys.readouterr().out
    assert f"run {rid}: 3/4 trials stored ({RAISES} complete; the run's other methods lack 1 trials: " \
           f"photohoi-bench run --resume {rid} --db {db})" in out
    assert main(argv) == 0
    assert f"run {rid}: 4/4 trials stored (finished)" in capsys.readouterr().out


def test_a_store_that_cannot_write_stops_the_run_with_its_own_error(tmp_path, monkeypatch, caplog):
    """A full disk fails the trial's write and then the session's end: the run stops with the
    first error (naming the resume command), the second is only logged."""
    import sqlite3

    from photohoi_bench.protocol.store import StoreWriteError

    def full_disk(self, run_id, *args, **kwargs):
        raise StoreWriteError(f"disk full; continue with `photohoi-bench run --resume {run_id}`")

    def no_end(self, *args, **kwargs):
        raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(ResultsStore, "put_result", full_disk)
    monkeypatch.setattr(ResultsStore, "finish_session", no_end)
    with caplog.at_level("WARNING", logger="photohoi_bench.protocol.runner"):
        with pytest.raises(StoreWriteError, match="run --resume full"):
            run("real-photo-v1", [RAISES], trials_per_object=1, objects=("can",), db=tmp_path / "f.sqlite",
                out_dir=tmp_path, workers=0, progress=False, record="none", run_id="full")
    assert "could not be recorded" in caplog.text
