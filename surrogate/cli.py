"""Command line of the surrogate: ``train-surrogate`` (also ``frog train-surrogate``),
``frog predict`` and ``frog adapt`` (an adaptive design, :mod:`.adaptive`).

Command layer: parse, validate, call the library (:mod:`.pipeline`, :mod:`.prediction`,
:mod:`.model_io`), print; only a program imports it (``frog``: :mod:`reliability.cli`).  Heavy modules (torch, optuna,
scikit-learn) are imported inside the handlers so ``frog --help`` stays fast.  Every user
error is one line ``<prog>: error: <what>`` with exit code 2.
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from highfidelity.cli import Parser, add_solver_run_args, command_line, integer, print_json
from highfidelity.params import ParameterError

from .prediction import predict_summary, stress_table
from .shipped import models_root

__all__ = ["main", "register", "build_parser", "MODELS_ROOT"]

#: Shipped default models, one directory per vehicle: package data of ``surrogate``
#: (:mod:`surrogate.shipped`), so they are found from any working directory.
MODELS_ROOT = models_root()


# ------------------------------------------------------------- train-surrogate --
def _add_train_args(p: argparse.ArgumentParser) -> None:
    from .targets import (AMPLITUDES, DEFAULT_GOODMAN_FACTOR, DEFAULT_OMISSION_LEVEL_MPA,
                          DEFAULT_SN_B_MPA)

    defaults = _defaults()
    p.add_argument("--data", metavar="DIR", required=True, help="training dataset directory")
    p.add_argument("--test", metavar="DIR", default=None,
                   help="held-out test dataset (default: hold out 20 %% of --data)")
    p.add_argument("--out", metavar="DIR", required=True,
                   help="write the model (weights.safetensors, model.json), report.json and plots here")
    p.add_argument("--trials", type=integer, default=defaults["trials"],
                   help=f"optuna trials (0 = untuned defaults; default {defaults['trials']})")
    p.add_argument("--ensemble", type=integer, default=defaults["ensemble"],
                   help=f"ensemble members K (default {defaults['ensemble']})")
    p.add_argument("--seed", type=integer, default=0, help="seed of every split, sampler and member (default 0)")
    p.add_argument("--storage", metavar="URL", default=None,
                   help="optuna storage, e.g. sqlite:///study.db or postgresql://... (default in memory)")
    p.add_argument("--max-epochs", type=integer, default=None,
                   help="epoch limit per member (default: the training configuration's)")
    p.add_argument("--no-baselines", action="store_true", help="skip the scikit-learn baselines")
    p.add_argument("--no-learning-curve", action="store_true", help="skip the learning curve")
    p.add_argument("--calibration-fraction", type=float, default=defaults["calibration_fraction"],
                   metavar="FRAC",
                   help="share of the training runs held out from every member to calibrate the "
                        "predictive interval (split-conformal; 0 = none; default "
                        f"{defaults['calibration_fraction']:g})")
    p.add_argument("--interval-level", type=float, default=defaults["interval_level"],
                   metavar="P", help="nominal coverage of the calibrated interval (default "
                                     f"{defaults['interval_level']:g})")
    p.add_argument("--distill-samples", type=integer, default=defaults["distill_samples"],
                   metavar="N", help="inputs the student network is distilled from the ensemble "
                                     "on (the life engine's fast central value; 0 = no student; "
                                     f"default {defaults['distill_samples']})")
    g = p.add_argument_group("life parameters of the equivalent-stress target "
                             "(must equal the life settings it is used with)")
    g.add_argument("--amplitude", choices=AMPLITUDES, default="peak",
                   help="cycle stress: peak (mean + range/2) or range (default peak)")
    g.add_argument("--omission-level-mpa", type=float, default=DEFAULT_OMISSION_LEVEL_MPA,
                   help=f"cycles below it are dropped (default {DEFAULT_OMISSION_LEVEL_MPA:g})")
    g.add_argument("--sn-b-mpa", type=float, default=DEFAULT_SN_B_MPA,
                   help=f"S–N slope b (default {DEFAULT_SN_B_MPA:g})")
    g.add_argument("--goodman-factor", type=float, default=DEFAULT_GOODMAN_FACTOR,
                   help=f"k = σ_b/(σ_b − σ_t − σ_c) (default {DEFAULT_GOODMAN_FACTOR:.6f})")
    p.add_argument("--json", action="store_true", help="machine-readable output")


def _defaults() -> dict:
    # plain numbers, not imported from .pipeline: building the parser must stay cheap
    # (frog --help); tests/surrogate/test_cli.py checks they equal the library's
    return {"trials": 12, "ensemble": 5, "calibration_fraction": 0.15, "interval_level": 0.9,
            "distill_samples": 16384}


def _cmd_train(args) -> int:
    # Long: the command's sequence: cheap checks before the heavy imports, train, save, plots, print.
    from highfidelity.params import check_number

    # the counts are checked before the heavy imports and the (possibly large) dataset
    check_number("--trials", args.trials, 0, 10_000, integer=True)
    check_number("--ensemble", args.ensemble, 1, 64, integer=True)
    check_number("--seed", args.seed, 0, 2 ** 63 - 1, integer=True)
    check_number("--calibration-fraction", args.calibration_fraction, 0.0, 0.5)
    check_number("--interval-level", args.interval_level, 0.5, 0.999)
    check_number("--distill-samples", args.distill_samples, 0, 10_000_000, integer=True)

    import optuna

    from highfidelity.runs.dataset import load_dataset

    from .model_io import save_training
    from .pipeline import train_surrogate
    from .targets import TargetSettings

    if not logging.getLogger().isEnabledFor(logging.INFO):
        optuna.logging.set_verbosity(optuna.logging.WARNING)
    targets = TargetSettings(sn_b_mpa=args.sn_b_mpa, goodman_factor=args.goodman_factor,
                             amplitude=args.amplitude, omission_level_mpa=args.omission_level_mpa)
    from .train import TrainConfig

    config = TrainConfig() if args.max_epochs is None else TrainConfig(max_epochs=args.max_epochs)
    from .shipped import DATASETS_HINT

    for flag, path in (("--data", args.data), ("--test", args.test)):
        if path is not None and not Path(path).is_dir():
            raise ParameterError(f"{flag} {path}: no such dataset directory ({DATASETS_HINT})")
    train = load_dataset(args.data)
    test = load_dataset(args.test) if args.test else None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {out}: exists and is not a directory")
    from highfidelity.cli import progress_bar

    from .pipeline import TRAIN_STAGES

    stages = [st for st in TRAIN_STAGES if not (st == "baselines" and args.no_baselines)
              and not (st == "learning curve" and args.no_learning_curve)]
    bar = progress_bar(args, total=len(stages), desc="train-surrogate", unit="stage")
    seen: list[str] = []

    def progress(stage: str) -> None:
        if seen:
            bar.update(1)
        seen.append(stage)
        bar.set_description(f"train-surrogate: {stage}")

    try:
        result = train_surrogate(train, test, trials=args.trials, ensemble=args.ensemble,
                                 seed=args.seed, storage=args.storage, targets=targets,
                                 config=config,
                                 baselines=not args.no_baselines,
                                 learning_curve=not args.no_learning_curve,
                                 calibration_fraction=args.calibration_fraction,
                                 interval_level=args.interval_level,
                                 distill_samples=args.distill_samples or None,
                                 progress=progress)
    finally:
        bar.close()
    report = save_training(result, out)
    if args.json:
        print_json(report)
        return 0
    print(f"{report['vehicle']} surrogate: {report['n_train']} training runs, "
          f"{report['ensemble']} members, {report['trials']} trials, {report['train_s']:.1f} s")
    print(f"  test ({report['n_test']} runs): R² mean {report['r2_mean']:.4f}, min "
          f"{report['r2_min']:.4f}, RMSE {report['rmse_mpa']:.2f} MPa")
    print(f"  critical section x = {report['critical_section_m']:.2f} m: relative error p95 "
          f"{100 * report['critical_rel_error_p95']:.2f} %, max "
          f"{100 * report['critical_rel_error_max']:.2f} %")
    iv = report.get("interval")
    if iv:
        print(f"  calibrated {100 * iv['level']:g} % interval ({iv['n_calibration']} calibration "
              f"runs): coverage on the test runs {100 * iv['coverage']:.1f} % of all outputs, "
              f"{100 * iv['coverage_critical']:.1f} % at the critical section (members' "
              f"min–max: {100 * iv['members_min_max_coverage']:.1f} %, "
              f"{100 * iv['members_min_max_coverage_critical']:.1f} %)")
    else:
        print("  calibrated interval: none (--calibration-fraction 0)")
    st = report.get("student")
    if st:
        print(f"  student (distilled, 1/{report['ensemble']} of the FLOPs): R² mean "
              f"{st['r2_mean']:.4f}, RMSE {st['rmse_mpa']:.2f} MPa, critical p95 "
              f"{100 * st['critical_rel_error_p95']:.2f} %, max "
              f"{100 * st['critical_rel_error_max']:.2f} %; vs the ensemble RMSE "
              f"{st['rmse_vs_ensemble_mpa']:.3f} MPa")
    for name, b in report.get("baselines", {}).items():
        print(f"  baseline {name}: R² mean {b['r2_mean']:.4f}, RMSE {b['rmse_mpa']:.2f} MPa, "
              f"critical p95 {100 * b['critical_rel_error_p95']:.2f} %")
    print(f"  model:  {out}")
    for path in report["figures"].values():
        print(f"  figure: {path}")
    return 0


# --------------------------------------------------------------------- predict --
def _add_predict_args(p: argparse.ArgumentParser) -> None:
    from highfidelity.cli import add_vehicle_args

    add_vehicle_args(p)  # the same --vehicle / --set as `frog simulate`
    from highfidelity.cli import add_model_dir_arg

    add_model_dir_arg(p, help=f"surrogate model directory (DIR, or VEHICLE=DIR as life and "
                              f"validate take it), or one holding a model directory per "
                              f"vehicle (default: the shipped model of crh2 / c70 in "
                              f"{MODELS_ROOT}); it must have been trained for this vehicle")
    p.add_argument("--extrapolate", action="store_true",
                   help="answer also for inputs outside the box the surrogate was trained on "
                        "(default: refused; the network extrapolates there)")
    p.add_argument("--csv", metavar="FILE", default=None,
                   help="also write the stress table (one row per section) as CSV, or Parquet "
                        "when FILE ends in .parquet")
    p.add_argument("--json", action="store_true", help="machine-readable output")


def _predict_model_dir(value, given: str, vehicle):
    """``--model-dir DIR`` or ``VEHICLE=DIR`` (the form ``life`` and ``validate`` take, and
    the one the "ships no model" message suggests): the directory, the name before ``=``
    being the vehicle asked about (its name, or the preset or alias it was given as)."""
    if value is None:
        return None
    from highfidelity.cli import parse_model_args
    from highfidelity.vehicle.presets import canonical_name

    root, per = parse_model_args([value])
    if not per:
        return root
    (name, path), = per.items()
    same = {vehicle.name.lower(), given.strip().lower()}
    if name.strip().lower() not in same and (canonical_name(name) is None
                                            or canonical_name(name) != canonical_name(given)):
        raise ParameterError(f"--model-dir {value}: predict answers for {vehicle.name}; give "
                             f"DIR or {vehicle.name}=DIR")
    return path


def _cmd_predict(args) -> int:
    from highfidelity.vehicle.case import Case
    from highfidelity.cli import parse_sets

    from .model_io import load_model

    from highfidelity.cli import cli_vehicle

    vehicle = cli_vehicle(args.vehicle)
    sets = parse_sets(args.set)
    case = Case.checked(vehicle, **sets)  # validates names and the vehicle's ranges
    table_path = None
    if args.csv is not None:
        from highfidelity.tables import check_table_path

        table_path = check_table_path("--csv", args.csv)
    from .shipped import checked_model_dir

    mdir = checked_model_dir(vehicle, _predict_model_dir(args.model_dir, args.vehicle, vehicle))
    model = load_model(mdir, vehicle=vehicle)
    out = predict_summary(model, case, extrapolate=args.extrapolate)
    out["model_dir"] = str(mdir)
    if out["extrapolated"]:  # only with --extrapolate (else refused above)
        print(f"{args._prog}: warning: {out['out_of_training_range_note']}", file=sys.stderr)
    if table_path is not None:
        from highfidelity.tables import write_table

        write_table(stress_table(out), table_path)
    if args.json:
        print_json(out)
        return 0
    print(f"{case.vehicle} at {case.speed_kmh:g} km/h (surrogate, {model.n_members} members)")
    print(f"  max peak rail-bottom stress {out['max_peak_stress_mpa']:.1f} MPa at "
          f"x = {out['critical_section_m']:.2f} m of the point rail")
    cal = out["interval_level"] is not None
    print(f"  interval: {out['interval']}")
    head = f"[{100 * out['interval_level']:g} % interval]" if cal else ""
    print(f"  x (m)   peak (MPa)  {head:>20s}  [members min, max]   S_eq (MPa)")
    n = len(out["sections_m"])
    lows = out["peak_stress_low_mpa"] or [None] * n
    highs = out["peak_stress_high_mpa"] or [None] * n
    for x, p, lo, hi, mlo, mhi, e, none in zip(out["sections_m"], out["peak_stress_mpa"], lows,
                                               highs, out["peak_stress_members_min_mpa"],
                                               out["peak_stress_members_max_mpa"],
                                               out["equivalent_stress_mpa"],
                                               out["no_damaging_cycle"]):
        civ = f"[{lo:8.2f}, {hi:8.2f}]" if lo is not None else ""
        seq = "—" if none else f"{e:.2f}"  # the floor: no damage, not a stress
        print(f"  {x:5.2f}  {p:9.2f}  {civ:>20s}  [{mlo:8.2f}, {mhi:8.2f}]   {seq:>9s}")
    omit = out["targets"]["omission_level_mpa"]
    print(f"  S_eq: damage-equivalent stress, the one cycle per passage that does the section's "
          f"rainflow damage (frog life --cycles rainflow), so above the peak where several "
          f"axles load it; —: no cycle reaches the omission level ({omit:g} MPa), no damage")
    if table_path is not None:
        print(f"  table: {table_path}")
    return 0


# ----------------------------------------------------------------------- adapt --
def _add_adapt_args(p: argparse.ArgumentParser) -> None:
    from highfidelity.cli import add_vehicle_arg
    from highfidelity.inputs import MAX_TRUNCATION_SIGMA, TRUNCATION_SIGMA

    add_vehicle_arg(p, default=None, required=True)
    p.add_argument("--cov", action="append", metavar="NAME=COV",
                   help="coefficient of variation of one input, as frog design (default: 0.1 for "
                        "speed_kmh, 0.2 for the others, the source study's)")
    p.add_argument("--input-truncation-sigma", type=float, default=TRUNCATION_SIGMA, metavar="T",
                   help=f"truncation of the inputs' law, in sd (default {TRUNCATION_SIGMA:g}; at "
                        f"most {MAX_TRUNCATION_SIGMA:g})")
    p.add_argument("--out", metavar="DIR", required=True,
                   help="the run's directory (rerun the same command to resume)")
    p.add_argument("--budget", type=integer, default=256, metavar="N",
                   help="most solver runs in all, check runs included (default 256)")
    p.add_argument("--initial", type=integer, default=64, metavar="N",
                   help="Sobol' points of the first round, plus the nominal case (default 64)")
    p.add_argument("--batch", type=integer, default=32, metavar="N",
                   help="runs chosen by the acquisition per round (default 32)")
    p.add_argument("--check-initial", type=integer, default=16, metavar="N",
                   help="check runs (draws from the input law, never fitted: the calibration "
                        "set) in the first round (default 16)")
    p.add_argument("--check", type=integer, default=8, metavar="N",
                   help="check runs in every later round (default 8)")
    p.add_argument("--median-life-halfwidth", type=float, default=0.05, metavar="FRAC",
                   help="stop when the calibrated interval of the median life at the critical "
                        "section is within ± FRAC (default 0.05; 0 = rule off)")
    p.add_argument("--check-error", type=float, default=0.01, metavar="FRAC",
                   help="stop when the critical-section error (p95) on a fresh check batch is "
                        "at most FRAC (default 0.01; 0 = rule off)")
    p.add_argument("--candidates", type=integer, default=8192, metavar="N",
                   help="Sobol' candidates per round (default 8192)")
    p.add_argument("--spread", type=float, default=1.5,
                   help="widening of the design law (first round and candidates; default 1.5)")
    p.add_argument("--ensemble", type=integer, default=4, metavar="K",
                   help="members of a round's ensemble (default 4)")
    p.add_argument("--trials", type=integer, default=12,
                   help="optuna trials at the start and for the final model (default 12)")
    p.add_argument("--final-ensemble", type=integer, default=5, metavar="K",
                   help="members of the final model (default 5)")
    p.add_argument("--no-final", action="store_true",
                   help="stop after the design and dataset (train later with train-surrogate)")
    p.add_argument("--test", metavar="DIR", default=None,
                   help="held-out test dataset of the final model (default: its check runs)")
    p.add_argument("--seed", type=integer, default=0, help="seed of every draw (default 0)")
    add_solver_run_args(p)
    p.add_argument("--cycle-floor-mpa", type=float, default=1.0, metavar="MPA",
                   help="drop rainflow cycles with a smaller range (default 1, as the shipped data)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars (as --quiet)")
    p.add_argument("--json", action="store_true", help="machine-readable output")


def _cmd_adapt(args) -> int:
    # Long: the command's sequence: cheap checks, the library call with a line per round, the summary.
    from highfidelity.cli import json_format, quiet_dask, show_progress
    from highfidelity.cli.design import cli_input_law
    from highfidelity.params import check_number
    from highfidelity.vehicle.presets import resolve_vehicle

    vehicle = resolve_vehicle(args.vehicle)
    law = cli_input_law(vehicle, args)

    for flag, value in (("--median-life-halfwidth", args.median_life_halfwidth),
                        ("--check-error", args.check_error)):
        check_number(flag, value, 0.0, 1.0)
    if args.test is not None and not Path(args.test).is_dir():
        raise ParameterError(f"--test {args.test}: no such dataset directory")
    quiet_dask(import_first=False)
    from .adaptive import RoundIncomplete, StopRules

    stop = StopRules(median_life_rel_half_width=args.median_life_halfwidth or None,
                     check_rel_error=args.check_error or None)
    bars = show_progress(args) and not args.no_progress
    say = (lambda line: None) if args.json else (lambda line: print(line, file=sys.stderr, flush=True))

    def progress(ev: dict) -> None:
        if ev["stage"] == "generate":
            say(f"adapt {vehicle.name}: round {ev['round']}: {ev['n_cases']} solver runs")
        elif ev["stage"] == "trained":
            ce, hw = ev.get("check_rel_error_p95"), ev.get("median_life_rel_half_width")
            say(f"adapt {vehicle.name}: round {ev['round']}: {ev['n_runs_total']} runs; check error "
                f"p95 {'-' if ce is None else f'{100 * ce:.2f} %'}; median-life interval ± "
                f"{'-' if hw is None else f'{100 * hw:.1f} %'}"
                + (f"; stopped by {ev['stopped_by']}" if ev.get("stopped_by") else ""))
        elif ev["stage"] == "final":
            say(f"adapt {vehicle.name}: final model (optuna {args.trials} trials, "
                f"{args.final_ensemble} members)")

    try:
        res = _run_adapt(args, vehicle, law, stop, progress, bars)
    except RoundIncomplete as exc:
        print(f"{args._prog}: error: {exc}", file=sys.stderr)
        return 1
    from highfidelity.vehicle.presets import vehicle_digest

    out = {"format": json_format("adapt"), "vehicle": vehicle.name,
           "vehicle_sha256": vehicle_digest(vehicle), "input_law": law.to_dict(), **res.to_dict()}
    if args.json:
        print_json(out)
        return 0
    print(f"adapt {vehicle.name}: {res.n_runs} solver runs in {len(res.rounds)} rounds "
          f"({res.n_check} check runs), stopped by {res.stopped_by}")
    print(f"  design:  {res.design_path}")
    print(f"  dataset: {res.dataset_path}")
    if res.model_path is not None:
        f = res.report or {}
        print(f"  model:   {res.model_path} (critical section x = {f.get('critical_section_m', 0):.2f} m, "
              f"error on the check runs p95 {100 * (f.get('critical_rel_error_p95') or 0):.2f} %)")
    return 0


def _run_adapt(args, vehicle, law, stop, progress, bars):
    from highfidelity.geometry.turnout import load_turnout
    from highfidelity.runs.generate import load_settings

    from .adaptive import adaptive_design

    return adaptive_design(
        vehicle, args.out, law=law, initial=args.initial, batch=args.batch, budget=args.budget,
        stop=stop, seed=args.seed, check_initial=args.check_initial, check=args.check,
        candidates=args.candidates, spread=args.spread, ensemble=args.ensemble,
        trials=args.trials, final_ensemble=args.final_ensemble, train_final=not args.no_final,
        test=args.test, scheduler=args.scheduler, workers=args.workers,
        settings=load_settings(args.settings), turnout=load_turnout(args.turnout),
        cycle_floor_mpa=args.cycle_floor_mpa, progress=progress, bars=bars,
        command=command_line("frog adapt"), where="--")  # refusals under the options' names


# ------------------------------------------------------------------ wiring --
def register(sub) -> None:
    """Add ``train-surrogate``, ``predict`` and ``adapt`` to ``frog``'s subparsers."""
    p = sub.add_parser("train-surrogate",
                       help="train the neural surrogate on a solver dataset and evaluate it")
    _add_train_args(p)
    p.set_defaults(handler=_cmd_train, _prog="frog")
    p = sub.add_parser("predict", help="peak stress per section from the surrogate (no solver)")
    _add_predict_args(p)
    p.set_defaults(handler=_cmd_predict, _prog="frog")
    p = sub.add_parser("adapt", help="an adaptive design: solver runs where the life answer "
                                     "needs them, until a target or the budget",
                       description="Runs the solver in rounds (Dask, resumable: rerun the same "
                                   "command) on runs chosen by a life-targeted acquisition, and "
                                   "writes the design, the dataset and the final model to --out.")
    _add_adapt_args(p)
    p.set_defaults(handler=_cmd_adapt, _prog="frog")


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="train-surrogate",
                description="Train the neural surrogate of the frog solver on a dataset, "
                            "evaluate it on held-out runs and save it.")
    from highfidelity.cli import add_common_options, add_version_option

    add_common_options(p)
    add_version_option(p)
    _add_train_args(p)
    p.set_defaults(handler=_cmd_train, _prog="train-surrogate")
    return p


def main(argv: list[str] | None = None) -> int:
    """Console script ``train-surrogate``."""
    from highfidelity.cli import foreign_package, run_program

    problem = foreign_package(("highfidelity", "surrogate"))
    if problem is not None:
        print(f"train-surrogate: error: {problem}", file=sys.stderr)
        return 2

    return run_program("train-surrogate", build_parser().parse_args(argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
