"""The results store: one SQLite file (stdlib ``sqlite3``, WAL journal, one transaction per write).

A run is keyed by ``run_id``; a result by (run_id, method, trial_id), the table's primary key, so
a trial can be stored at most once. Each trial's result is written in its own transaction (with
``synchronous=FULL``): after a ``kill -9`` at any moment the store holds exactly the trials whose
transaction committed, and a resumed run skips them (:meth:`ResultsStore.completed`).

Tables
    ``runs``: run_id (TEXT, primary key), protocol, methods (JSON list), seed (protocol seed),
    trials_per_object, objects (JSON list), config (JSON: executor, workers, record, timeout,
    randomisation, ..., judge_version: ``sim.grip.JUDGE_VERSION`` at creation), versions (JSON:
    photohoi-bench, python, numpy, torch, mujoco, platform),
    git_commit (TEXT, with ``+dirty`` when the tree has changes), created_at, started_at,
    finished_at (ISO 8601 UTC; finished_at NULL until every trial is stored), status
    (``running`` | ``finished`` | ``interrupted``).

    ``run_sessions``: one row per start or resume of a run (run_id, session, started_at,
    finished_at, pending, host, pid, git_commit): a resumed run may span several commits, and
    each session says which code ran its trials. Stores made before the column existed gain it
    (NULL for their old sessions) when opened.

    ``results``: the columns of :data:`RESULT_COLUMNS` (below) plus ``result_json`` (the full
    :class:`~photohoi_bench.core.types.TrialResult`, incl. events) and ``spec_json`` (the
    :class:`~photohoi_bench.core.types.TrialSpec`, incl. conditions); primary key
    (run_id, method, trial_id).

The results DataFrame (:meth:`ResultsStore.to_dataframe`, for ``report/`` and pandas users), one
row per (method, trial), sorted by method, object_id, trial_index, with exactly these columns:

=====================  ========  =============================================================
column                 dtype     meaning
=====================  ========  =============================================================
run_id                 object    the run
method                 object    method id (``heuristic-grasp-v1``)
trial_id               object    ``real-photo-v1/mug/007``
protocol               object    ``real-photo-v1``
object_id              object    library object id (``mug``)
scene_id               object    protocol scene (``kitchen-01``)
instruction_id         object    instruction of the scene (``i3``)
trial_index            int64     0 .. trials_per_object - 1
seed                   int64     the trial's 63-bit seed
tsr                    bool      task success (metrics.task)
scr                    bool      scene constraints respected (metrics.task)
iv_cm3                 float64   interpenetration volume (cm^3, lower is better); NaN if not measured
id_mm                  float64   interpenetration depth (mm, lower is better); NaN if not measured
cr_percent             float64   contact ratio (%, higher is better); NaN if not measured
cr_coupled_percent     float64   DiffH2O's penetration-coupled contact ratio (%); NaN if not measured
sp_mm                  float64   self-penetration (mm, lower is better); NaN if not measured
sim_displacement_cm    float64   ObMan simulation displacement of the grasp (cm, lower is better); may be NaN
failure_category       object    None on success, else one of ``core.types.FAILURE_CATEGORIES``
failure_message        object    "" on success, else what failed first and why
duration_s             float64   wall time of the trial (s); the only column that varies between reruns
recording_path         object    None if not recorded, else the trial's ``.rrd`` (when a recorder
                                 wrote one) or its manifest ``.json`` (artefacts share its stem)
=====================  ========  =============================================================

Metrics are NaN when the trial failed before the stage that measures them (parse, plan,
synthesis, ...). A trial counts as a success only when tsr and scr are both true.
"""

from __future__ import annotations

import json
import math
import os
import socket
import sqlite3
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from photohoi_bench.core.errors import PhotoHOIError
from photohoi_bench.core.provenance import utc_now
from photohoi_bench.core.types import TrialResult, TrialSpec

__all__ = ["DEFAULT_DB_PATH", "RESULT_COLUMNS", "ResultsStore", "RunNotFoundError", "SCHEMA_VERSION", "StoreNotFoundError",
           "StoreWriteError", "check_store_file"]

SCHEMA_VERSION = 1
DEFAULT_DB_PATH = "runs/results.sqlite"
BUSY_TIMEOUT_S = 60.0
#: the first 16 bytes of every SQLite 3 database file (sqlite.org/fileformat.html, "magic header string")
SQLITE_HEADER = b"SQLite format 3\x00"

#: the DataFrame's columns, in order (see the module docstring)
RESULT_COLUMNS = (
    "run_id", "method", "trial_id", "protocol", "object_id", "scene_id", "instruction_id", "trial_index", "seed",
    "tsr", "scr", "iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm", "sim_displacement_cm",
    "failure_category", "failure_message", "duration_s", "recording_path",
)
#: every column a results row stores: the DataFrame's, the full records and when it was stored
STORED_COLUMNS = RESULT_COLUMNS + ("result_json", "spec_json", "stored_at")
FLOAT_COLUMNS = ("iv_cm3", "id_mm", "cr_percent", "cr_coupled_percent", "sp_mm", "sim_displacement_cm", "duration_s")
METRIC_COLUMNS = FLOAT_COLUMNS[:-1]

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    run_id TEXT PRIMARY KEY,
    protocol TEXT NOT NULL,
    methods TEXT NOT NULL,
    seed INTEGER NOT NULL,
    trials_per_object INTEGER NOT NULL,
    objects TEXT NOT NULL,
    config TEXT NOT NULL,
    versions TEXT NOT NULL,
    git_commit TEXT,
    created_at TEXT NOT NULL,
    started_at TEXT NOT NULL,
    finished_at TEXT,
    status TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS run_sessions (
    run_id TEXT NOT NULL REFERENCES runs(run_id),
    session INTEGER NOT NULL,
    started_at TEXT NOT NULL,
    finished_at TEXT,
    pending INTEGER NOT NULL,
    host TEXT,
    pid INTEGER,
    git_commit TEXT,
    PRIMARY KEY (run_id, session)
);
CREATE TABLE IF NOT EXISTS results (
    run_id TEXT NOT NULL REFERENCES runs(run_id),
    method TEXT NOT NULL,
    trial_id TEXT NOT NULL,
    protocol TEXT NOT NULL,
    object_id TEXT NOT NULL,
    scene_id TEXT NOT NULL,
    instruction_id TEXT NOT NULL,
    trial_index INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    tsr INTEGER NOT NULL,
    scr INTEGER NOT NULL,
    {", ".join(f"{c} REAL" for c in METRIC_COLUMNS)},
    failure_category TEXT,
    failure_message TEXT NOT NULL,
    duration_s REAL NOT NULL,
    recording_path TEXT,
    result_json TEXT NOT NULL,
    spec_json TEXT NOT NULL,
    stored_at TEXT NOT NULL,
    PRIMARY KEY (run_id, method, trial_id)
);
CREATE INDEX IF NOT EXISTS results_run ON results (run_id, method, object_id, trial_index);
"""


class RunNotFoundError(PhotoHOIError, KeyError):
    """No run with that id in the store."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class StoreNotFoundError(PhotoHOIError, FileNotFoundError):
    """A store opened read-only does not exist (it is never created by a command that only reads)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def judge_version(config: dict) -> str:
    """The judge version recorded in a run's stored config (``sim.grip.JUDGE_VERSION``), or
    ``sim.grip.JUDGE_UNRECORDED`` for runs stored before it was recorded."""
    from photohoi_bench.sim.grip import JUDGE_UNRECORDED

    v = (config or {}).get("judge_version")
    return str(v) if v else JUDGE_UNRECORDED


def verdict_rule(config: dict) -> str:
    """The verdict rule recorded in a run's stored config (``protocol.trial.VERDICT_RULES``), or
    ``protocol.trial.STORED_VERDICT`` ("single") for runs stored before there was a choice."""
    from photohoi_bench.protocol.trial import STORED_VERDICT

    return str((config or {}).get("verdict") or STORED_VERDICT)


def check_store_file(path: str | os.PathLike) -> Path:
    """``path`` if it is an existing SQLite file; else StoreNotFoundError, or PhotoHOIError naming
    the file when it is something else (a YAML file given as ``--db``, an empty file). Reads 16
    bytes and writes nothing."""
    p = Path(path)
    if not p.exists():
        raise StoreNotFoundError(f"--db {p}: no results store there (no such file; `photohoi-bench run` creates one)")
    if not p.is_file():
        raise PhotoHOIError(f"--db {p}: not a file (expected the results store, an SQLite file such as {DEFAULT_DB_PATH})")
    with open(p, "rb") as fh:
        head = fh.read(len(SQLITE_HEADER))
    if head != SQLITE_HEADER:
        what = "an empty file" if not head else "not an SQLite file"
        raise PhotoHOIError(f"--db {p}: {what}, not a results store (expected an SQLite file such as {DEFAULT_DB_PATH})")
    return p


class StoreWriteError(PhotoHOIError, OSError):
    """The store could not commit a result (typically a full disk); nothing of it was written."""


def _out_of_space(exc: sqlite3.Error) -> bool:
    """A full disk or a failed write (SQLITE_FULL, SQLITE_IOERR and its extended codes), not a
    lock or a schema error."""
    code = getattr(exc, "sqlite_errorcode", None)
    return code is not None and (code & 0xFF) in (sqlite3.SQLITE_FULL, sqlite3.SQLITE_IOERR)


def _finite_or_none(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


class ResultsStore:
    """A results database (created on first use). Use as a context manager or call :meth:`close`.

    ``readonly=True`` (the commands that only read: ``results``, ``report``, ``inspect``, ``ls runs``,
    ``trial``) never creates or changes a file: the path must be an existing SQLite results store
    (:func:`check_store_file`), opened with SQLite's ``mode=ro``; without a ``-wal`` file beside it
    (no writer has it open) also ``immutable=1``, so that SQLite creates no ``-wal``/``-shm`` files.
    """

    def __init__(self, path: str | os.PathLike = DEFAULT_DB_PATH, *, readonly: bool = False) -> None:
        self.path = Path(path)
        self.readonly = bool(readonly)
        if self.readonly:
            self._open_readonly()
            return
        if self.path.exists():  # never turn a user's other file into a store
            check_store_file(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._conn = sqlite3.connect(str(self.path), timeout=BUSY_TIMEOUT_S, isolation_level=None)
        self._conn.row_factory = sqlite3.Row
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=FULL")
        self._conn.execute("PRAGMA foreign_keys=ON")
        self._create_schema()

    def _open_readonly(self) -> None:
        check_store_file(self.path)
        wal = self.path.with_name(self.path.name + "-wal")
        mode = "mode=ro" if wal.exists() else "mode=ro&immutable=1"
        uri = f"{self.path.resolve().as_uri()}?{mode}"
        try:
            self._conn = sqlite3.connect(uri, uri=True, timeout=BUSY_TIMEOUT_S, isolation_level=None)
            self._conn.row_factory = sqlite3.Row
            tables = {r[0] for r in self._conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if not {"meta", "runs", "results"} <= tables:
                raise PhotoHOIError(f"--db {self.path}: an SQLite file but not a results store (no runs/results tables)")
            row = self._conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise PhotoHOIError(f"--db {self.path}: not a readable results store ({exc})") from exc
        found = int(row[0]) if row else None
        if found != SCHEMA_VERSION:
            raise PhotoHOIError(f"{self.path}: results store schema version {found}, this photohoi-bench reads {SCHEMA_VERSION}")

    def _create_schema(self) -> None:
        with self.transaction() as c:
            for stmt in filter(None, (s.strip() for s in _SCHEMA.split(";"))):
                c.execute(stmt)
            c.execute("INSERT OR IGNORE INTO meta (key, value) VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            # additive column of a later release: older stores gain it in place (same schema version)
            cols = {r[1] for r in c.execute("PRAGMA table_info(run_sessions)")}
            if "git_commit" not in cols:
                c.execute("ALTER TABLE run_sessions ADD COLUMN git_commit TEXT")
        found = int(self._conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0])
        if found != SCHEMA_VERSION:
            raise PhotoHOIError(f"{self.path}: results store schema version {found}, this photohoi-bench reads {SCHEMA_VERSION}")

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """BEGIN IMMEDIATE ... COMMIT (ROLLBACK on an exception)."""
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            yield self._conn
            self._conn.execute("COMMIT")
        except BaseException:
            if self._conn.in_transaction:  # a failed COMMIT may leave it open (or SQLite rolled it back itself)
                self._conn.execute("ROLLBACK")
            raise

    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- runs ------------------------------------------------------------------------------

    def create_run(self, run_id: str, *, protocol: str, methods: Iterable[str], seed: int, trials_per_object: int,
                   objects: Iterable[str], config: dict, versions: dict, git_commit: str | None) -> None:
        from photohoi_bench.sim.grip import JUDGE_VERSION

        now = utc_now()
        # the judge that scores this run, recorded at its creation (the replays' own configs name it too)
        config = {**config, "judge_version": config.get("judge_version", JUDGE_VERSION)}
        with self.transaction() as c:
            if c.execute("SELECT 1 FROM runs WHERE run_id = ?", (run_id,)).fetchone():
                raise PhotoHOIError(f"run {run_id!r} already exists in {self.path} (use --resume {run_id})")
            c.execute(
                "INSERT INTO runs (run_id, protocol, methods, seed, trials_per_object, objects, config, versions, git_commit, "
                "created_at, started_at, finished_at, status) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, NULL, 'running')",
                (run_id, protocol, json.dumps(list(methods)), int(seed), int(trials_per_object), json.dumps(list(objects)),
                 json.dumps(config, sort_keys=True), json.dumps(versions, sort_keys=True), git_commit, now, now),
            )

    def run(self, run_id: str) -> dict:
        """The run's row as a dict (JSON fields decoded)."""
        row = self._conn.execute("SELECT * FROM runs WHERE run_id = ?", (run_id,)).fetchone()
        if row is None:
            known = [r[0] for r in self._conn.execute("SELECT run_id FROM runs ORDER BY created_at DESC LIMIT 5")]
            raise RunNotFoundError(f"no run {run_id!r} in {self.path} (latest: {', '.join(known) or 'none'})")
        d = dict(row)
        for k in ("methods", "objects", "config", "versions"):
            d[k] = json.loads(d[k])
        d["judge_version"] = judge_version(d["config"])
        return d

    def runs(self) -> list[dict]:
        """Every run, newest first, with its stored and expected trial counts."""
        out = []
        for row in self._conn.execute("SELECT run_id FROM runs ORDER BY created_at DESC, run_id"):
            d = self.run(row[0])
            counts = self._conn.execute(
                "SELECT COUNT(*), SUM(tsr), SUM(scr), SUM(tsr AND scr) FROM results WHERE run_id = ?", (row[0],)).fetchone()
            d["stored"] = int(counts[0])
            d["expected"] = len(d["methods"]) * len(d["objects"]) * int(d["trials_per_object"])
            out.append(d)
        return out

    def start_session(self, run_id: str, pending: int, git_commit: str | None = None) -> int:
        with self.transaction() as c:
            n = c.execute("SELECT COALESCE(MAX(session), -1) + 1 FROM run_sessions WHERE run_id = ?", (run_id,)).fetchone()[0]
            c.execute("INSERT INTO run_sessions (run_id, session, started_at, finished_at, pending, host, pid, git_commit) "
                      "VALUES (?, ?, ?, NULL, ?, ?, ?, ?)",
                      (run_id, n, utc_now(), int(pending), socket.gethostname(), os.getpid(), git_commit))
            c.execute("UPDATE runs SET status = 'running', finished_at = NULL WHERE run_id = ?", (run_id,))
        return int(n)

    def sessions(self, run_id: str) -> list[dict]:
        """The run's sessions (start and every resume), oldest first."""
        try:
            return [dict(r) for r in self._conn.execute(
                "SELECT * FROM run_sessions WHERE run_id = ? ORDER BY session", (run_id,))]
        except sqlite3.OperationalError:
            if self.readonly:  # a store older than the table, read as it is
                return []
            raise

    def finish_session(self, run_id: str, session: int, *, complete: bool) -> None:
        now = utc_now()
        with self.transaction() as c:
            c.execute("UPDATE run_sessions SET finished_at = ? WHERE run_id = ? AND session = ?", (now, run_id, session))
            if complete:
                c.execute("UPDATE runs SET status = 'finished', finished_at = ? WHERE run_id = ?", (now, run_id))
            else:
                c.execute("UPDATE runs SET status = 'interrupted' WHERE run_id = ?", (run_id,))

    # ---- results ---------------------------------------------------------------------------

    def completed(self, run_id: str) -> set[tuple[str, str]]:
        """(method, trial_id) of every stored trial of the run."""
        return {(r[0], r[1]) for r in self._conn.execute("SELECT method, trial_id FROM results WHERE run_id = ?", (run_id,))}

    def put_result(self, run_id: str, spec: TrialSpec, result: TrialResult, recording_path: str | None = None) -> bool:
        """Store one trial atomically; returns False (and changes nothing) if it was stored already."""
        m = result.metrics
        row = (
            run_id, result.method, result.trial_id, spec.protocol, spec.object_id, spec.scene_id, spec.instruction_id,
            int(spec.trial_index), int(spec.seed), int(bool(result.tsr)), int(bool(result.scr)),
            *(_finite_or_none(m.get(k)) for k in METRIC_COLUMNS),
            result.failure_category, result.failure_message or "", float(result.duration_s), recording_path,
            json.dumps(result.to_dict(), sort_keys=True, allow_nan=True), json.dumps(spec.to_dict(), sort_keys=True),
            utc_now(),
        )
        try:
            with self.transaction() as c:
                cur = c.execute(f"INSERT OR IGNORE INTO results ({', '.join(STORED_COLUMNS)}) "
                                f"VALUES ({', '.join('?' * len(STORED_COLUMNS))})", row)
                return cur.rowcount == 1
        except sqlite3.OperationalError as exc:
            if not _out_of_space(exc):
                raise
            raise StoreWriteError(
                f"{self.path}: could not store trial {result.trial_id} of {result.method} in run {run_id} ({exc}); "
                f"the trials stored before it are kept: free space (a run's recordings are under its folder) and "
                f"continue with `photohoi-bench run --resume {run_id}`") from exc

    def import_run(self, source: ResultsStore, run_id: str) -> int:
        """Copy run ``run_id`` (its runs row, sessions and results, as stored) from the store
        ``source`` into this one, in one transaction; returns the number of results copied. A run
        sharded over machines, or measured in a store of its own, can then be reported beside
        this store's runs (``photohoi-bench report RUN_A RUN_B``). Refuses a run id this store
        already has: results are never merged into an existing run."""
        src = source._conn
        row = src.execute("SELECT * FROM runs WHERE run_id = ?", (run_id,)).fetchone()
        if row is None:
            source.run(run_id)  # RunNotFoundError with the source's latest runs
        results = src.execute(f"SELECT {', '.join(STORED_COLUMNS)} FROM results WHERE run_id = ?", (run_id,)).fetchall()

        def insert(table: str, cols) -> str:
            return f"INSERT INTO {table} ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})"

        with self.transaction() as c:
            if c.execute("SELECT 1 FROM runs WHERE run_id = ?", (run_id,)).fetchone():
                raise PhotoHOIError(f"run {run_id!r} already exists in {self.path}: nothing imported")
            c.execute(insert("runs", row.keys()), tuple(row))
            for sess in source.sessions(run_id):
                c.execute(insert("run_sessions", list(sess)), tuple(sess.values()))
            c.executemany(insert("results", STORED_COLUMNS), [tuple(r) for r in results])
        return len(results)

    def count(self, run_id: str) -> int:
        return int(self._conn.execute("SELECT COUNT(*) FROM results WHERE run_id = ?", (run_id,)).fetchone()[0])

    def result(self, run_id: str, method: str, trial_id: str) -> dict | None:
        row = self._conn.execute("SELECT * FROM results WHERE run_id = ? AND method = ? AND trial_id = ?",
                                 (run_id, method, trial_id)).fetchone()
        return None if row is None else dict(row)

    def verdict_flips(self, run_id: str) -> dict[str, tuple[int, int]]:
        """Per method of a run whose trials carry verdict votes (the ``majority3`` rule):
        (perturbed votes that differ from their trial's first, perturbed votes)."""
        out: dict[str, list[int]] = {}
        for method, text in self._conn.execute("SELECT method, result_json FROM results WHERE run_id = ?", (run_id,)):
            votes = json.loads(text).get("verdict_votes") or []
            if len(votes) > 1:
                c = out.setdefault(method, [0, 0])
                c[0] += sum(v != votes[0] for v in votes[1:])
                c[1] += len(votes) - 1
        return {m: (f, n) for m, (f, n) in out.items()}

    def to_dataframe(self, run_id: str):
        """The run's results as a pandas DataFrame with exactly :data:`RESULT_COLUMNS` (module docstring)."""
        import numpy as np
        import pandas as pd

        self.run(run_id)  # RunNotFoundError for an unknown run
        rows = self._conn.execute(
            f"SELECT {', '.join(RESULT_COLUMNS)} FROM results WHERE run_id = ? ORDER BY method, object_id, trial_index, trial_id",
            (run_id,)).fetchall()
        df = pd.DataFrame([tuple(r) for r in rows], columns=list(RESULT_COLUMNS))
        for c in FLOAT_COLUMNS:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype("float64")
        for c in ("trial_index", "seed"):
            df[c] = df[c].astype("int64")
        for c in ("tsr", "scr"):
            df[c] = df[c].astype(bool)
        for c in ("run_id", "method", "trial_id", "protocol", "object_id", "scene_id", "instruction_id", "failure_message"):
            df[c] = df[c].astype(object)
        for c in ("failure_category", "recording_path"):
            df[c] = pd.Series([None if (v is None or (isinstance(v, float) and np.isnan(v))) else v for v in df[c]],
                              dtype=object, index=df.index)
        return df.reset_index(drop=True)

    def wait_until(self, run_id: str, n: int, timeout_s: float, poll_s: float = 0.1) -> bool:
        """Poll until the run has at least ``n`` results (tests, monitoring); False on timeout."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.count(run_id) >= n:
                return True
            time.sleep(poll_s)
        return False
