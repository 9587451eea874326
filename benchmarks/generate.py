"""Benchmark of ``frog generate``: throughput on 1 and 2 local worker processes; prints JSON.

For K = 1 and 2 it starts the local cluster of K single-threaded processes that ``frog
generate --workers K`` starts (:func:`highfidelity.runs.generate.open_client`), warms every
worker with one task of the nominal case as ``run_design`` sends it (solver built under
the key the tasks use, numba kernels and the task's modules loaded: as after the first
case of a real run; ``solver_builds`` reports any build left inside the timed run),
then times :func:`highfidelity.runs.generate.run_design` over a small freight design with
shortened passages (``SolverSettings(lead_start_m=-1, trail_end_m=0, history_length_m=1)``,
≈ 1–2 s a case; the production passages cost more, the per-case overhead does not).

Reported: cases per minute for K = 1, 2 and their ratio (target ≥ 1.8 on 2 cores); the
solver time per case (``Passage.meta["wall_s"]``) and the per-case overhead beyond it —
worker-seconds per case, ``K · elapsed / n − mean solver time`` (task dispatch, result
transfer, durable part writes, consolidation); the CPU time of the driver process (client
and, for a LocalCluster, the scheduler) per case and the CPU time of driver and workers
beyond the solver runs' per case (``machinery_cpu_s_per_case``: the figure least changed by
other load on the machine); the cluster start and warm-up times; the
load average at start and the solver's CPU share (CPU / wall time of the runs): other
processes on the machine lower both and the 2-worker ratio with them.
Run: ``python benchmarks/generate.py [--n 16]``.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path

SETTINGS = dict(lead_start_m=-1.0, trail_end_m=0.0, history_length_m=1.0)


def _warm(vehicle_json: str, turnout_json: str, settings_json: str) -> float:
    """Runs on a worker: one task of the nominal case, as ``run_design`` sends it (the
    vehicle as its definition's JSON: the key of the worker's solver cache), so the
    solver is built and every module the task imports (the diagnostics' scipy.signal) is
    loaded, as after the first case of a real run."""
    from highfidelity.inputs import INPUT_NAMES
    from highfidelity.runs.generate import run_case
    from highfidelity.vehicle.case import Case
    from highfidelity.vehicle.model import Vehicle

    t0 = time.perf_counter()
    case = Case.nominal(Vehicle.from_dict(json.loads(vehicle_json)))
    run_case({"case_id": -1, **{n: getattr(case, n) for n in INPUT_NAMES}},
             vehicle_json, turnout_json, settings_json)
    return time.perf_counter() - t0


def _cpu(processes) -> float:
    """User + system CPU seconds of ``processes`` (psutil) so far."""
    return sum(sum(p.cpu_times()[:2]) for p in processes)


def bench(k: int, design: Path, out: Path, settings) -> dict:
    import psutil
    import pyarrow.parquet as pq

    from highfidelity.runs.generate import PARTS_DIR, open_client, run_design
    from highfidelity.runs.design import design_vehicle, load_design
    from highfidelity.geometry.turnout import Turnout

    vehicle_json = json.dumps(design_vehicle(load_design(design)[1]).to_dict(), sort_keys=True)
    turnout_json = json.dumps(Turnout.default().to_dict(), sort_keys=True)
    settings_json = json.dumps(dataclasses.asdict(settings), sort_keys=True)
    t0 = time.perf_counter()
    # the local cluster `frog generate --workers K` starts (its Dask settings included)
    with open_client(None, k) as (client, _k, _desc):
        t_start = time.perf_counter() - t0
        t1 = time.perf_counter()
        client.run(_warm, vehicle_json, turnout_json, settings_json)
        t_warm = time.perf_counter() - t1
        workers = psutil.Process().children(recursive=True)  # the worker processes
        w0 = _cpu(workers)
        t2, c2 = time.perf_counter(), time.process_time()
        summary = run_design(design, out, scheduler=client.scheduler.address, settings=settings,
                             progress=False, command="benchmarks/generate.py")
        elapsed = time.perf_counter() - t2
        # this process runs the client and (LocalCluster) the scheduler and nannies: its
        # CPU is taken from the workers when they have every core
        driver_cpu = time.process_time() - c2
        workers_cpu = _cpu(workers) - w0
    parts = [pq.read_table(p).to_pylist()[0] for p in (out / PARTS_DIR).glob("*.ok.parquet")]
    n = summary["n_ok"] + summary["n_failed"]
    solver_s = sum(p["wall_s"] for p in parts) / max(1, len(parts))
    task_s = sum(p["task_s"] for p in parts) / max(1, len(parts))
    cpu_share = sum(p["cpu_s"] for p in parts) / max(1e-12, sum(p["wall_s"] for p in parts))
    return {
        "workers": k, "cases": n, "failed": summary["n_failed"], "elapsed_s": round(elapsed, 3),
        "cases_per_minute": round(60.0 * n / elapsed, 2),
        "solver_s_per_case": round(solver_s, 4),
        # CPU time / wall time of the solver runs: < 1 when other processes shared the cores
        "solver_cpu_share": round(cpu_share, 3),
        "in_task_overhead_s_per_case": round(task_s - solver_s, 4),
        "overhead_s_per_case": round(k * elapsed / n - solver_s, 4),
        "driver_cpu_s_per_case": round(driver_cpu / n, 4),
        # CPU seconds of the driver and the workers beyond the solver runs' own (cpu_s of
        # the parts), per case: what the run machinery costs, little changed by other
        # processes on the machine (elapsed-time figures are)
        "machinery_cpu_s_per_case": round((driver_cpu + workers_cpu - sum(p["cpu_s"] for p in parts)) / n, 4),
        # solver builds inside the timed run (0: the warm-up built every worker's solver)
        "solver_builds": sum(p["build_s"] > 0 for p in parts),
        "cluster_start_s": round(t_start, 3), "warm_up_s": round(t_warm, 3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=16, help="cases in the design (default 16)")
    args = ap.parse_args()
    from highfidelity.runs.design import make_design, save_design
    from highfidelity.solver.runner import SolverSettings

    settings = SolverSettings(**SETTINGS)
    load = os.getloadavg()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        design = save_design(make_design("freight", args.n, seed=0, include_nominal=False),
                             Path(tmp) / "design.parquet")
        for k in (1, 2):
            results.append(bench(k, design, Path(tmp) / f"out{k}", settings))
    ratio = results[1]["cases_per_minute"] / results[0]["cases_per_minute"]
    print(json.dumps({
        "benchmark": "generate", "cpu_count": os.cpu_count(),
        "load_average_at_start": [round(x, 2) for x in load],
        "design": {"vehicle": "freight", "n": args.n, "settings": SETTINGS},
        "runs": results,
        "cases_per_minute_1_worker": results[0]["cases_per_minute"],
        "cases_per_minute_2_workers": results[1]["cases_per_minute"],
        "speedup_2_vs_1": round(ratio, 3), "speedup_target": 1.8,
        "overhead_s_per_case": results[1]["overhead_s_per_case"],
    }, indent=2))


if __name__ == "__main__":
    sys.exit(main())
