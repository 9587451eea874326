"""Local Dask workers die with their driver (highfidelity/runs/worker_lifetime.py).

A driver process opens the same local cluster ``frog generate`` opens
(``highfidelity.runs.generate.open_client``), gives each worker a case that holds the GIL
(as a numba passage does), prints the workers' pids and waits; ``kill -9`` of the driver
alone must end every worker within seconds.  Without :class:`DieWithDriver` this test
fails: distributed's own parent watch is a thread that needs the GIL, so the workers go
on until their case ends.  The slow tier checks the
same on a real ``frog generate`` (tests/test_robustness_runs.py).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from highfidelity.runs.worker_lifetime import watch_parent

DRIVER = r"""
import os, sys, time
from highfidelity.runs.generate import open_client

def busy(i):
    # a case that holds the GIL for minutes, as a numba passage holds it for its run:
    # libc sleep called through PyDLL keeps the GIL
    import ctypes
    ctypes.PyDLL(None).sleep(300)
    return i

if __name__ == "__main__":
    with open_client(None, 2) as (client, k, desc):
        pids = client.run(os.getpid)
        futs = client.map(busy, range(2))
        while sum(len(v) for v in client.processing().values()) < 2:
            time.sleep(0.05)
        time.sleep(0.5)
        print(" ".join(str(p) for p in pids.values()), flush=True)
        time.sleep(600)
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (exited, not yet reaped by init) counts as gone
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_kill_9_of_the_driver_ends_its_local_workers(tmp_path):
    """SIGKILL of the driver only, while both workers compute a case: both worker
    processes are gone within 5 s (the case would hold them for 300 s)."""
    proc = subprocess.Popen([sys.executable, "-c", DRIVER], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    try:
        line = proc.stdout.readline()
        workers = [int(p) for p in line.split()]
        assert len(workers) == 2 and all(_alive(p) for p in workers), line
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 5
        while any(_alive(p) for p in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(p) for p in workers), "workers outlived their driver"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
        proc.stdout.close()


def test_watch_parent_leaves_processes_it_did_not_start_alone():
    """On a process whose parent is not the given driver (a worker of an existing
    cluster) the watch does not start."""
    assert watch_parent(os.getppid() + 1_000_000) is None


def _worker_filters_shutdown_heartbeat() -> bool:
    import logging

    from highfidelity.runs.worker_lifetime import ShutdownHeartbeatFilter

    return any(isinstance(f, ShutdownHeartbeatFilter) for f in logging.getLogger("distributed.worker").filters)


def test_a_local_worker_drops_the_heartbeat_error_of_a_closing_cluster_only():
    """CI once printed distributed's "Failed to communicate with scheduler during
    heartbeat." traceback after a ``frog generate`` that had finished every case (the
    scheduler, in the driver, closed before the nanny ended a worker on a loaded machine).
    Every worker of the cluster ``frog generate`` opens carries the filter; the filter
    drops that one record and passes every other (also other errors of the same logger)."""
    import logging

    from highfidelity.runs.generate import open_client
    from highfidelity.runs.worker_lifetime import ShutdownHeartbeatFilter, quiet_shutdown_heartbeat

    with open_client(None, 1) as (client, k, desc):
        assert list(client.run(_worker_filters_shutdown_heartbeat).values()) == [True]
    f = ShutdownHeartbeatFilter()

    def rec(msg):
        return logging.LogRecord("distributed.worker", logging.ERROR, __file__, 1, msg, None, None)

    assert not f.filter(rec("Failed to communicate with scheduler during heartbeat."))
    assert f.filter(rec("Compute Failed"))
    assert f.filter(rec("Scheduler was unaware of this worker; shutting down."))
    assert not quiet_shutdown_heartbeat(os.getppid() + 1_000_000)  # not a local worker: untouched
