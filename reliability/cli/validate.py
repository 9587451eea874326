"""``frog validate``: spot-check the surrogate against the full solver
(:func:`reliability.validate.validate` does the work; this module parses and prints).

Command layer: imports the library and :mod:`highfidelity.cli`.
"""
from __future__ import annotations

import argparse
import sys

from highfidelity.cli import (add_model_dir_arg, announce_compilation, integer, print_json,
                              quiet_dask, show_progress)

from ..validate import DEFAULT_OUT, DEFAULT_SPOT_CHECKS, Tolerances, _vehicles, validate

__all__ = ["register"]


def _pct(v: float) -> str:
    return f"{100 * v:.2f} %"


def _how_many(n_per_vehicle: int, vehicles) -> str:
    """``8 spot checks (4 per vehicle)``, or ``4 spot checks (freight)`` for one."""
    n = n_per_vehicle * len(vehicles)
    each = "" if n_per_vehicle == 1 and len(vehicles) == 1 else "s"
    if len(vehicles) == 1:
        return f"{n} spot check{each} ({vehicles[0]})"
    return f"{n} spot checks ({n_per_vehicle} per vehicle)"


def _cases(fraction: float, n: int) -> str:
    """``15 of 16 cases`` for a coverage (a fraction of n cases)."""
    k = int(round(fraction * n))
    return f"{k} of {n} case{'' if n == 1 else 's'}"


def _value(name: str, v: float) -> str:
    if "log10" in name:
        return f"{v:.3f} decades"
    if name == "critical_location_failures":
        return f"{int(v)} case{'' if int(v) == 1 else 's'}"
    return _pct(v)


def _cmd_validate(args) -> int:
    quiet_dask()
    tol = Tolerances(stress_rel_error_p95=args.stress_p95, stress_rel_error_max=args.stress_max,
                     life_log10_error_max=args.life_max, coverage_min=args.coverage_min)
    progress = show_progress(args)
    from highfidelity.params import check_number, output_directory
    from surrogate.shipped import checked_model_dir

    from highfidelity.cli import parse_model_args

    vehicles = _vehicles(args.vehicle)  # wrong names fail here, before anything is printed
    model_dir, models = parse_model_args(args.model_dir)
    for v in vehicles:
        checked_model_dir(v, models.get(v, model_dir))
    check_number("--spot-checks", args.spot_checks, 1, 10_000, integer=True)
    check_number("--seed", args.seed, 0, 2 ** 63 - 1, integer=True)
    if args.workers is not None and args.scheduler is None:
        check_number("workers", args.workers, 1, 4096, integer=True)
    output_directory(args.out, "--out", make=False)
    if not args.json and not getattr(args, "quiet", False):
        print(f"validate: {_how_many(args.spot_checks, vehicles)} on the full solver ...",
              file=sys.stderr, flush=True)
    announce_compilation(args, "validate")  # in every worker, unless the runs are reused
    res = validate(args.vehicle, model_dir=model_dir, models=models or None,
                   spot_checks=args.spot_checks, seed=args.seed,
                   scheduler=args.scheduler, workers=args.workers, out=args.out, tolerances=tol,
                   progress=progress)
    if args.json:
        print_json(res)
        return 0 if res["passed"] else 1
    for v, r in res["vehicles"].items():
        print(f"{v}: {r['spot_checks']} spot check{'' if r['spot_checks'] == 1 else 's'}, surrogate vs solver "
              f"({'PASSED' if r['passed'] else 'FAILED'})")
        for name, c in r["checks"].items():
            print(f"  {name:26s} {_value(name, r[name]):>14s}  (tolerance {c['rule']} "
                  f"{_value(name, c['tolerance'])})  {'ok' if c['passed'] else 'FAIL'}")
        # coverage: information, not a check, unless --coverage-min asks for one (above)
        n = r["spot_checks"]
        members = (f"members' min–max: {_cases(r['coverage'], n)} at the critical section, "
                   f"{_pct(r['coverage_all_sections'])} over all sections")
        if r.get("interval_coverage") is not None:
            print(f"  coverage (reported, not part of the verdict): the calibrated "
                  f"{100 * r['interval_level']:g} % interval holds the solver in "
                  f"{_cases(r['interval_coverage'], n)} at the critical section, "
                  f"{_pct(r['interval_coverage_all_sections'])} over all sections; {members}")
        else:
            print(f"  coverage (reported, not part of the verdict): calibrated interval "
                  f"unavailable (model trained without calibration); {members}")
        if r.get("student"):
            print(f"  student network (frog life's central value): stress error p95 "
                  f"{_pct(r['student']['stress_rel_error_p95'])}, max "
                  f"{_pct(r['student']['stress_rel_error_max'])}, life "
                  f"{r['student']['life_log10_error_max']:.3f} decades")
        for f in r["solver_failures"]:
            print(f"  case {f['case_id']} ({f['label']}): the solver gave no result: {f['reason']}")
        tol = 100 * res["tolerances"]["stress_rel_error_p95"]
        print(f"  per spot check: critical section of the solver and of the surrogate, the "
              f"surrogate's error at the solver's (% of the case's peak; a different section "
              f"off by more than {tol:g} % fails)")
        for c in r["cases"]:
            flag = ("  FAIL: another section, off there" if c["critical_location_failed"] else
                    "  (another section, within the tolerance)" if c["critical_section_moved"]
                    else "")
            print(f"    case {c['case_id']:3d} {c['label']:42s} {c['solver_critical_section_m']:5.2f} m"
                  f"  {c['surrogate_critical_section_m']:5.2f} m  "
                  f"{100 * c['error_at_solver_critical_rel']:+6.2f} %{flag}")
    n_per = res.get("spot_checks_per_vehicle") or args.spot_checks
    print(f"validation: {'PASSED' if res['passed'] else 'FAILED'} on "
          f"{_how_many(n_per, list(res['vehicles']))}; {res['validation_file']}")
    return 0 if res["passed"] else 1


def register(subparsers) -> argparse.ArgumentParser:
    """Register ``frog validate``; its handler returns 0 (passed) or 1 (failed)."""
    d = Tolerances()
    p = subparsers.add_parser(
        "validate", help="spot-check the surrogate against the full solver",
        description="Draws spot-check cases (the nominal case, tail cases with one input at "
                    "±3 sd, random cases), runs the full solver on them on Dask and compares the "
                    "surrogate: relative stress errors per section, the critical-section life "
                    "error and the ensemble's coverage, against the tolerances.  Exit code 1 "
                    "when the surrogate fails them.")
    p.add_argument("--vehicle", default="both", metavar="NAME|FILE|both",
                   help="both (default: passenger and freight, the shipped crh2 and c70) or one "
                        "vehicle: a preset (crh2, c70, c70-empty), an alias or a vehicle TOML file")
    add_model_dir_arg(p, per_vehicle=True,
                      help="surrogate models: VEHICLE=DIR for one vehicle (repeatable), or one "
                           "DIR with a model directory per vehicle (passenger/ and freight/ "
                           "serve crh2 and c70); default: the shipped models (package data "
                           "surrogate/models)")
    p.add_argument("--spot-checks", type=integer, default=DEFAULT_SPOT_CHECKS, metavar="N",
                   help=f"spot checks per vehicle (default {DEFAULT_SPOT_CHECKS})")
    p.add_argument("--seed", type=integer, default=0, help="seed of the spot-check cases (default 0)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="existing Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)")
    p.add_argument("--workers", type=integer, default=None, metavar="K",
                   help="local worker processes (default: one per core)")
    p.add_argument("--out", metavar="DIR", default=str(DEFAULT_OUT),
                   help=f"validation.json, the solver runs and figures (default {DEFAULT_OUT})")
    g = p.add_argument_group("tolerances")
    g.add_argument("--stress-p95", type=float, default=d.stress_rel_error_p95, metavar="FRAC",
                   help=f"95th percentile of the relative stress error (default {d.stress_rel_error_p95:g})")
    g.add_argument("--stress-max", type=float, default=d.stress_rel_error_max, metavar="FRAC",
                   help=f"maximum relative stress error (default {d.stress_rel_error_max:g})")
    g.add_argument("--life-max", type=float, default=d.life_log10_error_max, metavar="DECADES",
                   help=f"maximum life error, decades (default {d.life_log10_error_max:g})")
    g.add_argument("--coverage-min", type=float, default=d.coverage_min, metavar="FRAC",
                   help=f"minimum coverage of the ensemble members' min–max at the critical "
                        f"section, a check of the verdict when above 0 (default "
                        f"{d.coverage_min:g}: reported, not required)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_validate)
    return p
