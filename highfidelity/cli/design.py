"""``frog design``: a space-filling design of cases over the random inputs
(:mod:`highfidelity.runs.design` makes and writes it; this module parses and prints).

Command layer: imports the library and :mod:`.program`.
"""
from __future__ import annotations

import argparse

from ..inputs import MAX_TRUNCATION_SIGMA, TRUNCATION_SIGMA
from ..params import ParameterError, output_file
from ..runs.design import design_coverage, make_design, save_design
from .program import add_vehicle_arg, integer, json_format, parse_sets, print_json

__all__ = ["register", "cli_input_law"]


def cli_input_law(vehicle, args):
    """The input law of ``--cov NAME=COV`` and ``--input-truncation-sigma`` (``frog design``,
    ``frog adapt``), its refusals under those options' names (the law itself names them
    ``inputs.NAME.cov`` and ``inputs.truncation_sigma``, as a study file's keys)."""
    from ..inputs import InputLaw

    covs = parse_sets(args.cov, option="--cov")
    try:
        return InputLaw.for_vehicle(vehicle, covs=covs, truncation_sigma=args.input_truncation_sigma)
    except ParameterError as exc:
        text = str(exc)
        if text.startswith("inputs.truncation_sigma"):
            text = "--input-truncation-sigma" + text[len("inputs.truncation_sigma"):]
        elif text.startswith("inputs."):
            name, _, rest = text[len("inputs."):].partition(":")
            text = f"--cov {name.removesuffix('.cov')}:{rest}"
        raise ParameterError(text) from None


def _cmd_design(args) -> int:
    from .program import cli_vehicle

    vehicle = cli_vehicle(args.vehicle)
    output_file(args.out, "--out", suffix=".parquet", parents=True)  # before the design is made
    law = cli_input_law(vehicle, args)
    df = make_design(vehicle, args.n, method=args.method, seed=args.seed, sigma=args.sigma,
                     spread=args.spread, include_nominal=not args.no_nominal, law=law)
    path = save_design(df, args.out)
    meta = df.attrs["design"]
    cov = design_coverage(df, law)
    if args.json:
        print_json({"format": json_format("design"), "out": str(path),
                    "design": {k: v for k, v in meta.items() if k != "coverage"},
                    "coverage": cov})
        return 0
    print(f"design: {cov['n_cases']} {vehicle.name} cases ({args.method}, seed {args.seed}, "
          f"{'nominal case 0 + ' if meta['include_nominal'] else ''}{args.n} points, "
          f"truncated at ±{meta['sigma']:g} sd, spread {meta['spread']:g}) → {path}")
    print(f"  cases with any input beyond ±2 sd: {cov['any_beyond_2sigma']}, beyond ±3 sd: "
          f"{cov['any_beyond_3sigma']}; largest 7-D distance {cov['max_radius_sigma']:.2f} sd")
    print(f"  {'input':40s} {'min sd':>7s} {'max sd':>7s} {'>2sd':>5s} {'>3sd':>5s}")
    for name, c in cov["inputs"].items():
        print(f"  {name:40s} {c['min_sigma']:7.2f} {c['max_sigma']:7.2f} "
              f"{c['beyond_2sigma']:5d} {c['beyond_3sigma']:5d}")
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    """Register ``frog design`` on ``frog``'s subparsers; the handler returns an exit code."""
    p = subparsers.add_parser(
        "design", help="a space-filling design of cases over the 7 random inputs (Parquet)",
        description="Scrambled Sobol' or Latin-hypercube points mapped through the truncated "
                    "normal quantiles of each input (mean = nominal, sd = CoV x mean).")
    add_vehicle_arg(p, default=None, required=True)
    p.add_argument("--cov", action="append", metavar="NAME=COV",
                   help="coefficient of variation of one input (default: 0.1 for speed_kmh, "
                        "0.2 for the others, the source study's)")
    p.add_argument("--input-truncation-sigma", type=float, default=TRUNCATION_SIGMA, metavar="T",
                   help=f"truncation of the inputs' law, in sd (default {TRUNCATION_SIGMA:g}; at "
                        f"most {MAX_TRUNCATION_SIGMA:g})")
    p.add_argument("--n", type=integer, default=512,
                   help="number of space-filling points (default 512; a power of two for sobol)")
    p.add_argument("--method", default="sobol", help="sobol (default) or lhs")
    p.add_argument("--seed", type=integer, required=True, help="seed of the point set (reproducible)")
    p.add_argument("--sigma", type=float, default=None,
                   help="truncation of the design in standard deviations (default: the inputs' "
                        f"own, {TRUNCATION_SIGMA:g} unless --input-truncation-sigma)")
    p.add_argument("--spread", type=float, default=1.0,
                   help="sd of the design normal / sd of the input (default 1: distributed like "
                        "the inputs; e.g. 1.5 puts more points beyond 2 and 3 sd)")
    p.add_argument("--no-nominal", action="store_true",
                   help="do not prepend the nominal case as case 0")
    p.add_argument("--out", required=True, metavar="FILE", help="design file to write (Parquet)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_design)
    return p
