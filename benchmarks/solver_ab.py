"""Two checkouts' solvers in one process, passage for passage: the loop-time ratio of a
change to the time loop; prints JSON.

``--tree DIR`` (a checkout of another commit, e.g. ``git worktree add /tmp/base ada6598``)
is imported under another name — its ``highfidelity`` package copied into a temporary
directory as ``hf_ab_base``, every ``highfidelity`` in its sources rewritten to that name
— next to this tree's ``highfidelity``.  Per vehicle both build their default solver,
run the nominal passage once (compilation), then ``--repeat`` pairs, the order alternating
within the pairs.  Per tree: the CPU time of ``Solver.run`` (this thread's; the old trees
have no loop timer) per passage, median and minimum; per pair the ratio this / other and
its median: the figure to quote.  ``same_peak``: both critical-section peaks equal to the
bit (a bit-identical change must show it).

Why in one process: on this shared 2-core host the same binary's passage takes 30–60 %
longer from one minute to the next, and alternating processes (``solver.py
--baseline-tree``) see ±15–40 % per pair; passages interleaved within a process see the
same host state and resolve a change of 5 % (docs/performance.md, the seventh lead
session).  The copy compiles afresh in every run (its numba cache lives in the temporary
directory): ≈ 1 min per vehicle before the timing.

Run: ``python benchmarks/solver_ab.py --tree DIR [--repeat N] [--vehicles passenger,freight]``.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ALIAS = "hf_ab_base"


def import_tree(tree: str, workdir: str):
    """The ``highfidelity`` package of checkout ``tree`` imported as :data:`ALIAS` (a
    renamed copy in ``workdir``); one-line SystemExit where ``tree`` holds none."""
    src = os.path.join(os.path.abspath(tree), "highfidelity")
    if not os.path.isfile(os.path.join(src, "__init__.py")):
        raise SystemExit(f"--tree: {tree} holds no highfidelity package "
                         f"(a checkout of this project is expected)")
    dst = os.path.join(workdir, ALIAS)
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
    word = re.compile(r"\bhighfidelity\b")
    for root, _, files in os.walk(dst):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(root, name)
                with open(path, encoding="utf-8") as f:
                    text = f.read()
                with open(path, "w", encoding="utf-8") as f:
                    f.write(word.sub(ALIAS, text))
    sys.path.insert(0, workdir)
    return importlib.import_module(ALIAS)


def _run_cpu(solver, case) -> tuple[float, float]:
    c = time.thread_time()
    p = solver.run(case)
    return time.thread_time() - c, float(p.peak_stress_mpa[p.critical_index])


def compare(other, vehicle: str, repeat: int) -> dict:
    import highfidelity
    from highfidelity.solver.runner import Solver
    from highfidelity.vehicle.case import Case

    o_runner = importlib.import_module(other.__name__ + ".solver.runner")
    o_case = importlib.import_module(other.__name__ + ".vehicle.case")
    mine = (Solver(vehicle), Case.nominal(vehicle))
    theirs = (o_runner.Solver(vehicle), o_case.Case.nominal(vehicle))
    _, peak_mine = _run_cpu(*mine)  # compiles
    _, peak_theirs = _run_cpu(*theirs)
    t_mine, t_theirs, ratios = [], [], []
    for k in range(repeat):
        pair = {}
        for name, (s, c) in (("mine", mine), ("theirs", theirs))[:: 1 if k % 2 == 0 else -1]:
            pair[name] = _run_cpu(s, c)[0]
        t_mine.append(pair["mine"])
        t_theirs.append(pair["theirs"])
        ratios.append(pair["mine"] / pair["theirs"])
    return {
        "this_tree": {"version": highfidelity.__version__,
                      "run_cpu_s_median": round(statistics.median(t_mine), 4),
                      "run_cpu_s_min": round(min(t_mine), 4)},
        "other_tree": {"version": other.__version__,
                       "run_cpu_s_median": round(statistics.median(t_theirs), 4),
                       "run_cpu_s_min": round(min(t_theirs), 4)},
        "ratio_this_over_other_median": round(statistics.median(ratios), 4),
        "ratios": [round(r, 4) for r in ratios],
        "same_peak": peak_mine == peak_theirs,
        "critical_peak_mpa": round(peak_mine, 4),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tree", required=True, help="a checkout of another commit")
    ap.add_argument("--repeat", type=int, default=8, help="pairs of passages per vehicle")
    ap.add_argument("--vehicles", default="passenger,freight")
    args = ap.parse_args()
    if args.repeat < 1:
        raise SystemExit(f"--repeat: {args.repeat} is not ≥ 1")
    head = subprocess.run(["git", "-C", os.path.abspath(args.tree), "rev-parse", "HEAD"],
                          capture_output=True, text=True)
    with tempfile.TemporaryDirectory(prefix="solver_ab_") as work:
        other = import_tree(args.tree, work)
        out = {"benchmark": "solver_ab", "other_tree": os.path.abspath(args.tree),
               "other_commit": head.stdout.strip() if head.returncode == 0 else None,
               "load_before": os.getloadavg()[0], "vehicles": {}}
        for veh in args.vehicles.split(","):
            out["vehicles"][veh] = compare(other, veh, args.repeat)
        out["load_after"] = os.getloadavg()[0]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
