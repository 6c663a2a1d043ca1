"""The results store's provenance: each start or resume of a run records the commit it ran on,
older stores gain that column in place, and a report names the commits a resumed run ran on."""

import sqlite3

import pytest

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
        store.finish_session("r", store.start_session("r", 1, git_commit="cccc"), complete=False)
        assert [s["git_commit"] for s in store.sessions("r")] == ["aaaa", "bbbb", "cccc"]
    df, meta = load_run("r", db)
    assert meta["git_commit"] == "aaaa" and meta["resumed_at_commits"] == ["bbbb", "cccc"]
    rows = dict(_meta_rows(df, meta))
    assert rows["git commit"] == "aaaa (resumed at bbbb, cccc)"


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


def _sqlite_error(message: str, code: int) -> sqlite3.OperationalError:
    exc = sqlite3.OperationalError(message)
    exc.sqlite_errorcode = code
    return exc


class _FailingCommit:
    """A connection whose COMMIT fails with ``error``, after rolling back itself when
    ``rolls_back`` (SQLite may do either on a full disk)."""

    def __init__(self, conn: sqlite3.Connection, error: sqlite3.OperationalError, rolls_back: bool) -> None:
        self._conn, self._error, self._rolls_back = conn, error, rolls_back

    def execute(self, sql, *args):
        if sql == "COMMIT":
            if self._rolls_back:
                self._conn.execute("ROLLBACK")
            raise self._error
        return self._conn.execute(sql, *args)

    def __getattr__(self, name):
        return getattr(self._conn, name)


@pytest.mark.parametrize("rolls_back", [False, True])
def test_a_full_disk_stops_with_the_resume_command_and_stores_nothing_of_the_trial(tmp_path, rolls_back):
    from photohoi_bench.core.types import TrialResult
    from photohoi_bench.protocol.spec import get_protocol
    from photohoi_bench.protocol.store import StoreWriteError

    proto = get_protocol("real-photo-v1")
    spec0, spec1, spec2 = (proto.trial_spec("mug", i, "m-v1") for i in (0, 1, 2))
    failed = TrialResult(spec1.trial_id, "m-v1", False, False, failure_category="dropped")
    with ResultsStore(tmp_path / "r.sqlite") as store:
        _new_run(store, "r", "aaaa")
        assert store.put_result("r", spec0, TrialResult(spec0.trial_id, "m-v1", True, True))
        real = store._conn
        store._conn = _FailingCommit(real, _sqlite_error("database or disk is full", sqlite3.SQLITE_FULL), rolls_back)
        with pytest.raises(StoreWriteError, match=r"run --resume r"):
            store.put_result("r", spec1, failed)
        # a lock is not a full disk: it is not dressed up as one
        store._conn = _FailingCommit(real, _sqlite_error("database is locked", sqlite3.SQLITE_BUSY), rolls_back)
        with pytest.raises(sqlite3.OperationalError) as info:
            store.put_result("r", spec2, failed)
        assert not isinstance(info.value, StoreWriteError)
        store._conn = real
        assert not real.in_transaction  # rolled back: the store takes the next write
        assert store.count("r") == 1
        assert store.put_result("r", spec1, failed)
        assert store.count("r") == 2


def test_a_run_imported_from_another_store_reads_back_unchanged(tmp_path):
    """``runs import``: the run's row, sessions and results arrive as stored; a run id the target
    already has is refused without writing anything."""
    from photohoi_bench.cli.runs import import_runs
    from photohoi_bench.core.errors import PhotoHOIError
    from photohoi_bench.core.types import TrialResult
    from photohoi_bench.protocol.spec import get_protocol

    src, dst = tmp_path / "src.sqlite", tmp_path / "dst.sqlite"
    spec = get_protocol("real-photo-v1").trial_spec("mug", 0)
    with ResultsStore(src) as store:
        _new_run(store, "shard", "aaaa")
        store.finish_session("shard", store.start_session("shard", 1, git_commit="aaaa"), complete=True)
        store.put_result("shard", spec, TrialResult(spec.trial_id, "m-v1", True, False, {"iv_cm3": 1.5}, "collision",
                                                     "the hand passes through", {}, 2.0))
        before = store.to_dataframe("shard")
    with ResultsStore(dst) as store:
        _new_run(store, "main", "bbbb")
    assert import_runs(src, ["shard"], dst) == {"shard": 1}
    with ResultsStore(dst, readonly=True) as store:
        assert {r["run_id"] for r in store.runs()} == {"main", "shard"}
        assert store.run("shard")["git_commit"] == "aaaa" and store.run("shard")["status"] == "finished"
        assert [s["git_commit"] for s in store.sessions("shard")] == ["aaaa"]
        assert store.to_dataframe("shard").equals(before)
    with pytest.raises(PhotoHOIError, match="already exists"):
        import_runs(src, ["shard"], dst)
