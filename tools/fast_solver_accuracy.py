"""The fast configuration against the reference on the accuracy cases of issue 21: prints
JSON (one row per case, the worst case per metric and vehicle, and the goal).

Cases: the five regression passages of tools/passage_regression.py and 32 random cases
per vehicle (tests/highfidelity/test_fast_solver.py's Latin hypercube over ±3 σ, seed
21), each run in both configurations on ``Turnout.default()``.  Metrics:
:mod:`highfidelity.solver.accuracy`.  Run: ``python tools/fast_solver_accuracy.py
[--vehicles passenger,freight] [--n 32] [--out FILE]``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--vehicles", default="passenger,freight")
    ap.add_argument("--n", type=int, default=32, help="random cases per vehicle (≤ 32)")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    ap.add_argument("--fast-settings", default="{}",
                    help="JSON: SolverSettings fields for the compared configuration instead of "
                         "the defaults (a candidate, e.g. '{\"track_integrator\": \"imex-qsr\"}')")
    args = ap.parse_args()
    candidate = json.loads(args.fast_settings)
    from highfidelity.geometry.turnout import Turnout
    from highfidelity.solver.accuracy import ACCURACY_GOAL, passage_deviation, within_goal
    from highfidelity.solver.runner import SimulationError, SolverSettings, simulate
    from highfidelity.vehicle.presets import canonical_name
    from tests.highfidelity.test_fast_solver import random_cases
    from tools.passage_regression import regression_runs

    # the vehicles as the cases name them (an alias such as passenger → crh2)
    vehicles = [canonical_name(v) or v for v in args.vehicles.split(",")]

    turnout = Turnout.default()
    rows = []
    cases = [(name, case, s) for name, (case, s) in regression_runs(reference=True).items()]
    for veh in vehicles:
        cases += [(f"{veh}_random_{i:02d}", c, None) for i, c in enumerate(random_cases(veh)[:args.n])]
    for name, case, ref_settings in cases:
        if case.vehicle not in vehicles:
            continue
        extra = {} if ref_settings is None else {"contact_model": ref_settings.contact_model}
        row = {"case": name, "vehicle": case.vehicle, "inputs": case.inputs()}
        try:
            t = time.thread_time()
            ref = simulate(case, turnout, SolverSettings.reference(**extra))
            row["reference_cpu_s"] = round(time.thread_time() - t, 3)
        except SimulationError as exc:
            row["reference_error"] = str(exc)
        try:
            t = time.thread_time()
            fast = simulate(case, turnout, SolverSettings(**{**candidate, **extra}))
            row["fast_cpu_s"] = round(time.thread_time() - t, 3)
        except SimulationError as exc:
            row["fast_error"] = str(exc)
        if "reference_error" not in row and "fast_error" not in row:
            dev = passage_deviation(fast, ref)
            row["deviation"] = {k: round(v, 6) for k, v in dev.items()}
            row["within_goal"] = all(within_goal(dev).values())
            row["reference"] = {k: ref.diagnostics()[k] for k in ("peak_wheel_load_factor",
                                                                  "max_wheel_flight_ms")}
            row["reference"]["max_peak_stress_mpa"] = round(float(ref.peak_stress_mpa[ref.critical_index]), 3)
        print(json.dumps(row), file=sys.stderr, flush=True)
        rows.append(row)
    worst = {}
    for veh in vehicles:
        ok = [r for r in rows if r["vehicle"] == veh and "deviation" in r]
        worst[veh] = {k: max((abs(r["deviation"][k]), r["case"]) for r in ok)
                      for k in ok[0]["deviation"]} if ok else {}
    out = {"goal": ACCURACY_GOAL, "fast_settings": candidate, "n_cases": len(rows),
           "all_within_goal": all(r.get("within_goal", False) for r in rows),
           "worst": worst, "rows": rows}
    text = json.dumps(out, indent=1)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
