"""Fixtures shared by test modules of several packages."""
import os
import shutil
import tempfile

import pytest

_CACHE_DIR = None


def pytest_configure(config):
    """The suite's own contact-table cache (highfidelity/solver/table_cache.py): a fresh
    directory per session, inherited by every subprocess the tests start, so the suite
    never reads or writes the user's ~/.cache and builds the tables of a vehicle and
    turnout once per session instead of once per fresh process.  A directory the caller
    set (``FROG_CACHE_DIR``, ``off`` included) is kept."""
    global _CACHE_DIR
    if "FROG_CACHE_DIR" not in os.environ:
        _CACHE_DIR = tempfile.mkdtemp(prefix="frog-test-cache-")
        os.environ["FROG_CACHE_DIR"] = _CACHE_DIR


def pytest_unconfigure(config):
    if _CACHE_DIR is not None:
        shutil.rmtree(_CACHE_DIR, ignore_errors=True)


@pytest.fixture(scope="module")
def inprocess_scheduler():
    """The address of a Dask cluster of one worker thread in this process: cases run on
    the solvers (and contact tables) this test process has already built, so a test of
    the run machinery does not rebuild them in new worker processes."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address="127.0.0.1:0", silence_logs=50) as c:
        yield c.scheduler_address
