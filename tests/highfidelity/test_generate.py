"""Running designs on Dask: end to end on a local cluster of 2 processes, resume after the
whole run is killed (SIGKILL), a worker killed mid-case, recorded failures, and refusals.

The reference for "nothing lost, nothing twice" is the design itself: the dataset must hold
every design case exactly once, with the design's inputs, and a case's stresses must equal
those of the same case run directly on an in-process Solver (the solver is deterministic).
Runs are short (``tests.passages.SHORT``) and clusters are small and always closed; the
default tier's resume and failure tests run their in-process part on a cluster of one
worker thread in this process (the solvers already built here), the slow tier's on
worker processes."""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from highfidelity.vehicle.case import Case
from highfidelity.runs.dataset import load_dataset
from highfidelity.runs.design import make_design, save_design
from highfidelity.runs.generate import PARTS_DIR, load_settings, run_design
from highfidelity.inputs import INPUT_NAMES
from highfidelity.params import ParameterError
from highfidelity.solver.runner import Solver, SolverSettings

from ..passages import SHORT, settings_toml
from ..processes import kill_group

#: Runs long enough to be killed inside (≥ 1 s: until the trailing axle reaches the tip).
TO_THE_TIP = SolverSettings(lead_start_m=-1.0, trail_end_m=0.0, history_length_m=1.0)

# `frog generate` as the user runs it
CLI = """
import sys
from reliability.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _design(tmp_path, n, seed, vehicle="freight"):
    return save_design(make_design(vehicle, n, seed=seed), tmp_path / "design.parquet")


def _part_ids(out):
    return sorted(int(p.name[5:13]) for p in (Path(out) / PARTS_DIR).glob("case-*"))


def _check_complete(out, design_path):
    from highfidelity.runs.design import load_design

    df, _ = load_design(design_path)
    ds = load_dataset(out)
    ids = sorted(list(ds.case_ids) + [f["case_id"] for f in ds.failures])
    assert ids == list(df["case_id"])  # every case exactly once
    assert _part_ids(out) == list(df["case_id"])  # one part per case
    by_id = df.set_index("case_id")
    for k, cid in enumerate(ds.case_ids):
        np.testing.assert_array_equal(ds.inputs[k], by_id.loc[cid, list(INPUT_NAMES)].to_numpy(float))
    return ds


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0",
                      silence_logs=50) as c:
        yield c


@pytest.mark.slow  # minutes on two cores: the slow tier (make test-slow) keeps it
def test_local_cluster_of_two_end_to_end(tmp_path):
    design = _design(tmp_path, 4, seed=5)
    out = tmp_path / "out"
    s = run_design(design, out, workers=2, settings=SHORT, progress=False, command="test")
    assert s["complete"] and s["workers"] == 2 and s["n_computed"] == 5 and s["errors"] == []
    ds = _check_complete(out, design)
    assert s["n_ok"] == len(ds) >= 1
    m = ds.manifest
    assert m["design"]["seed"] == 5 and m["design"]["method"] == "sobol" and m["command"] == "test"
    assert m["solver_settings"]["history_length_m"] == SHORT.history_length_m and m["vehicle"]["name"] == "c70"
    assert m["vehicle_sha256"] == Solver("freight", settings=SHORT).vehicle_sha256
    assert m["timing"]["wall_s"]["n"] == len(ds) and "youngs_modulus_pa" in m["turnout"]
    assert ds.peak_stress_mpa.shape == (len(ds), len(m["sections_m"]))
    # build once: at most one solver build per worker process
    import pyarrow.parquet as pq

    parts = [pq.read_table(p).to_pylist()[0] for p in (out / PARTS_DIR).glob("*.ok.parquet")]
    builders = {p["worker"] for p in parts if p["build_s"] > 0}
    assert len(builders) <= 2 and sum(p["build_s"] > 0 for p in parts) == len(builders)
    # oracle: the nominal case 0 run directly in this process gives the same stresses
    if 0 in ds.case_ids:
        solver = Solver("freight", settings=SHORT)
        direct = solver.run(Case.nominal("freight"))
        k = int(np.flatnonzero(ds.case_ids == 0)[0])
        np.testing.assert_allclose(ds.peak_stress_mpa[k], direct.peak_stress_mpa[:solver.n_hist], rtol=1e-12)
        np.testing.assert_allclose(ds.cycles[k][0][0], direct.cycles_of(0)[0], rtol=1e-12)
    # a rerun of a complete run computes nothing and leaves the dataset alone
    before = (out / "manifest.json").read_bytes()
    again = run_design(design, out, workers=2, settings=SHORT, progress=False)
    assert again["complete"] and again["n_computed"] == 0 and again["workers"] == 0
    assert (out / "manifest.json").read_bytes() == before


def test_failed_cases_recorded_not_data(tmp_path, inprocess_scheduler):
    """dt = 1e-4 s is far above the explicit stability limit: every run is unstable."""
    import dataclasses

    design = save_design(make_design("freight", 2, seed=1, include_nominal=False), tmp_path / "d.parquet")
    bad = dataclasses.replace(SHORT, dt_s=1e-4)
    out = tmp_path / "out"
    s = run_design(design, out, scheduler=inprocess_scheduler, settings=bad, progress=False)
    assert s["complete"] and s["n_ok"] == 0 and s["n_failed"] == 2
    ds = _check_complete(out, design)
    assert len(ds) == 0 and all("SimulationError" in f["reason"] and "unstable" in f["reason"]
                                for f in ds.failures)
    assert run_design(design, out, scheduler=inprocess_scheduler, settings=bad,
                      progress=False)["n_computed"] == 0
    again = run_design(design, out, scheduler=inprocess_scheduler, settings=bad,
                       progress=False, retry_failed=True)
    assert again["n_computed"] == 2 and again["n_failed"] == 2 and again["complete"]


@pytest.mark.slow  # minutes on two cores: the slow tier (make test-slow) keeps it
def test_worker_killed_mid_case_is_retried(tmp_path, cluster):
    from distributed import Client

    with Client(cluster) as c:
        c.wait_for_workers(2, timeout=60)
    design = _design(tmp_path, 4, seed=8)
    out = tmp_path / "out"
    killed = {}

    def killer():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            for ws in list(cluster.scheduler.workers.values()):
                running = [ts.key for ts in list(ws.executing)]
                if running and ws.pid:
                    time.sleep(0.3)  # well inside the case (a run takes ≥ 1 s)
                    if [ts.key for ts in list(ws.executing)] == running:
                        os.kill(ws.pid, signal.SIGKILL)
                        killed.update(pid=ws.pid, key=running[0])
                        return
            time.sleep(0.05)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    s = run_design(design, out, scheduler=cluster.scheduler_address, settings=TO_THE_TIP, progress=False)
    t.join(5)
    assert killed, "no worker was seen executing a case"
    assert s["complete"] and s["errors"] == [] and s["n_ok"] + s["n_failed"] == 5
    _check_complete(out, design)
    cid = int(killed["key"].split("-")[2])
    import pyarrow.parquet as pq

    part = out / PARTS_DIR / f"case-{cid:08d}.ok.parquet"
    assert part.exists()
    assert not pq.read_table(part).to_pylist()[0]["worker"].endswith(f":{killed['pid']}")
    with pytest.raises(ProcessLookupError):
        os.kill(killed["pid"], 0)


def test_resume_after_the_run_is_killed(tmp_path, inprocess_scheduler):
    """``frog generate --workers 2`` killed (SIGKILL to its process group: the client and
    its worker processes, like kill -9 / a crash) after two finished cases; the rerun (in
    this process, on its in-process cluster: the same ``run_design``) computes only the
    rest, keeps the finished parts and recomputes a torn one.

    17 cases: a shortened passage takes ≈ 50 ms of solver, so with 5 the two workers could
    finish the last three between the poll that saw two parts and the kill (seen once)."""
    design = _design(tmp_path, 16, seed=13)
    n_cases = 17
    (tmp_path / "short.toml").write_text(settings_toml())
    out = tmp_path / "out"
    argv = [sys.executable, "-c", CLI, "generate", "--design", str(design), "--out", str(out),
            "--workers", "2", "--settings", str(tmp_path / "short.toml"), "--no-progress"]
    log = open(tmp_path / "log.txt", "w")
    proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 300  # generous: a loaded 2-core machine compiles slowly
        while len(_part_ids(out)) < 2:
            assert proc.poll() is None, (tmp_path / "log.txt").read_text()[-2000:]
            assert time.monotonic() < deadline, "no parts written in time"
            time.sleep(0.05)
    finally:
        kill_group(proc, timeout_s=20)
        log.close()
    done = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / PARTS_DIR).glob("case-*")}
    assert 2 <= len(done) < n_cases and not (out / "manifest.json").exists()
    # a torn/damaged part (not something the atomic writes produce) is recomputed, not loaded
    victim = sorted(done)[0]
    (out / PARTS_DIR / victim).write_bytes(b"PAR1")
    (out / PARTS_DIR / ".case-00000003.ok.parquet.999.tmp").write_bytes(b"half")
    s = run_design(design, out, scheduler=inprocess_scheduler,
                   settings=load_settings(tmp_path / "short.toml"), progress=False)
    assert (s["complete"] and s["n_skipped"] == len(done) - 1
            and s["n_computed"] == n_cases - len(done) + 1)
    _check_complete(out, design)
    for name, stat in done.items():  # finished parts were kept, not recomputed
        if name != victim:
            p = out / PARTS_DIR / name
            assert (p.stat().st_ino, p.stat().st_mtime_ns) == stat
    assert not list((out / PARTS_DIR).glob(".*"))


@pytest.mark.slow  # minutes on two cores: the slow tier (make test-slow) keeps it
def test_a_vehicle_files_design_runs_on_the_workers(tmp_path, cluster):
    """A design for a vehicle that is no preset (a file: the empty C70 renamed, a heavier
    body) runs on the cluster's workers without the file (the design carries the
    definition); case 0 equals the same vehicle run directly (reference: the deterministic
    solver).  A resumed run with another definition of the same name is refused."""
    from highfidelity.vehicle.presets import preset_file, resolve_vehicle, vehicle_digest

    body = preset_file("c70-empty").read_text().replace('name = "c70-empty"', 'name = "my-wagon"')
    f1 = tmp_path / "w1.toml"
    f1.write_text(body.replace("car_body_mass_kg = 16400.0", "car_body_mass_kg = 20000.0"))
    v1 = resolve_vehicle(f1)
    design = save_design(make_design(f1, 2, seed=3), tmp_path / "d1.parquet")
    f1.unlink()  # the workers never read it
    out = tmp_path / "out"
    s = run_design(design, out, scheduler=cluster.scheduler_address, settings=SHORT, progress=False)
    assert s["complete"] and s["vehicle"] == "my-wagon" and s["vehicle_sha256"] == vehicle_digest(v1)
    ds = _check_complete(out, design)
    assert ds.vehicle == "my-wagon" and ds.vehicle_sha256 == vehicle_digest(v1)
    k = int(np.flatnonzero(ds.case_ids == 0)[0])
    direct = Solver(v1, settings=SHORT)
    ref = direct.run(Case.nominal(v1))
    np.testing.assert_allclose(ds.peak_stress_mpa[k], ref.peak_stress_mpa[:direct.n_hist], rtol=1e-12)
    # the same cases for another definition of "my-wagon" (same inputs' means)
    v2 = v1.replace(bogie_yaw_inertia_kg_m2=1100.0)
    other = save_design(make_design(v2, 2, seed=3), tmp_path / "d2.parquet")
    with pytest.raises(ParameterError, match="different vehicle_sha256"):
        run_design(other, out, scheduler=cluster.scheduler_address, settings=SHORT, progress=False)


def test_refusals(tmp_path):
    design = _design(tmp_path, 2, seed=2)
    out = tmp_path / "out"
    out.mkdir()
    (out / PARTS_DIR).mkdir()
    (out / PARTS_DIR / "case-00000001.ok.parquet").write_bytes(b"x")
    with pytest.raises(ParameterError, match="holds parts but no run.json"):
        run_design(design, out, workers=1, settings=SHORT, progress=False)
    out2 = tmp_path / "out2"
    (out2 / PARTS_DIR).mkdir(parents=True)
    info = {"format": "frog-fatigue/generate-run/1", "design_digest": "0" * 64}
    (out2 / "run.json").write_text(json.dumps(info))
    with pytest.raises(ParameterError, match="different design_digest"):
        run_design(design, out2, workers=1, settings=SHORT, progress=False)
    with pytest.raises(ParameterError, match="--workers only without --scheduler"):
        run_design(design, tmp_path / "out3", scheduler="tcp://127.0.0.1:1", workers=2, progress=False)
    with pytest.raises(ParameterError, match="design .*file not found"):
        run_design(tmp_path / "none.parquet", tmp_path / "out4", progress=False)


def test_settings_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(settings_toml())
    assert load_settings(p) == SHORT
    p.write_text("lead_start_m = -1.0\nhistory_lenght_m = 1.0\n")
    with pytest.raises(ParameterError, match="unknown key 'history_lenght_m'.*history_length_m"):
        load_settings(p)
    p.write_text("lead_start_m = 1.0\n")
    with pytest.raises(ParameterError, match="lead_start_m"):
        load_settings(p)
    p.write_text("lead_start_m = \n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_settings(p)


def test_solver_digest_is_computed_once_per_unchanged_sources(monkeypatch):
    """run_design asks for the solver's digest on every call (≈ 0.5 s: 25 modules parsed);
    highfidelity.solver_source_digest keeps it while the sources' bytes are unchanged.  The
    reference is the syntax-tree digest itself, called fresh."""
    import highfidelity

    truth = highfidelity._syntax_digest()
    calls = []
    monkeypatch.setattr(highfidelity, "_syntax_digest", lambda: calls.append(1) or truth)
    monkeypatch.setattr(highfidelity, "_SOURCE_DIGESTS", {})
    assert highfidelity.solver_source_digest() == truth
    assert highfidelity.solver_source_digest() == truth and len(calls) == 1
    # a source whose bytes changed (an edit) is digested again
    monkeypatch.setattr(highfidelity, "solver_sources_bytes_digest", lambda: "e" * 64)
    assert highfidelity.solver_source_digest() == truth and len(calls) == 2


def test_local_cluster_runs_with_its_dask_settings():
    """open_client's local workers run with LOCAL_CLUSTER_CONFIG (the idle cluster's
    profiler, tick and monitors cost a fifth of a core: docs/performance.md), also a
    worker the nanny restarts (as after a worker killed mid-case); this process's own
    Dask configuration is left as it was."""
    import distributed  # noqa: F401 - registers its configuration's defaults

    from highfidelity.runs.generate import LOCAL_CLUSTER_CONFIG, open_client

    other = "distributed.worker.memory.target"  # a default the settings leave alone
    keys = [*sorted(LOCAL_CLUSTER_CONFIG), other]

    def worker_config(keys=keys):
        import dask

        return {k: dask.config.get(k) for k in keys}

    before = worker_config()
    want = {**LOCAL_CLUSTER_CONFIG, other: before[other]}
    assert before != want  # the test can fail

    with open_client(None, 1) as (client, k, _desc):
        assert k == 1
        assert worker_config() == before
        assert list(client.run(worker_config).values()) == [want]
        client.restart()  # the nanny starts a new worker process
        assert list(client.run(worker_config).values()) == [want]
        # the scheduler (in this process) read its tick interval when it was built
        assert client.run_on_scheduler(lambda dask_scheduler: dask_scheduler._tick_interval) == 0.5


def test_cases_are_submitted_longest_passage_first(tmp_path, inprocess_scheduler, monkeypatch):
    """A passage's cost is its number of steps, ∝ 1 / speed_kmh: run_design submits the
    slowest cases first (so a run does not end on one long case while the other workers
    idle).  The tasks here only record the order they ran in (one worker thread runs them
    in submission order) and raise, so no solver runs and nothing is written."""
    from highfidelity.runs import generate as g
    from highfidelity.runs.design import load_design

    design = save_design(make_design("freight", 8, seed=4), tmp_path / "d.parquet")
    log = tmp_path / "order.txt"

    def record(case, *args, **kwargs):
        with open(log, "a") as f:
            f.write(f"{case['case_id']}\n")
        raise RuntimeError("recorded")

    monkeypatch.setattr(g, "run_case", record)
    s = run_design(design, tmp_path / "out", scheduler=inprocess_scheduler, settings=SHORT, progress=False)
    assert not s["complete"] and len(s["errors"]) == 9 and not _part_ids(tmp_path / "out")
    seen = list(dict.fromkeys(int(x) for x in log.read_text().split()))  # first run of each task
    df, _ = load_design(design)
    want = list(df.sort_values(["speed_kmh", "case_id"])["case_id"])
    assert seen == want and want != sorted(want)
