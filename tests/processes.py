"""Killing a command's process group as ``kill -9`` / a crash does, and waiting until
nothing of it is left (the tests of interrupted runs)."""
from __future__ import annotations

import os
import signal
import time


def wait_group_gone(pgid: int, timeout_s: float = 30.0) -> None:
    """Wait until no process of group ``pgid`` is alive; fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        assert time.monotonic() < deadline, f"processes of group {pgid} outlived the kill"
        time.sleep(0.1)


def kill_group(proc, timeout_s: float = 30.0) -> None:
    """SIGKILL to the whole process group of ``proc`` (started with
    ``start_new_session=True``), then wait until nothing of it is left."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()
    wait_group_gone(proc.pid, timeout_s)
