"""Local Dask workers die with the driver that started them.

A ``LocalCluster``'s nannies live in the driver process (``frog generate``, ``frog
validate``) and start the worker processes as its children.  Distributed's own watch (a
thread in the worker that exits when a pipe from the parent closes) needs the GIL, which
a numba passage holds for its whole run: after ``kill -9`` of the driver a worker went on
computing its case (measured 4–5 s for two workers on production passages, longer for
longer cases).  :class:`DieWithDriver`, registered by
:func:`highfidelity.runs.generate.open_client` for local clusters only, asks the kernel to
SIGKILL the worker when its parent dies (Linux ``prctl(PR_SET_PDEATHSIG)``: no GIL
involved) and, where that is not available, polls ``os.getppid()`` from a thread.

``PR_SET_PDEATHSIG`` fires when the *thread* that started the child exits; distributed
starts each worker process from a thread that lives as long as the nanny's handle to that
process (``distributed.process.AsyncProcess``), so it fires only when the driver dies.

Kept apart from :mod:`highfidelity.runs.generate` because it imports ``distributed`` (a plugin
must subclass its ``WorkerPlugin``), which the ``frog`` program does not import at start.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import signal
import sys
import threading
import time

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["DieWithDriver", "ShutdownHeartbeatFilter", "kill_with_parent", "watch_parent"]

#: Exit status of a worker that saw its driver vanish.
EXIT_DRIVER_GONE = 70


def watch_parent(parent_pid: int, poll_s: float = 0.2) -> threading.Thread | None:
    """End this process (``os._exit(EXIT_DRIVER_GONE)``) once its parent ``parent_pid`` is gone.

    Linux re-parents the children of a killed process; a daemon thread polling
    ``os.getppid()`` sees that within ``poll_s``.  Does nothing when ``parent_pid`` is not
    this process's parent (a worker of an existing cluster, started by its own nanny).
    """
    if os.getppid() != int(parent_pid):
        return None

    def run():
        while os.getppid() == parent_pid:
            time.sleep(poll_s)
        os._exit(EXIT_DRIVER_GONE)

    t = threading.Thread(target=run, name="frog-die-with-driver", daemon=True)
    t.start()
    return t


_PR_SET_PDEATHSIG = 1


def kill_with_parent(parent_pid: int) -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux); True if set.
    Does nothing when ``parent_pid`` is not this process's parent."""
    if not sys.platform.startswith("linux") or os.getppid() != int(parent_pid):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):
        return False
    if os.getppid() != int(parent_pid):  # the parent died before the request took effect
        os._exit(EXIT_DRIVER_GONE)
    return True


class ShutdownHeartbeatFilter(logging.Filter):
    """Drops distributed's "Failed to communicate with scheduler during heartbeat." record
    (an ERROR with a traceback) on a local cluster's worker.

    A local cluster's scheduler lives in the driver: when a worker cannot reach it, the
    driver is closing its cluster (a heartbeat that fires between the scheduler closing its
    comms and the nanny ending the worker — seen on a loaded machine after a ``frog
    generate`` that had finished every case) or is dead (the worker then dies with it, see
    :class:`DieWithDriver`).  Either way what happened to the cases is in the command's
    answer; a traceback after it would tell a user their run failed when it did not.
    Installed only on workers whose parent is the driver; every other record passes."""

    MESSAGE = "Failed to communicate with scheduler during heartbeat"

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith(self.MESSAGE)


def quiet_shutdown_heartbeat(parent_pid: int) -> bool:
    """Install :class:`ShutdownHeartbeatFilter` on ``distributed.worker``; True if installed.
    Does nothing when ``parent_pid`` is not this process's parent."""
    if os.getppid() != int(parent_pid):
        return False
    lg = logging.getLogger("distributed.worker")
    if not any(isinstance(f, ShutdownHeartbeatFilter) for f in lg.filters):
        lg.addFilter(ShutdownHeartbeatFilter())
    return True


class DieWithDriver(WorkerPlugin):
    """Dask worker plugin: a local worker process dies with the driver that started it.

    Registered for local clusters only; the scheduler hands it to every worker, also to
    one a nanny restarts.  On a worker whose parent is not the driver (an existing
    cluster's) it does nothing.
    """

    name = "frog-die-with-driver"

    def __init__(self, driver_pid: int, poll_s: float = 0.2):
        self.driver_pid = int(driver_pid)
        self.poll_s = float(poll_s)

    def setup(self, worker=None):
        kill_with_parent(self.driver_pid)
        watch_parent(self.driver_pid, self.poll_s)  # also where prctl is not available
        quiet_shutdown_heartbeat(self.driver_pid)

    def teardown(self, worker=None):
        pass
