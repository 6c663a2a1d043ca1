"""The local process pool stops its workers when its run is stopped (SIGTERM or an error)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from photohoi_bench.protocol.executors import LocalExecutor

# a run that yields one quick result, prints its workers' pids, then waits on two long trials
_SCRIPT = textwrap.dedent("""
    import multiprocessing as mp, sys, time
    from photohoi_bench.protocol.executors import LocalExecutor

    if __name__ == "__main__":
        with LocalExecutor(2) as ex:
            for i, _ in enumerate(ex.imap_unordered(time.sleep, [0.0, 120.0, 120.0])):
                if i == 0:
                    print(" ".join(str(p.pid) for p in mp.active_children()), flush=True)
""")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie is gone but not yet reaped
        return f.read().split(")")[-1].split()[0] != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to tell a live worker from a zombie")
def test_sigterm_stops_the_workers(tmp_path):
    script = tmp_path / "run.py"
    script.write_text(_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    pids = [int(p) for p in proc.stdout.readline().split()]
    assert pids, "the pool started no worker"
    assert all(_alive(p) for p in pids)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    deadline = time.monotonic() + 20
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(p) for p in pids), "workers outlived the stopped run"


def test_an_error_in_the_run_stops_the_workers():
    import multiprocessing as mp

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(RuntimeError), LocalExecutor(1) as ex:
        assert signal.getsignal(signal.SIGTERM) is not before  # SIGTERM unwinds the block while it runs
        results = ex.imap_unordered(time.sleep, [0.0, 120.0])
        next(results)
        workers = mp.active_children()
        assert workers
        raise RuntimeError("the run's own code failed")
    for p in workers:
        p.join(timeout=20)
    assert not any(p.is_alive() for p in workers)
    assert signal.getsignal(signal.SIGTERM) is before  # the caller's handler is back
