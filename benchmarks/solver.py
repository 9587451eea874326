"""Benchmark of the high-fidelity solver: prints JSON.

For each vehicle at its nominal case: wall time per passage after compilation (best of
``--repeat``), steps, DOF, steps/s, the first call's time in a process with an empty
numba cache (compilation), and the first call's time in a second process that finds the
cache (start-up from cache).  Run: ``python benchmarks/solver.py [--repeat N]``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from highfidelity.vehicle.case import Case
from highfidelity.solver.runner import Solver
veh = sys.argv[1]
solver = Solver(veh)
t1 = time.perf_counter()
p = solver.run(Case.nominal(veh))
t2 = time.perf_counter()
print(json.dumps({"import_build_s": t1 - t0, "first_run_s": t2 - t1}))
"""


def child(vehicle: str, cache_dir: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", CHILD, vehicle], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from highfidelity.vehicle.case import Case
    from highfidelity.solver.runner import Solver

    result = {"benchmark": "solver", "cpu_count": os.cpu_count(), "vehicles": {}}
    with tempfile.TemporaryDirectory() as cache:
        for veh in ("passenger", "freight"):
            cold = child(veh, cache)  # empty cache: compiles (kernels shared by both vehicles)
            warm = child(veh, cache)  # second process: loads the cache
            solver = Solver(veh)
            case = Case.nominal(veh)
            solver.run(case)
            times = []
            for _ in range(args.repeat):
                t = time.perf_counter()
                p = solver.run(case)
                times.append(time.perf_counter() - t)
            best = min(times)
            result["vehicles"][veh] = {
                "speed_kmh": case.speed_kmh,
                "wall_s_per_passage": round(best, 3),
                "time_loop_s": p.meta["loop_s"],
                "steps": p.meta["steps"],
                "dt_s": p.meta["dt_s"],
                "dofs": p.meta["dofs"],
                "steps_per_s": round(p.meta["steps"] / p.meta["loop_s"]),
                "solver_build_s": round(solver.build_s, 3),
                "first_call_cold_cache_s": round(cold["first_run_s"], 3),
                "first_call_second_process_s": round(warm["first_run_s"], 3),
                "second_process_import_and_build_s": round(warm["import_build_s"], 3),
                "max_peak_stress_mpa": round(float(p.peak_stress_mpa[p.critical_index]), 2),
            }
    json.dump(result, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
