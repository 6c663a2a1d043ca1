"""``inspect``: trial selection, the rerun command line (loopback only, web viewer without a
display), and one real web viewer started on 127.0.0.1 and stopped."""

from __future__ import annotations

import os
import socket
import urllib.parse
import urllib.request
from pathlib import Path

import pandas as pd
import pytest

from photohoi_bench.report.synthetic import synthetic_results
from photohoi_bench.viz import inspect as insp


@pytest.fixture
def df() -> pd.DataFrame:
    return synthetic_results(methods=("graspd", "photohoi-v1"), objects=("banana", "mug"), trials_per_object=6)


def test_select_trials(df):
    rows = insp.select_trials(df, method="photohoi-v1", object_id="mug")
    assert set(rows["method"]) == {"photohoi-v1"} and set(rows["object_id"]) == {"mug"}
    assert rows["recording_path"].notna().all()
    fails = insp.select_trials(df, failures=True)
    assert len(fails) and fails["failure_category"].notna().all()
    one = insp.select_trials(df, method="graspd", trial_id="banana-000")
    assert len(one) == 1
    allrec = insp.select_trials(df, recorded_only=False)
    assert len(allrec) == len(df)
    with pytest.raises(ValueError, match="unknown method"):
        insp.select_trials(df, method="nope")


def test_recording_files(df, tmp_path):
    rows = insp.select_trials(df, method="graspd", trial_id="banana-000")
    rel = rows["recording_path"].iloc[0]
    with pytest.raises(FileNotFoundError, match="not found"):
        insp.recording_files(rows, tmp_path)
    (tmp_path / rel).parent.mkdir(parents=True)
    (tmp_path / rel).write_bytes(b"x")
    assert insp.recording_files(rows, tmp_path) == [tmp_path / rel]
    # a manifest path means the .rrd beside it; a manifest without one is skipped
    man = rows.assign(recording_path=[rel.replace(".rrd", ".json")])
    assert insp.recording_files(man, tmp_path) == [tmp_path / rel]
    assert insp.recording_files(man.assign(recording_path=["other/x.json"]), tmp_path) == []


def test_has_display():
    assert not insp.has_display({})
    assert insp.has_display({"DISPLAY": ":0"}) and insp.has_display({"WAYLAND_DISPLAY": "wayland-0"})


def test_viewer_argv_loopback_only():
    web = insp.viewer_argv(["a.rrd", "b.rrd"], web=True, grpc_port=5001, web_viewer_port=5002, rerun_bin="rerun")
    assert web == ["rerun", "a.rrd", "b.rrd", "--bind", "127.0.0.1", "--web-viewer", "--port", "5001", "--web-viewer-port", "5002"]
    native = insp.viewer_argv(["a.rrd"], web=False, rerun_bin="rerun")
    assert native == ["rerun", "a.rrd", "--bind", "127.0.0.1"] and "0.0.0.0" not in native
    for bad in ("0.0.0.0", "::", "192.168.1.2"):
        with pytest.raises(ValueError, match="loopback"):
            insp.viewer_argv(["a.rrd"], web=True, bind=bad, grpc_port=1, web_viewer_port=2, rerun_bin="rerun")
    url = insp.web_viewer_url(5002, 5001)
    assert url.startswith("http://127.0.0.1:5002?url=")
    assert urllib.parse.unquote(url.split("url=", 1)[1]) == "rerun+http://127.0.0.1:5001/proxy"


class _FakePopen:
    def __init__(self, argv, **kw):
        self.argv, self.kw, self.returncode = argv, kw, None

    def poll(self):
        return self.returncode

    def terminate(self):
        self.returncode = -15

    def wait(self, timeout=None):
        return self.returncode

    kill = terminate


def test_inspect_command_chooses_web_without_display(tmp_path):
    rec = tmp_path / "t.rrd"
    rec.write_bytes(b"x")
    s = insp.inspect_command([rec], env={"PATH": "/usr/bin"}, rerun_bin="rerun", popen=_FakePopen, wait_ready=False)
    assert s.web and "--web-viewer" in s.argv and s.argv[s.argv.index("--bind") + 1] == "127.0.0.1"
    assert s.process.kw["env"]["RERUN_ANALYTICS"] == "false"
    assert s.url.startswith("http://127.0.0.1:")
    s = insp.inspect_command([rec], env={"DISPLAY": ":0"}, rerun_bin="rerun", popen=_FakePopen)
    assert not s.web and s.url is None and "--web-viewer" not in s.argv
    with pytest.raises(ValueError, match="no recording"):
        insp.inspect_command([], rerun_bin="rerun", popen=_FakePopen)
    with pytest.raises(FileNotFoundError):
        insp.inspect_command([tmp_path / "absent.rrd"], rerun_bin="rerun", popen=_FakePopen)


def test_web_viewer_serves_on_loopback(tmp_path):
    """Start the real web viewer on a recording, fetch its page from 127.0.0.1, stop it."""
    from photohoi_bench.viz.rerun_log import new_recording

    rec = new_recording("inspect-test", tmp_path / "t.rrd")
    rec.flush()
    rec.disconnect()
    session = insp.inspect_command([tmp_path / "t.rrd"], web=True, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    try:
        assert session.url.startswith("http://127.0.0.1:")
        port = int(session.url.split(":")[2].split("?")[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            assert r.status == 200
        # nothing listens on the other interfaces for that port
        other = socket.gethostbyname(socket.gethostname())
        if not other.startswith("127."):
            with pytest.raises(OSError):
                socket.create_connection((other, port), timeout=1).close()
    finally:
        session.stop()
    assert session.process.poll() is not None
    with pytest.raises(ProcessLookupError):  # the viewer's whole process group is gone
        os.killpg(session.pgid, 0)


# --- the viewer ends with inspect ---------------------------------------------------------------------
_CHILD = """
import sys, time
from pathlib import Path
from photohoi_bench.viz import inspect as insp
s = insp.inspect_command([Path(sys.argv[1])], web=False, rerun_bin=sys.argv[2], prepare_assets=False,
                         env={"PATH": "/usr/bin:/bin"})
s.wait_or_stop(on_ready=lambda: print(s.process.pid, flush=True))
print("stopped", flush=True)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ("Z", "X")  # a zombie has ended (its new parent may not reap it at once)


def _gone(pid: int, timeout_s: float = 20.0) -> bool:
    import time

    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if not _alive(pid):
            return True
        time.sleep(0.05)
    return False


def _start_inspect(tmp_path, preexec_fn=None):
    import subprocess
    import sys

    viewer = tmp_path / "fake-viewer"
    viewer.write_text(f"#!{sys.executable}\nimport time\ntime.sleep(120)\n")
    viewer.chmod(0o755)
    rec = tmp_path / "t.rrd"
    rec.write_bytes(b"x")
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(rec), str(viewer)], stdout=subprocess.PIPE, text=True,
                             preexec_fn=preexec_fn)
    pid = int(child.stdout.readline())
    assert _alive(pid)
    return child, pid


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT", "SIGHUP"])
def test_the_viewer_ends_when_inspect_is_signalled(tmp_path, sig):
    import signal

    child, pid = _start_inspect(tmp_path)
    try:
        child.send_signal(getattr(signal, sig))
        assert child.wait(timeout=30) == 0 and "stopped" in child.stdout.read()
        assert _gone(pid), f"the viewer {pid} outlived inspect after {sig}"
    finally:
        if child.poll() is None:
            child.kill()
        if _alive(pid):
            os.kill(pid, 9)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
@pytest.mark.parametrize("how", ["ignored", "blocked"])
def test_ctrl_c_stops_inspect_started_with_sigint_ignored_or_blocked(tmp_path, how):
    """A background job of a script inherits SIGINT ignored (CI launches tests so), a pool worker may
    inherit it blocked: Python then installs no KeyboardInterrupt handler, so inspect handles SIGINT itself."""
    import signal

    def preexec():
        if how == "ignored":
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        else:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})

    child, pid = _start_inspect(tmp_path, preexec)
    try:
        child.send_signal(signal.SIGINT)
        assert child.wait(timeout=30) == 0 and "stopped" in child.stdout.read()
        assert _gone(pid), f"the viewer {pid} outlived inspect after SIGINT ({how})"
    finally:
        if child.poll() is None:
            child.kill()
        if _alive(pid):
            os.kill(pid, 9)


@pytest.mark.skipif(not os.uname().sysname == "Linux", reason="PR_SET_PDEATHSIG is Linux's")
def test_the_viewer_ends_when_inspect_is_killed(tmp_path):
    import signal

    child, pid = _start_inspect(tmp_path)
    try:
        child.send_signal(signal.SIGKILL)  # no handler runs: the kernel's parent-death signal must end it
        child.wait(timeout=30)
        assert _gone(pid), f"the viewer {pid} outlived a killed inspect"
    finally:
        if _alive(pid):
            os.kill(pid, 9)
