"""``frog generate``: run the solver over a design on Dask and write the dataset
(:func:`highfidelity.runs.generate.run_design` does the work; this module parses and prints).

Command layer: imports the library and :mod:`.program`.
"""
from __future__ import annotations

import argparse

from ..geometry.turnout import load_turnout
from ..runs.generate import load_settings, run_design
from .program import add_solver_run_args, command_line, json_format, print_json, quiet_dask, show_progress

__all__ = ["register"]


def _cmd_generate(args) -> int:
    quiet_dask(import_first=False)  # distributed is imported later, by run_design
    settings = load_settings(args.settings)
    turnout = load_turnout(args.turnout)
    progress = show_progress(args) and not args.no_progress
    command = command_line()
    summary = run_design(args.design, args.out, scheduler=args.scheduler, workers=args.workers,
                         settings=settings, turnout=turnout, progress=progress,
                         retry_failed=args.retry_failed, cycle_floor_mpa=args.cycle_floor_mpa,
                         command=command)
    if args.json:
        print_json({"format": json_format("generate"), **summary})
    else:
        print(f"generate: {summary['n_design']} cases of {summary['vehicle']} in {summary['design']}: "
              f"{summary['n_ok']} ok, {summary['n_failed']} failed, {summary['n_skipped']} were already done, "
              f"{summary['n_computed']} computed now"
              + (f" ({summary['cases_per_minute']:.1f} cases/min on {summary['cluster']})"
                 if summary["cases_per_minute"] else ""))
        for e in summary["errors"]:
            print(f"  case {e['case_id']}: no result: {e['reason']}")
        if summary["complete"]:
            print(f"  dataset: {summary['dataset']}")
        else:
            print(f"  {summary['n_missing']} case(s) without a result; rerun the same command to compute them")
    return 0 if summary["complete"] else 1


def register(subparsers) -> argparse.ArgumentParser:
    """Register ``frog generate`` on ``frog``'s subparsers; the handler returns an exit code."""
    p = subparsers.add_parser(
        "generate", help="run the solver over a design on Dask and write the dataset",
        description="Runs every case of the design that has no result in --out yet (rerun the "
                    "same command to resume after a crash), then writes the dataset there.")
    p.add_argument("--design", required=True, metavar="FILE", help="design file (frog design)")
    p.add_argument("--out", required=True, metavar="DIR", help="run and dataset directory")
    add_solver_run_args(p)
    p.add_argument("--retry-failed", action="store_true", help="run cases recorded as failed again")
    p.add_argument("--cycle-floor-mpa", type=float, default=0.0, metavar="MPA",
                   help="drop rainflow cycles with a smaller range, MPa (default 0: keep all)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (as --quiet)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_generate)
    return p
