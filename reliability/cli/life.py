"""``frog life``: the probabilistic fatigue life of the point rail
(:func:`reliability.life.life_query` does the work; this module parses and prints).

Command layer: imports the library and :mod:`highfidelity.cli`.
"""
from __future__ import annotations

import argparse

from highfidelity.cli import (add_model_dir_arg, announce_compilation, integer, print_json,
                              progress_bar)

__all__ = ["register", "LIFE_PROGRESS_SAMPLES"]


#: ``frog life`` draws a progress bar from this many samples per vehicle on.
LIFE_PROGRESS_SAMPLES = 1_000_000


def _fmt_life(v) -> str:
    """Three significant digits, also in scientific notation (``1.00e+08``, not
    ``1e+08``, which reads as a round figure)."""
    if v is None:
        return "inf"
    return f"{v:.2e}" if v != 0 and not 1e-3 <= abs(v) < 1e5 else f"{v:.3g}"


def _fmt_p(v) -> str:
    return f"{v:.3g}"


def _cmd_life(args) -> int:
    # Long: frog life's text output, line by line.
    from ..life import life_query
    from ..sn import LifeSettings

    table_path = None
    if args.csv is not None:
        from highfidelity.tables import check_table_path

        table_path = check_table_path("--csv", args.csv)
    settings = LifeSettings() if args.life_settings is None else LifeSettings.from_toml(args.life_settings)
    from highfidelity.params import ParameterError

    from highfidelity.cli import parse_model_args

    vehicle, traffic = args.vehicle, args.traffic
    model_dir, models = parse_model_args(args.model_dir)
    if args.study is not None:
        # the study's models (refused unless current), traffic and life settings; samples,
        # seed and method stay the command's
        from ..study.status import study_models

        if args.model_dir is not None:
            raise ParameterError("--model-dir: give either --model-dir or --study (the study names its models)")
        cfg, models = study_models(args.study)
        if traffic is None:
            traffic = cfg.traffic_mix()
        if args.life_settings is None:
            settings = cfg.life.settings

    from ..failure_probability import check_pf_method

    if args.cycles is not None:
        settings = settings.replace(cycle_definition=args.cycles)
    from ..life import check_samples

    check_samples(args.samples, "--samples")  # under the option's name
    for opt, val in (("--pf-method", args.pf_method), ("--pf-samples", args.pf_samples)):
        if val is not None and args.target_years is None:
            raise ParameterError(f"{opt}: needs --target-years (the probability is P(life < target))")
    pf_method = check_pf_method(args.pf_method or "auto")
    bars: list = []

    def progress(n: int) -> None:
        # the query's first call (0 samples, after every check): say that this run compiles
        # the kernels (an empty cache), then draw a bar where the wait is long enough to
        # need one (≥ 1e6 samples: seconds)
        if not bars:
            announce_compilation(args, "life")
            big = isinstance(args.samples, int) and args.samples >= LIFE_PROGRESS_SAMPLES
            bars.append(progress_bar(args, total=args.samples, desc="life", unit="samples",
                                     scale=True) if big else None)
        if bars[0] is not None and n:
            bars[0].update(n)

    try:
        result, lres = life_query(vehicle, model_dir=model_dir, models=models,
                                  samples=args.samples,
                                  levels=args.survival, traffic=traffic,
                                  target_years=args.target_years, seed=args.seed,
                                  settings=settings, method=args.method,
                                  pf_method=pf_method, pf_samples=args.pf_samples,
                                  interval_sections="critical" if table_path is None else "all",
                                  progress=progress)
    finally:
        if bars and bars[0] is not None:
            bars[0].close()
    if table_path is not None:
        from highfidelity.tables import write_table

        from ..tables import life_table

        write_table(life_table(lres, vehicle=vehicle,
                               members=lres.meta.get("member_results", ())), table_path)
    if args.json:
        print_json(result)
        return 0
    print(f"fatigue life of the point rail ({vehicle}; {result['samples']:,} samples, "
          f"{result['method']}, seed {result['seed']}, {result['wall_s']:.1f} s)")
    traffic = ", ".join(f"{k} {v['vehicles_per_day']:g}/day" for k, v in result["traffic"].items())
    print(f"  traffic: {traffic}; cycles: {settings.cycle_definition}")
    for lv, d in result["levels"].items():
        q = d["life_passages_quantiles"]
        y = d.get("life_years_quantiles", {})
        print(f"  survival {lv} %: critical section x = {d['critical_section_m']:.2f} m")
        print("     life [passages]  " + "  ".join(f"{k}: {_fmt_life(v)}" for k, v in q.items()))
        print("     life [years]     " + "  ".join(f"{k}: {_fmt_life(v)}" for k, v in y.items()))
        piv = result.get("predictive_interval", {})
        if d.get("predictive_interval_life_years"):
            lo, hi = d["predictive_interval_life_years"]["p50"]
            print(f"     calibrated {100 * piv['level']:g} % surrogate interval of the median: "
                  f"{_fmt_life(lo)} .. {_fmt_life(hi)} years")
        elif piv.get("note"):
            print(f"     calibrated surrogate interval: {piv['note']}")
        if "surrogate_interval_life_years" in d:
            lo, hi = d["surrogate_interval_life_years"]["p50"]
            print(f"     ensemble members' min–max of the median: {_fmt_life(lo)} .. {_fmt_life(hi)} years")
        if "p_fail_rail" in d:
            how = d.get("p_fail_method", "mc")
            n_ev = d.get("p_fail_surrogate_evaluations", result["samples"])
            what = f"{_PF_NAMES.get(how, how)}, {n_ev:,} surrogate evaluations"
            conf = f"{100 * result['confidence']:g} %"
            if d["p_fail_rail"] is not None:
                lo, hi = d["p_fail_rail_ci"]
                print(f"     P(life < {args.target_years:g} years) = {_fmt_p(d['p_fail_rail'])} "
                      f"[{_fmt_p(lo)}, {_fmt_p(hi)}] ({what})")
            elif d.get("p_fail_rail_upper_bound") is not None:
                print(f"     P(life < {args.target_years:g} years) < "
                      f"{_fmt_p(d['p_fail_rail_upper_bound'])} ({conf} upper bound: no failing "
                      f"sample; {what})")
            else:
                print(f"     P(life < {args.target_years:g} years): no failing sample, and "
                      f"{_PF_NAMES.get(how, how)} gives no bound ({what})")
            if d.get("p_fail_note"):
                print(f"       switched: {d['p_fail_note']}")
            for w in d.get("p_fail_warnings", ()):
                print(f"       warning: {w}")
    n_out = sum(result["out_of_training_range_samples"].values())
    if n_out:
        n_all = int(result["samples"]) * len(result["out_of_training_range_samples"])
        print(f"  note: {n_out} of {n_all:,} samples ({100.0 * n_out / n_all:.2g} %) lay outside "
              "the box the surrogate was trained on (the input law's far tails; the network "
              "extrapolates there)")
    n_pf = sum(result.get("p_fail_out_of_training_range_points", {}).values())
    if n_pf:
        print(f"  note: {n_pf} of the rare-event points lay outside the surrogate's training "
              "range (the tail the probability comes from: check it with frog validate)")
    if table_path is not None:
        print(f"  table: {table_path}")
    return 0


_PF_NAMES = {"mc": "Monte Carlo", "is": "importance sampling", "subset": "subset simulation"}


def _survival(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a survival level in % (99, 99.9, 99.99), got {text!r}")


def register(sub) -> None:
    p = sub.add_parser("life", help="probabilistic fatigue life of the point rail (surrogate)")
    p.add_argument("--vehicle", default="mix", metavar="NAME|FILE|mix",
                   help="mix (default: the whole traffic) or one vehicle of the traffic "
                        "(crh2, passenger, c70, freight, c70-empty, a vehicle file)")
    add_model_dir_arg(p, per_vehicle=True,
                      help="surrogate models: VEHICLE=DIR for one vehicle of the traffic "
                           "(repeatable), or one DIR with a model directory per vehicle (its "
                           "name; passenger/ and freight/ serve crh2 and c70); default: the "
                           "shipped models of crh2 and c70 (package data surrogate/models)")
    p.add_argument("--study", metavar="DIR", default=None,
                   help="answer from a study's surrogates (frog study run), with its traffic and "
                        "life settings unless given here")
    p.add_argument("--samples", type=integer, default=200_000,
                   help="samples per vehicle (default 2e5: answers in seconds; 1e7 for tails; "
                        "scientific notation is accepted)")
    p.add_argument("--survival", type=_survival, nargs="+", default=None,
                   help="survival levels, %% (default 99 99.9 99.99)")
    p.add_argument("--traffic", default=None,
                   help="vehicles per day of any number of vehicle types (presets, aliases or "
                        "vehicle TOML files), e.g. crh2=640,c70=750,c70-empty=750; default "
                        "passenger=640,freight=1500")
    p.add_argument("--target-years", type=float, default=None,
                   help="report P(life < target) with its 95 %% interval (an upper bound where "
                        "no sample fails)")
    p.add_argument("--pf-method", default=None, metavar="{auto,mc,is,subset}",
                   help="how P(life < target) is estimated: auto (default: Monte Carlo, "
                        "switching to subset simulation where it sees < 100 failures), mc, "
                        "is (importance sampling around every design point) or subset")
    p.add_argument("--pf-samples", type=integer, default=None,
                   help="importance samples, or subset-simulation samples per level "
                        "(default 1e4)")
    p.add_argument("--cycles", choices=("peak", "rainflow"), default=None,
                   help="load cycles: the section's peak per axle (default) or rainflow")
    p.add_argument("--life-settings", metavar="FILE", default=None,
                   help="life model settings (TOML, [life] table)")
    p.add_argument("--method", choices=("mc", "lhs", "sobol"), default="mc",
                   help="how the samples are drawn: mc (default: Monte Carlo), lhs (Latin "
                        "hypercube) or sobol (scrambled Sobol' points)")
    p.add_argument("--seed", type=integer, default=0,
                   help="seed of the samples (default 0): the same seed gives the same answer")
    p.add_argument("--csv", metavar="FILE", default=None,
                   help="also write the life table (one row per survival level and section) "
                        "as CSV, or Parquet when FILE ends in .parquet")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_life)
