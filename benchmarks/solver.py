"""Benchmark of the high-fidelity solver: the reference and the fast configuration side by
side in one run; prints JSON.

For each vehicle at its nominal case, on ``Turnout.default()``: both configurations
(``SolverSettings.reference()``, solver 0.3.0's numerics, and ``SolverSettings()``, the
fast default) are built once, run once to compile, then run ``--repeat`` times
alternately.  Per configuration: the median CPU time of the time loop (this thread's CPU
time, robust to a shared machine's time slicing) and of the whole passage (wall), steps,
Δt, steps/s and the time per phase (:mod:`solver_phases`); the ratio fast/reference of
every repeat and its median (the figure that counts on a noisy machine), and the solver
build (contact tables: the first build, a second solver sharing them, and their store to
and load from the disk cache a fresh process uses).  Unless ``--no-compile``, also the first call with an empty numba
cache (compilation) and in a second process that finds the cache (start-up), for the
default configuration.  The load average is printed with the figures.

``--baseline-tree DIR`` (a checkout of another commit, e.g. ``git worktree add
/tmp/filed fc67e95``: the solver as issue 21 measured it, "1.7 / 2.0 s") times that tree's
default passage in the same alternation, in a child process that imports that tree's
package (its own numba cache next to its sources; contact tables built in the child, not
timed): CPU time of the whole ``Solver.run`` on both sides (the old trees have no loop
timer), the ratio fast/baseline of every repeat and its median.

``--candidate JSON`` (SolverSettings fields) times a third configuration in the same
alternation — a candidate for the fast default, e.g. issue 21's quasi-static rotations
``'{"track_integrator": "imex-qsr", "max_dt_s": 5e-5, "tangential_every": 2}'`` — with its
ratio to the reference and its deviation (no phase breakdown for it).

Run: ``python benchmarks/solver.py [--repeat N] [--no-compile] [--no-phases]
[--candidate JSON] [--baseline-tree DIR]``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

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


#: the baseline tree's server: builds its default solver for one vehicle, runs the nominal
#: passage once (compiles), then one timed passage per line read from stdin
BASELINE = r"""
import json, sys, time
from highfidelity.vehicle.case import Case
from highfidelity.solver.runner import Solver
import highfidelity
veh = sys.argv[1]
solver = Solver(veh)
case = Case.nominal(veh)
solver.run(case)
print(json.dumps({"version": highfidelity.__version__}), flush=True)
for line in sys.stdin:
    c = time.thread_time()
    p = solver.run(case)
    cpu = time.thread_time() - c
    print(json.dumps({"run_cpu_s": cpu, "steps": p.meta["steps"], "dofs": p.meta["dofs"],
                      "max_peak_stress_mpa": float(p.peak_stress_mpa[p.critical_index])}),
          flush=True)
"""


class Baseline:
    """A passage of another checkout's solver on request (:data:`BASELINE`), timed in its
    own process so that its package and numba cache stay apart from this tree's."""

    def __init__(self, tree: str, vehicle: str):
        import pathlib

        root = pathlib.Path(tree).resolve()
        if not (root / "highfidelity" / "__init__.py").is_file():
            raise SystemExit(f"--baseline-tree: {tree} holds no highfidelity package "
                             f"(a checkout of this project is expected)")
        env = dict(os.environ, PYTHONPATH=str(root))
        self.proc = subprocess.Popen([sys.executable, "-c", BASELINE, vehicle], cwd=root,
                                     env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True)
        self.tree = str(root)
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                              capture_output=True, text=True)
        self.commit = head.stdout.strip() if head.returncode == 0 else None
        self.version = self._reply()["version"]

    def _reply(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"--baseline-tree: the child in {self.tree} ended "
                             f"(exit {self.proc.wait()}); see its error above")
        return json.loads(line)

    def run(self) -> dict:
        self.proc.stdin.write("run\n")
        self.proc.stdin.flush()
        return self._reply()

    def close(self) -> None:
        self.proc.stdin.close()  # the child's loop ends
        self.proc.wait()
        self.proc.stdout.close()


def child(vehicle: str, cache_dir: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", CHILD, vehicle], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _timed(solver, case) -> dict:
    t, c = time.perf_counter(), time.thread_time()
    p = solver.run(case)
    return {"wall_s": time.perf_counter() - t, "run_cpu_s": time.thread_time() - c,
            "loop_cpu_s": p.meta["loop_cpu_s"], "loop_s": p.meta["loop_s"], "passage": p}


def _table_cache(solver) -> dict:
    """The solver's contact tables written to and read back from a disk cache directory
    (highfidelity/solver/table_cache.py): what a fresh process pays instead of the build."""
    from pathlib import Path

    from highfidelity.solver import table_cache

    key = table_cache.entry_key(table_cache.TrackInputs.of(solver.track),
                                table_cache.WheelInputs.of(solver.base_vehicle),
                                solver.settings.contact_model)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        path = table_cache.store(Path(d), key, solver.contact)
        t1 = time.perf_counter()
        table_cache.load(Path(d), key)
        t2 = time.perf_counter()
        return {"store_s": round(t1 - t0, 4), "load_s": round(t2 - t1, 4),
                "entry_mb": round(path.stat().st_size / 1e6, 2)}


def _config(solver, runs: list[dict], phases: dict | None) -> dict:
    p = runs[-1]["passage"]
    loop = statistics.median(r["loop_cpu_s"] for r in runs)
    out = {
        "wall_s_per_passage_median": round(statistics.median(r["wall_s"] for r in runs), 3),
        "loop_cpu_s_median": round(loop, 3),
        "loop_cpu_s_all": [round(r["loop_cpu_s"], 3) for r in runs],
        "steps": p.meta["steps"],
        "dt_s": p.meta["dt_s"],
        "stability_limit_s": float(f"{solver.stability_dt_s:.4g}"),
        "steps_per_cpu_s": round(p.meta["steps"] / loop),
        "dofs": p.meta["dofs"],
        "solver_build_s": round(solver.build_s, 3),
        "max_peak_stress_mpa": round(float(p.peak_stress_mpa[p.critical_index]), 3),
        "critical_section_m": p.critical_section_m,
    }
    if phases is not None:
        out["phases"] = phases
    return out


def main() -> None:
    # Long: one configuration pair per vehicle, alternating repeats, then the compile children.
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-compile", action="store_true",
                    help="skip the empty-cache and second-process children")
    ap.add_argument("--no-phases", action="store_true", help="skip the phase breakdown")
    ap.add_argument("--vehicles", default="passenger,freight")
    ap.add_argument("--candidate", default=None,
                    help="JSON: SolverSettings fields of a third configuration to time")
    ap.add_argument("--baseline-tree", default=None, metavar="DIR",
                    help="a checkout of another commit whose default passage to time alongside")
    args = ap.parse_args()
    candidate = json.loads(args.candidate) if args.candidate else None
    # an empty contact-table cache of this run's own: the first solver build builds the
    # tables (measured), a second solver and the child processes load them
    tables_dir = tempfile.TemporaryDirectory(prefix="frog-bench-tables-")
    os.environ["FROG_CACHE_DIR"] = tables_dir.name
    from highfidelity.geometry.turnout import Turnout
    from highfidelity.solver.accuracy import passage_deviation
    from highfidelity.solver.runner import Solver, SolverSettings
    from highfidelity.vehicle.case import Case

    turnout = Turnout.default()
    result = {"benchmark": "solver", "cpu_count": os.cpu_count(),
              "load_average_start": os.getloadavg(), "vehicles": {}}
    for veh in args.vehicles.split(","):
        case = Case.nominal(veh)
        t0 = time.perf_counter()
        solvers = {"reference": Solver(veh, turnout, SolverSettings.reference())}
        t1 = time.perf_counter()
        solvers["fast"] = Solver(veh, turnout, SolverSettings())  # shares the tables
        t2 = time.perf_counter()
        if candidate is not None:
            solvers["candidate"] = Solver(veh, turnout, SolverSettings(**candidate))
        tables = _table_cache(solvers["fast"])
        tables.update(first_build_s=round(t1 - t0, 3), second_build_s=round(t2 - t1, 3))
        for s in solvers.values():
            s.run(case)  # compiles or loads the kernels
        baseline = Baseline(args.baseline_tree, veh) if args.baseline_tree else None
        runs = {k: [] for k in solvers}
        base_runs = []
        for _ in range(args.repeat):
            for k, s in solvers.items():
                runs[k].append(_timed(s, case))
            if baseline is not None:
                base_runs.append(baseline.run())
        ratios = [f["loop_cpu_s"] / r["loop_cpu_s"] for f, r in zip(runs["fast"], runs["reference"])]
        wall_ratios = [f["wall_s"] / r["wall_s"] for f, r in zip(runs["fast"], runs["reference"])]
        phases = {}
        if not args.no_phases:
            from solver_phases import phase_breakdown

            phases = {k: phase_breakdown(s, case) for k, s in solvers.items() if k != "candidate"}
        dev = passage_deviation(runs["fast"][-1]["passage"], runs["reference"][-1]["passage"])
        result["vehicles"][veh] = {
            "speed_kmh": case.speed_kmh,
            "reference": _config(solvers["reference"], runs["reference"], phases.get("reference")),
            "fast": _config(solvers["fast"], runs["fast"], phases.get("fast")),
            "ratio_loop_cpu_fast_over_reference": [round(r, 3) for r in ratios],
            "ratio_loop_cpu_median": round(statistics.median(ratios), 3),
            "ratio_wall_median": round(statistics.median(wall_ratios), 3),
            "deviation_fast_vs_reference": {k: round(v, 5) for k, v in dev.items()},
            "contact_tables": tables,
        }
        if baseline is not None:
            baseline.close()
            br = [f["run_cpu_s"] / b["run_cpu_s"] for f, b in zip(runs["fast"], base_runs)]
            result["vehicles"][veh]["baseline"] = {
                "tree": baseline.tree, "commit": baseline.commit, "version": baseline.version,
                "run_cpu_s_median": round(statistics.median(b["run_cpu_s"] for b in base_runs), 3),
                "run_cpu_s_all": [round(b["run_cpu_s"], 3) for b in base_runs],
                "fast_run_cpu_s_all": [round(f["run_cpu_s"], 3) for f in runs["fast"]],
                "steps": base_runs[-1]["steps"], "dofs": base_runs[-1]["dofs"],
                "max_peak_stress_mpa": round(base_runs[-1]["max_peak_stress_mpa"], 3),
                "ratio_run_cpu_fast_over_baseline": [round(r, 3) for r in br],
                "ratio_run_cpu_median": round(statistics.median(br), 3),
            }
        if candidate is not None:
            cr = [c["loop_cpu_s"] / r["loop_cpu_s"] for c, r in zip(runs["candidate"], runs["reference"])]
            cdev = passage_deviation(runs["candidate"][-1]["passage"], runs["reference"][-1]["passage"])
            result["vehicles"][veh]["candidate"] = {
                "settings": candidate, **_config(solvers["candidate"], runs["candidate"], None),
                "ratio_loop_cpu_candidate_over_reference": [round(r, 3) for r in cr],
                "ratio_loop_cpu_median": round(statistics.median(cr), 3),
                "deviation_candidate_vs_reference": {k: round(v, 5) for k, v in cdev.items()},
            }
    if not args.no_compile:
        with tempfile.TemporaryDirectory() as cache:
            for veh in args.vehicles.split(","):
                cold = child(veh, cache)  # empty cache: compiles (kernels shared by both vehicles)
                warm = child(veh, cache)  # second process: loads the cache
                result["vehicles"][veh]["default_first_call"] = {
                    "cold_cache_s": round(cold["first_run_s"], 3),
                    "second_process_s": round(warm["first_run_s"], 3),
                    "second_process_import_and_build_s": round(warm["import_build_s"], 3),
                }
    tables_dir.cleanup()
    result["load_average_end"] = os.getloadavg()
    json.dump(result, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
