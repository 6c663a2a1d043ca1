"""``photohoi-bench inspect``: open the rerun viewer on the recordings of selected trials.

With a display (``$DISPLAY`` or ``$WAYLAND_DISPLAY``) the native viewer opens the files; without
one, the rerun CLI hosts the web viewer and its gRPC proxy, both bound to 127.0.0.1 (never
0.0.0.0: ``--bind 127.0.0.1``), on free ports, and :func:`inspect_command` returns the URL to
open (the CLI prints it). Analytics are off (``RERUN_ANALYTICS=false``). Nothing is printed here.

Selection: :func:`select_trials` filters a results frame by method, object, failures and trial
id; :func:`recording_files` resolves the selected rows' ``recording_path`` (relative paths are
taken relative to the run's folder).
"""

from __future__ import annotations

import ipaddress
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from photohoi_bench.core.errors import PhotoHOIError, SchemaError

logger = logging.getLogger(__name__)

__all__ = ["LOOPBACK", "InspectSession", "RecordingNotFoundError", "viewer_preexec", "has_display", "inspect_command", "inspect_trials", "recording_files",
           "rerun_executable", "select_trials", "viewer_argv", "web_viewer_url"]

LOOPBACK = "127.0.0.1"
#: signals after which ``inspect`` stops its viewer and exits. SIGINT (Ctrl-C) is handled here too
#: rather than left to Python's KeyboardInterrupt: a process started with SIGINT ignored (a
#: background job of a script, as CI launches) gets no such handler, and would never stop
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: linux/prctl.h: deliver a signal to this process when its parent dies
PR_SET_PDEATHSIG = 1


class RecordingNotFoundError(PhotoHOIError, FileNotFoundError):
    """A selected trial's ``.rrd`` is not on disk (pruned, or the run folder moved)."""


def viewer_preexec(parent_pid: int) -> Callable[[], None]:
    """A ``preexec_fn`` for the viewer: on Linux it asks the kernel to SIGTERM the viewer when
    ``inspect`` dies (even by SIGKILL), via ``prctl(PR_SET_PDEATHSIG)``; if the parent died
    before that took effect the child exits at once. Elsewhere a no-op (the signal handlers of
    :meth:`InspectSession.wait_or_stop` remain)."""

    def preexec() -> None:
        if sys.platform.startswith("linux"):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
            if os.getppid() != parent_pid:  # the parent is gone already: the signal will not come
                os._exit(1)

    return preexec


@dataclass
class InspectSession:
    """A started viewer: the command line, the web URL (None for the native viewer), the process."""

    argv: list[str]
    url: str | None
    process: subprocess.Popen | None = None
    recordings: list[Path] = field(default_factory=list)
    #: the viewer's process group (its own session), None when unknown
    pgid: int | None = None
    #: a temporary folder of routed asset files (:func:`with_run_assets`), removed by stop()
    tempdir: Path | None = None

    @property
    def web(self) -> bool:
        return self.url is not None

    def wait(self, timeout: float | None = None) -> int | None:
        return None if self.process is None else self.process.wait(timeout)

    def wait_or_stop(self, on_ready: Callable[[], None] | None = None) -> int | None:
        """Wait for the viewer; Ctrl-C, SIGTERM or SIGHUP stop it (its whole group) first, then
        return. ``on_ready`` is called once the handlers are in place. The previous signal
        handlers are restored."""

        def _raise(signum, frame):
            raise KeyboardInterrupt(signal.Signals(signum).name)

        previous = {}
        mask = None
        try:
            for sig in STOP_SIGNALS:
                previous[sig] = signal.signal(sig, _raise)
            # a parent that blocked them (a pool's worker setup, a test runner) passes the mask on
            # through exec; a blocked Ctrl-C would never reach the handlers
            mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
        except ValueError:  # not the main thread: no handlers, stop() in finally still runs
            pass
        try:
            if on_ready is not None:
                on_ready()
            return self.wait()
        except KeyboardInterrupt:
            return None
        finally:
            self.stop()
            if mask is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def stop(self, timeout: float = 10.0) -> None:
        """Terminate the viewer: its whole process group (it runs in a session of its own, so a
        wrapper's child viewer goes too), then kill it if it does not exit within ``timeout``."""
        p = self.process
        if p is None:
            self._cleanup()
            return
        if p.poll() is None:
            self._signal(signal.SIGTERM)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                self._signal(signal.SIGKILL)
                p.wait(timeout)
        if self.pgid is not None:  # members of the group left behind, if any
            try:
                os.killpg(self.pgid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        self._cleanup()

    def _cleanup(self) -> None:
        if self.tempdir is not None:
            shutil.rmtree(self.tempdir, ignore_errors=True)
            self.tempdir = None

    def _signal(self, sig: int) -> None:
        try:
            if self.pgid is not None:
                os.killpg(self.pgid, sig)
            elif sig == signal.SIGKILL:
                self.process.kill()
            else:
                self.process.terminate()
        except (ProcessLookupError, PermissionError):
            pass


# ----------------------------------------------------------------------------------------------
# selection
# ----------------------------------------------------------------------------------------------
def _as_list(v: str | Iterable[str] | None) -> list[str] | None:
    if v is None:
        return None
    return [v] if isinstance(v, str) else [str(x) for x in v]


def _missing(v: object) -> bool:
    return v is None or v is pd.NA or (isinstance(v, float) and v != v)


def select_trials(df: pd.DataFrame, *, method: str | Iterable[str] | None = None, object_id: str | Iterable[str] | None = None,
                  failures: bool = False, trial_id: str | Iterable[str] | None = None, recorded_only: bool = True) -> pd.DataFrame:
    """The rows of ``df`` that match every given filter (``failures``: TSR or SCR failed, i.e.
    a failure category is set); with ``recorded_only`` only rows that have a recording. An unknown
    method / object / trial id is an error naming the known ones."""
    for col in ("method", "object_id", "trial_id", "failure_category", "recording_path"):
        if col not in df.columns:
            raise ValueError(f"results DataFrame: no column {col!r}")
    mask = pd.Series(True, index=df.index)
    for col, want in (("method", _as_list(method)), ("object_id", _as_list(object_id)), ("trial_id", _as_list(trial_id))):
        if want is None:
            continue
        have = set(df[col].astype(str))
        unknown = [w for w in want if w not in have]
        if unknown:
            known = sorted(have)
            shown = ", ".join(known[:20]) + (" ..." if len(known) > 20 else "")
            flag = {"method": "--method", "object_id": "--object", "trial_id": "--trial"}[col]
            raise SchemaError(f"inspect {flag}: unknown {col.replace('_id', '')} {', '.join(map(repr, unknown))} (known: {shown})")
        mask &= df[col].astype(str).isin(want)
    if failures:
        mask &= ~df["failure_category"].map(_missing)
    if recorded_only:
        mask &= ~df["recording_path"].map(_missing)
    return df[mask]


def recording_files(rows: pd.DataFrame, run_dir: str | os.PathLike | None = None, *, must_exist: bool = True) -> list[Path]:
    """The ``.rrd`` files of ``rows`` (relative ``recording_path`` values under ``run_dir``), in row
    order, without duplicates. A ``recording_path`` that names a trial's manifest (``.json``) means
    the ``.rrd`` beside it with the same stem; a manifest without one is skipped (logged). Missing
    ``.rrd`` files raise FileNotFoundError naming them (when ``must_exist``)."""
    base = Path(run_dir) if run_dir is not None else None
    out: list[Path] = []
    for v in rows["recording_path"]:
        if _missing(v):
            continue
        p = Path(str(v))
        if not p.is_absolute() and base is not None:
            p = base / p
        if p.suffix != ".rrd":
            rrd = p.with_suffix(".rrd")
            if not rrd.is_file():
                logger.info("inspect: %s has no recording beside it (%s); skipped", p, rrd.name)
                continue
            p = rrd
        if p not in out:
            out.append(p)
    if must_exist:
        absent = [str(p) for p in out if not p.is_file()]
        if absent:
            raise RecordingNotFoundError(f"inspect: recording file(s) not found: {', '.join(absent[:10])}" + (" ..." if len(absent) > 10 else "")
                                         + " (pruned, or the run folder moved?)")
    return out


# ----------------------------------------------------------------------------------------------
# the viewer command
# ----------------------------------------------------------------------------------------------
def with_run_assets(recordings: Sequence[Path], tempdir: Path | Callable[[], Path], rerun_bin: str) -> list[Path]:
    """The files to open for ``recordings``: a trial recorded in a run keeps its meshes in the
    run's ``assets/`` folder (:func:`photohoi_bench.viz.trial_log.read_assets_pointer`); each such
    trial gets a copy of its asset files routed to its recording id (``rerun rrd route``, so the
    viewer merges them into the trial) plus the run's blueprint, once. Other recordings pass as they are.
    ``tempdir``: the folder of the routed copies, or a function that makes it (called only if needed)."""
    from photohoi_bench.viz.trial_log import read_assets_pointer

    out: list[Path] = []
    blueprints: list[Path] = []
    for i, rrd in enumerate(recordings):
        pointer = read_assets_pointer(rrd)
        if pointer is None:
            out.append(rrd)
            continue
        assets = [(rrd.parent / a).resolve() for a in pointer["assets"]]
        absent = [str(a) for a in assets if not a.is_file()]
        if absent:
            raise RecordingNotFoundError(f"inspect: {rrd}: its run's mesh file(s) not found: {', '.join(absent[:3])}")
        routed = (tempdir if isinstance(tempdir, Path) else tempdir()) / f"{i:05d}-assets.rrd"
        done = subprocess.run([rerun_bin, "rrd", "route", "--recording-id", str(pointer["recording_id"]), *map(str, assets),
                               "-o", str(routed)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True, env={**os.environ, "RERUN_ANALYTICS": "false"}, timeout=120)
        if done.returncode != 0:
            raise RuntimeError(f"inspect: rerun rrd route failed on {rrd}'s assets: {done.stderr.strip()[-500:]}")
        out += [routed, rrd]
        bp = (rrd.parent / pointer["blueprint"]).resolve() if pointer.get("blueprint") else None
        if bp is not None and bp.is_file() and bp not in blueprints:
            blueprints.append(bp)
    return blueprints + out


def has_display(env: Mapping[str, str] | None = None) -> bool:
    env = os.environ if env is None else env
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def rerun_executable() -> str:
    """The ``rerun`` CLI binary of this environment (the ``rerun_cli`` package's executable, not
    its Python wrapper, so that stopping the process stops the viewer), else ``rerun`` next to the
    interpreter or on PATH."""
    try:
        import rerun_cli

        binary = Path(rerun_cli.__file__).with_name("rerun")
        if binary.is_file() and os.access(binary, os.X_OK):
            return str(binary)
    except ImportError:
        pass
    exe = Path(sys.executable).with_name("rerun")
    if exe.is_file():
        return str(exe)
    found = shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("the rerun CLI was not found (install rerun-sdk in this environment)")
    return found


def _check_loopback(bind: str) -> str:
    host = "127.0.0.1" if bind == "localhost" else bind
    try:
        ok = ipaddress.ip_address(host).is_loopback
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f"inspect: bind address {bind!r} is not a loopback address; the viewer is only served on 127.0.0.1")
    return host


def free_port(host: str = LOOPBACK) -> int:
    """A TCP port free on ``host`` now (the OS picks it)."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def web_viewer_url(web_viewer_port: int, grpc_port: int, host: str = LOOPBACK) -> str:
    """The web viewer's address with its data source (the CLI's gRPC proxy) in ``?url=``."""
    h = f"[{host}]" if ":" in host else host
    source = f"rerun+http://{h}:{grpc_port}/proxy"
    return f"http://{h}:{web_viewer_port}?url={urllib.parse.quote(source, safe='')}"


def viewer_argv(recordings: Sequence[str | os.PathLike], *, web: bool, bind: str = LOOPBACK, grpc_port: int | None = None,
                web_viewer_port: int | None = None, rerun_bin: str | None = None) -> list[str]:
    """The rerun CLI command line: native viewer (``rerun FILES --bind 127.0.0.1``) or web viewer
    (``rerun FILES --web-viewer --bind 127.0.0.1 --port P --web-viewer-port W``)."""
    host = _check_loopback(bind)
    argv = [rerun_bin or rerun_executable(), *(os.fspath(p) for p in recordings), "--bind", host]
    if web:
        if grpc_port is None or web_viewer_port is None:
            raise ValueError("viewer_argv: the web viewer needs grpc_port and web_viewer_port")
        argv += ["--web-viewer", "--port", str(int(grpc_port)), "--web-viewer-port", str(int(web_viewer_port))]
    elif grpc_port is not None:
        argv += ["--port", str(int(grpc_port))]
    return argv


def _wait_listening(host: str, port: int, process: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"inspect: the rerun viewer exited with code {process.returncode} before serving")
        try:
            with socket.create_connection((host, port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.1)
    raise TimeoutError(f"inspect: the rerun web viewer did not listen on {host}:{port} within {timeout_s:.0f} s")


def inspect_command(recording_paths: Sequence[str | os.PathLike], *, web: bool | None = None, bind: str = LOOPBACK,
                    grpc_port: int | None = None, web_viewer_port: int | None = None, rerun_bin: str | None = None,
                    env: Mapping[str, str] | None = None, wait_ready: bool = True, ready_timeout_s: float = 30.0,
                    popen: Callable[..., subprocess.Popen] = subprocess.Popen, prepare_assets: bool = True) -> InspectSession:
    """Start the rerun viewer on ``recording_paths`` and return the session (the caller waits on
    it or stops it; the CLI prints ``session.url`` and waits).

    ``web=None`` chooses the web viewer when there is no display. The web viewer and its gRPC
    proxy listen on ``bind`` (loopback only) on free ports unless given; with ``wait_ready`` the
    call returns once the web port accepts connections.
    """
    paths = [Path(p) for p in recording_paths]
    if not paths:
        raise SchemaError("inspect: no recording selected (were the trials recorded? see --record)")
    absent = [str(p) for p in paths if not p.is_file()]
    if absent:
        raise RecordingNotFoundError(f"inspect: recording file(s) not found: {', '.join(absent)}")
    host = _check_loopback(bind)
    rerun_bin = rerun_bin or rerun_executable()
    made: list[Path] = []

    def make_tempdir() -> Path:
        if not made:
            made.append(Path(tempfile.mkdtemp(prefix="photohoi-inspect-")))
        return made[0]

    if prepare_assets:
        try:
            paths = with_run_assets(paths, make_tempdir, rerun_bin)
        except BaseException:
            for d in made:
                shutil.rmtree(d, ignore_errors=True)
            raise
    tempdir = made[0] if made else None
    run_env = dict(os.environ if env is None else env)
    run_env["RERUN_ANALYTICS"] = "false"
    use_web = (not has_display(run_env)) if web is None else bool(web)
    url = None
    if use_web:
        grpc_port = grpc_port or free_port(host)
        web_viewer_port = web_viewer_port or free_port(host)
        url = web_viewer_url(web_viewer_port, grpc_port, host)
    argv = viewer_argv(paths, web=use_web, bind=host, grpc_port=grpc_port, web_viewer_port=web_viewer_port, rerun_bin=rerun_bin)
    logger.info("starting the rerun viewer: %s", " ".join(argv))
    try:
        proc = popen(argv, env=run_env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     start_new_session=True, preexec_fn=viewer_preexec(os.getpid()))
    except BaseException:
        if tempdir is not None:
            shutil.rmtree(tempdir, ignore_errors=True)
        raise
    pid = getattr(proc, "pid", None)
    session = InspectSession(argv, url, proc, paths, pgid=pid if isinstance(pid, int) and pid > 0 else None, tempdir=tempdir)
    if use_web and wait_ready:
        try:
            _wait_listening(host, int(web_viewer_port), proc, ready_timeout_s)
        except Exception:
            session.stop()
            raise
        logger.info("rerun web viewer at %s", url)
    return session


def inspect_trials(df: pd.DataFrame, run_dir: str | os.PathLike | None = None, *, method=None, object_id=None,
                   failures: bool = False, trial_id=None, web: bool | None = None, **kwargs) -> InspectSession:
    """Select trials of a results frame (see :func:`select_trials`) and open their recordings."""
    rows = select_trials(df, method=method, object_id=object_id, failures=failures, trial_id=trial_id)
    if rows.empty:
        raise SchemaError("inspect: no recorded trial matches the selection (record failures or all trials with --record)")
    return inspect_command(recording_files(rows, run_dir), web=web, **kwargs)
