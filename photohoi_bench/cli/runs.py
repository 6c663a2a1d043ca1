"""``photohoi-bench runs prune`` and ``runs import``: manage stored runs.

``photohoi-bench runs import --from SRC RUN [RUN ...] [--db PATH]`` copies runs (their rows,
sessions and results, unchanged) from the store SRC into ``--db``, so that runs measured in
different stores (other machines, a separate run of one new method) can be reported together
(``photohoi-bench report RUN_A RUN_B --db PATH``). A run id the target already has is refused.
Their recordings stay where SRC's runs wrote them.

``runs prune`` frees the disk a run's recordings and trial artefacts take:

``photohoi-bench runs prune (--run RUN ... | --older-than DAYS) [--db PATH] [--dry-run] [--json]``
deletes, for each selected run of the store, its ``trials/`` (recordings, sequences, replays,
manifests) and ``assets/`` (shared meshes) folders under the run's folder. The results stay in the
store, so ``results`` and ``report`` still work; ``inspect`` then says the recordings were pruned.
A run still marked ``running`` is skipped. ``--dry-run`` prints what it would free and deletes
nothing. The store is opened read-only.

``--json``: ``{"dry_run", "freed_bytes", "items": [{run_id, run_dir, created_at, status, bytes,
pruned, skipped}]}``.
"""

from __future__ import annotations

import json
import shutil
import sys
from datetime import datetime, timedelta, timezone
from pathlib import Path

from photohoi_bench.cli.vocabulary import DB_HELP, JSON_HELP
from photohoi_bench.core.errors import SchemaError

__all__ = ["PRUNED_SUBFOLDERS", "add_runs_commands", "import_runs", "prune_runs"]

#: what pruning deletes in a run's folder (the report and the store's rows are kept)
PRUNED_SUBFOLDERS = ("trials", "assets")
SECONDS_PER_DAY = 86400.0


def _folder_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink()) if path.is_dir() else 0


def _created(meta: dict) -> datetime:
    return datetime.fromisoformat(str(meta["created_at"]).replace("Z", "+00:00"))


def prune_runs(db, run_ids: list[str] | None = None, older_than_days: float | None = None, *, dry_run: bool = False,
               now: datetime | None = None) -> dict:
    """Select runs by id or by age and delete their :data:`PRUNED_SUBFOLDERS` (module docstring).
    Every named run must exist (checked before anything is deleted)."""
    from photohoi_bench.protocol.store import ResultsStore

    if not run_ids and older_than_days is None:
        raise SchemaError("runs prune: give --run RUN (repeatable) or --older-than DAYS")
    if older_than_days is not None and not older_than_days >= 0:
        raise SchemaError(f"--older-than: expected a number of days >= 0, got {older_than_days}")
    with ResultsStore(db, readonly=True) as store:
        metas = [store.run(r) for r in dict.fromkeys(run_ids)] if run_ids else store.runs()
    if older_than_days is not None:
        cutoff = (now or datetime.now(timezone.utc)) - timedelta(seconds=older_than_days * SECONDS_PER_DAY)
        metas = [m for m in metas if _created(m) < cutoff]
    items, freed = [], 0
    for meta in metas:
        run_dir = meta["config"].get("run_dir")
        item = {"run_id": meta["run_id"], "run_dir": run_dir, "created_at": meta["created_at"], "status": meta["status"],
                "bytes": 0, "pruned": False, "skipped": None}
        if not run_dir:
            item["skipped"] = "the run has no folder"
        elif meta["status"] == "running":
            item["skipped"] = "still running (or killed: resume it first)"
        else:
            folders = [Path(run_dir) / name for name in PRUNED_SUBFOLDERS]
            item["bytes"] = sum(_folder_bytes(f) for f in folders)
            if not dry_run:
                for f in folders:
                    shutil.rmtree(f, ignore_errors=True)
                item["pruned"] = True
            freed += item["bytes"]
        items.append(item)
    return {"dry_run": bool(dry_run), "freed_bytes": int(freed), "items": items}


def _size(n: int) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} B"


def cmd_runs_prune(args) -> int:
    doc = prune_runs(args.db, args.run, args.older_than, dry_run=args.dry_run)
    if args.json:
        sys.stdout.write(json.dumps(doc, indent=2, sort_keys=True) + "\n")
        return 0
    verb = "would free" if doc["dry_run"] else "freed"
    for i in doc["items"]:
        what = f"skipped: {i['skipped']}" if i["skipped"] else f"{verb} {_size(i['bytes'])}"
        sys.stdout.write(f"{i['run_id']}  ({i['created_at']}, {i['status']})  {what}\n")
    sys.stdout.write(f"{len(doc['items'])} run(s); {verb} {_size(doc['freed_bytes'])} "
                     f"({', '.join(PRUNED_SUBFOLDERS)} folders; results and reports kept)\n")
    return 0


def import_runs(source_db, run_ids: list[str], db) -> dict[str, int]:
    """{run: results copied} of ``runs import`` (module docstring): every run is checked in the
    source before anything is written; each is copied in its own transaction."""
    from photohoi_bench.protocol.store import ResultsStore

    with ResultsStore(source_db, readonly=True) as source:
        for r in run_ids:
            source.run(r)
        with ResultsStore(db) as target:
            return {r: target.import_run(source, r) for r in dict.fromkeys(run_ids)}


def cmd_runs_import(args) -> int:
    copied = import_runs(args.source, args.run, args.db)
    for r, n in copied.items():
        sys.stdout.write(f"{r}: {n} results imported from {args.source} into {args.db}\n")
    return 0


def add_runs_commands(sub) -> None:
    from photohoi_bench.protocol.store import DEFAULT_DB_PATH

    runs = sub.add_parser("runs", help="manage stored runs' files").add_subparsers(dest="runs_command", required=True)
    p = runs.add_parser("prune", help="delete old runs' recordings and trial artefacts (results and reports are kept)")
    p.add_argument("--run", action="append", metavar="RUN", help="a run to prune (repeatable)")
    p.add_argument("--older-than", type=float, metavar="DAYS", help="prune every run created more than DAYS days ago")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help=DB_HELP)
    p.add_argument("--dry-run", action="store_true", help="print what would be freed; delete nothing")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.set_defaults(func=cmd_runs_prune)
    p = runs.add_parser("import", help="copy runs from another results store into this one (to report them together)")
    p.add_argument("run", nargs="+", metavar="RUN", help="a run of the source store")
    p.add_argument("--from", dest="source", required=True, metavar="SRC", help="the source results store (read only)")
    p.add_argument("--db", default=DEFAULT_DB_PATH, help=f"the target results store (default {DEFAULT_DB_PATH}; created if absent)")
    p.set_defaults(func=cmd_runs_import)
