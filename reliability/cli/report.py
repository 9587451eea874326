"""``frog report``: the self-contained HTML report (:func:`reliability.report.build_report`
does the work; this module parses and prints).

Command layer: imports the library and :mod:`highfidelity.cli`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from highfidelity.cli import add_model_dir_arg, announce_compilation, command_line, integer, print_json, progress_bar

from ..report import (DEFAULT_OUT, DEFAULT_SAMPLES, DEFAULT_VALIDATION, REPORT_TARGET_YEARS,
                      build_report, summary_lines)

__all__ = ["register"]


def _cmd_report(args) -> int:
    command = command_line("frog report")
    from highfidelity.cli import parse_model_args
    from highfidelity.params import ParameterError

    from ..life import DEFAULT_TRAFFIC
    from ..sn import TrafficMix

    if args.compare is not None and args.study is None:
        raise ParameterError("--compare: needs --study (the study compared with DIR)")
    from ..life import check_samples

    check_samples(args.samples, "--samples")  # under the option's name
    if args.pf_samples is not None:  # before any work (build_report checks it again)
        from ..failure_probability import check_pf_samples

        check_pf_samples(args.pf_samples)
    model_dir, models = parse_model_args(args.model_dir)
    if args.study is not None:
        if args.model_dir is not None or args.traffic is not None:
            raise ParameterError(f"--{'model-dir' if args.model_dir is not None else 'traffic'}: give it "
                                 "without --study (the study names its models and traffic)")
        kw = _study_kwargs(args)
    else:
        traffic = args.traffic or DEFAULT_TRAFFIC
        kw = {"traffic": traffic, "model_dir": model_dir, "models": models or None,
              "simulate_root": args.passages, "validation": args.validation}
    n_vehicles = len(kw["vehicles"] if "vehicles" in kw else TrafficMix.parse(kw["traffic"]).vehicles)
    # one step per stage: each vehicle's passage and life query, the mix, the page
    bars: list = []
    stages: list[str] = []

    def progress(text: str) -> None:
        if not bars:  # the first stage: every option is checked, the work starts
            announce_compilation(args, "report")
            bars.append(progress_bar(args, total=2 * n_vehicles + 2, desc="report",
                                     unit="step"))
        bar = bars[0]
        if stages:  # the previous stage is done
            bar.update(1)
        stages.append(text)
        bar.set_description(f"report: {text}")

    try:
        rep = build_report(args.out, **kw, samples=args.samples, seed=args.seed, command=command,
                           progress=progress, target_years=args.target_years,
                           pf_samples=args.pf_samples)
    finally:
        if bars:
            bars[0].close()
    if args.json:
        print_json(rep)
        return 0
    for line in summary_lines(rep):
        print(line)
    val = rep.get("validation")
    print(f"  validation: {'none found (run frog validate)' if not val else ('passed' if val['passed'] else 'FAILED')}")
    print(f"  figures: {Path(args.out) / 'figures'}  data: {Path(args.out) / 'report.json'}, "
          + ", ".join(str(Path(args.out) / t) for t in rep["tables"].values()))
    print(f"report: {Path(rep['html']).resolve()}")
    return 0


def _study_kwargs(args) -> dict:
    """build_report's arguments for ``--study DIR`` (and ``--compare DIR_A``): the study's
    current models (refused otherwise), vehicles, turnout, solver settings, traffic, life
    settings and its validations where they are done."""
    from highfidelity.params import ParameterError

    from ..study.compare import compare_studies
    from ..study.context import Context
    from ..study.produce import study_validation
    from ..study.status import evaluate, study_config, study_models

    cfg, dirs = study_models(args.study)
    _, d, m = study_config(args.study)
    ctx, _rows = evaluate(cfg, d, m, upto=f"{cfg.vehicle_names[-1]}/validate")
    validation = args.validation
    if validation is None:
        validation = study_validation(Context(cfg, d), ctx.outputs)
    return {"models": dirs, "vehicles": cfg.vehicle_names, "turnout": cfg.turnout,
            "solver_settings": cfg.solver, "traffic": cfg.traffic_mix(),
            "life_settings": cfg.life.settings, "simulate_root": None, "validation": validation,
            "study": {"name": cfg.name, "description": cfg.description, "dir": str(d),
                      "study_file": str(cfg.path)},
            "comparison": None if args.compare is None else compare_studies(args.compare, args.study)}


def register(subparsers) -> argparse.ArgumentParser:
    """Register ``frog report``; its handler returns an exit code."""
    p = subparsers.add_parser(
        "report", help="self-contained HTML report: stress, life, sensitivity, validation",
        description="Writes report.html (figures embedded), report.json (every number in it) and "
                    "the figures as PNG.  Reuses out/simulate-VEHICLE/passage.npz when it holds the "
                    "nominal case and out/validate/validation.json when present.")
    p.add_argument("--out", metavar="DIR", default=str(DEFAULT_OUT), help=f"default {DEFAULT_OUT}")
    add_model_dir_arg(p, per_vehicle=True,
                      help="surrogate models: VEHICLE=DIR for one vehicle of the traffic "
                           "(repeatable), or one DIR with a model directory per vehicle "
                           "(passenger/ and freight/ serve crh2 and c70); default: the shipped "
                           "models (package data surrogate/models)")
    p.add_argument("--traffic", default=None,
                   help="vehicles per day of any number of vehicle types, e.g. "
                        "crh2=640,c70=750,c70-empty=750 (default passenger=640,freight=1500): "
                        "the report covers each vehicle and the mix")
    p.add_argument("--validation", metavar="FILE", default=None,
                   help=f"validation.json of frog validate (default {DEFAULT_VALIDATION} if present)")
    p.add_argument("--samples", type=integer, default=DEFAULT_SAMPLES,
                   help=f"Monte Carlo samples per life query (default {DEFAULT_SAMPLES:g})")
    p.add_argument("--seed", type=integer, default=0, help="seed (default 0)")
    p.add_argument("--target-years", type=float, default=REPORT_TARGET_YEARS,
                   help="target of the table P(life < target) by method "
                        f"(default {REPORT_TARGET_YEARS:g} years)")
    p.add_argument("--pf-samples", type=integer, default=None,
                   help="importance samples, or subset-simulation samples per level, of the "
                        "P(life < target) table by method (default 1e4; 100 to 1e8)")
    p.add_argument("--passages", metavar="DIR", default="out",
                   help="reuse DIR/simulate-VEHICLE/passage.npz when it is the nominal case "
                        "(default out; else the solver runs)")
    p.add_argument("--study", metavar="DIR", default=None,
                   help="report of a study (frog study run): its models, turnout, traffic, validations")
    p.add_argument("--compare", metavar="DIR_A", default=None,
                   help="with --study: add the comparison with study DIR_A (frog compare DIR_A DIR)")
    p.add_argument("--json", action="store_true", help="print report.json")
    p.set_defaults(handler=_cmd_report)
    return p
