"""The results store's provenance: each start or resume of a run records the commit it ran on,
older stores gain that column in place, and a report names the commits a resumed run ran on."""

import sqlite3

from photohoi_bench.protocol.commands import load_run
from photohoi_bench.protocol.store import SCHEMA_VERSION, ResultsStore
from photohoi_bench.report.build import _meta_rows


def _new_run(store: ResultsStore, run_id: str, commit: str) -> None:
    store.create_run(run_id, protocol="real-photo-v1", methods=["m-v1"], seed=7, trials_per_object=1, objects=["mug"],
                     config={}, versions={}, git_commit=commit)


def test_a_resume_on_a_later_commit_is_named_in_the_report(tmp_path):
    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        _new_run(store, "r", "aaaa")
        store.finish_session("r", store.start_session("r", 1, git_commit="aaaa"), complete=False)
        store.finish_session("r", store.start_session("r", 1, git_commit="bbbb"), complete=False)
        assert [s["git_commit"] for s in store.sessions("r")] == ["aaaa", "bbbb"]
    df, meta = load_run("r", db)
    assert meta["git_commit"] == "aaaa" and meta["resumed_at_commits"] == ["bbbb"]
    rows = dict(_meta_rows(df, meta))
    assert rows["git commit"] == "aaaa (resumed at bbbb)"


def test_a_run_on_one_commit_names_only_that_commit(tmp_path):
    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        _new_run(store, "r", "aaaa")
        store.start_session("r", 1, git_commit="aaaa")
    df, meta = load_run("r", db)
    assert meta["resumed_at_commits"] == [] and dict(_meta_rows(df, meta))["git commit"] == "aaaa"


def test_a_store_from_before_the_session_commit_column_gains_it(tmp_path):
    db = tmp_path / "old.sqlite"
    with sqlite3.connect(db) as c:
        c.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
        c.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        c.execute("CREATE TABLE run_sessions (run_id TEXT NOT NULL, session INTEGER NOT NULL, started_at TEXT NOT NULL, "
                  "finished_at TEXT, pending INTEGER NOT NULL, host TEXT, pid INTEGER, PRIMARY KEY (run_id, session))")
    with ResultsStore(db) as store:
        _new_run(store, "r", "aaaa")
        store.start_session("r", 1, git_commit="cccc")
        assert store.sessions("r")[0]["git_commit"] == "cccc"
