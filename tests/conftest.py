"""Fixtures shared by test modules of several packages."""
import pytest


@pytest.fixture(scope="module")
def inprocess_scheduler():
    """The address of a Dask cluster of one worker thread in this process: cases run on
    the solvers (and contact tables) this test process has already built, so a test of
    the run machinery does not rebuild them in new worker processes."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address="127.0.0.1:0", silence_logs=50) as c:
        yield c.scheduler_address
