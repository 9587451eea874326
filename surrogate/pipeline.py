"""The whole `train-surrogate` run: dataset → targets → split → scaling → tuning →
ensemble → evaluation against held-out runs, baselines and a learning curve.

Data splits (all seeded by ``seed``):

* the **test** set is the separate ``--test`` dataset (held-out design); without one, a
  seeded 20 % of ``--data`` is held out instead (recorded as ``test_source``);
* a seeded **calibration** split (``calibration_fraction``, default 15 %) of the training
  data is held out from every member, from tuning and from early stopping — drawn within
  the design's tail runs and the rest in their proportion
  (:func:`surrogate.conformal.stratified_split`), or, where the dataset's design names
  its calibration runs (``calibration_case_ids``: an adaptive design's check batches,
  drawn from the input law, :mod:`surrogate.adaptive`), exactly those; the
  split-conformal predictive interval (:mod:`surrogate.conformal`) is fitted on it, and
  its empirical coverage is then measured on the test set (never calibrated on it);
* inside the rest a seeded validation split (``val_fraction``) drives tuning and
  early stopping; the scalers are fitted on the rest of it (the training split) only;
* every ensemble member after the first draws its own validation split;
* a student network is distilled from the ensemble (:mod:`surrogate.distill`) for the
  life engine's central answer; its test error is reported next to the ensemble's.

The baselines are fitted on all training runs and scored on the same test set.  The
learning curve refits one member (tuned configuration) and the baselines on nested seeded
subsets of the training runs and scores each on the same test set.
"""
from __future__ import annotations

import datetime
import logging
import platform
import time
from dataclasses import dataclass, field

import numpy as np

from highfidelity.inputs import INPUT_NAMES, RANDOM_INPUTS
from highfidelity.params import ParameterError, check_number

from .baselines import BASELINES, fit_baseline
from .conformal import (DEFAULT_CALIBRATION_FRACTION, DEFAULT_LEVEL, coverage_report,
                        fit_conformal, stratified_split)
from .distill import DEFAULT_DISTILL_SAMPLES, distill
from .metrics import section_metrics
from .model import SurrogateModel
from .network import EnsembleForward, NetConfig
from .scaling import fit_scaling
from .targets import TARGET_NAMES, TargetSettings, build_targets
from .train import TrainConfig, fit_ensemble, fit_member, member_seeds, split_indices
from .tune import tune

__all__ = ["TrainingResult", "train_surrogate", "DEFAULT_TRIALS", "DEFAULT_ENSEMBLE",
           "MIN_TRAIN_CASES", "package_versions", "designated_calibration"]

log = logging.getLogger(__name__)

#: The stages ``train_surrogate`` reports to its ``progress`` callable, in order.
TRAIN_STAGES = ("tuning", "ensemble", "baselines", "learning curve")

#: Default tuning budget and ensemble size: a few minutes on 2 cores for ~512 runs.
DEFAULT_TRIALS = 12
DEFAULT_ENSEMBLE = 5
MIN_TRAIN_CASES = 8
#: Fractions of the training runs on the learning curve.
LEARNING_CURVE_FRACTIONS = (0.125, 0.25, 0.5, 1.0)


@dataclass
class TrainingResult:
    """A trained model, its JSON report, and the arrays the plots need."""

    model: SurrogateModel
    report: dict
    y_test: np.ndarray
    y_pred: np.ndarray
    y_members: np.ndarray
    baseline_pred: dict = field(default_factory=dict)


def package_versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("frog-fatigue", "numpy", "torch", "scikit-learn", "optuna", "safetensors"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def _dataset_info(ds) -> dict:
    m = ds.manifest
    return {"path": str(ds.path), "sha256": ds.checksum, "n_cases": len(ds),
            "n_failed": int(m.get("n_failed", 0)), "vehicle_sha256": m.get("vehicle_sha256"),
            "solver_version": m.get("solver_version"),
            "solver_source_sha256": m.get("solver_source_sha256"), "design": m.get("design")}


def _check_pair(train, test) -> None:
    if len(train) < MIN_TRAIN_CASES:
        raise ParameterError(f"train-surrogate: {train.path} holds {len(train)} cases; "
                             f"need at least {MIN_TRAIN_CASES}")
    if test is None:
        return
    if len(test) < 2:
        raise ParameterError(f"train-surrogate: test dataset {test.path} holds {len(test)} cases; need ≥ 2")
    if test.vehicle_sha256 != train.vehicle_sha256:
        raise ParameterError(f"train-surrogate: test dataset is for {test.vehicle!r} "
                             f"(sha256 {test.vehicle_sha256[:12]}…), training data for "
                             f"{train.vehicle!r} (sha256 {train.vehicle_sha256[:12]}…)")
    if test.sections_m.shape != train.sections_m.shape or not np.allclose(
            test.sections_m, train.sections_m, rtol=0, atol=1e-6):
        raise ParameterError("train-surrogate: test and training datasets have different "
                             f"output sections ({test.sections_m.size} vs {train.sections_m.size})")
    from highfidelity.lineage import records_agree

    for key in ("solver_version", "solver_source_sha256"):
        if not records_agree(key, train.manifest.get(key), test.manifest.get(key)):
            raise ParameterError(
                f"train-surrogate: the test dataset was made by another solver than the training "
                f"data ({key} {test.manifest.get(key)!r} vs {train.manifest.get(key)!r}); "
                "regenerate one of them with this solver")


def designated_calibration(dataset) -> np.ndarray | None:
    """The case ids the dataset's design names as its calibration runs (an adaptive
    design's check batches: ``manifest["design"]["calibration_case_ids"]``), or None."""
    ids = (dataset.manifest.get("design") or {}).get("calibration_case_ids")
    if ids is None:
        return None
    try:
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(f"dataset {dataset.path}: its design's calibration_case_ids are "
                             "not a list of case ids") from None
    return ids


def _calibration_rows(train, x, cal_frac: float, seed: int, ids) -> tuple[np.ndarray, np.ndarray, str]:
    """(fit rows, calibration rows, how they were chosen) of the training data ``x``."""
    if ids is not None:
        cal = np.flatnonzero(np.isin(train.case_ids, ids))
        if cal.size == 0:
            raise ParameterError(f"train-surrogate: none of the {len(ids)} designated calibration "
                                 f"runs is in {train.path} (all failed?)")
        return (np.setdiff1d(np.arange(len(train)), cal), cal,
                f"{cal.size} runs the design names as its calibration runs (drawn from the "
                "input law, held out from every member)")
    mean, sd = train.input_law.moments()  # the law the design drew from (any vehicle file)
    z = np.where(sd > 0, (x - mean) / np.where(sd > 0, sd, 1.0), 0.0)  # CoV 0: a fixed input
    fit, cal = stratified_split(z, cal_frac, seed=seed)
    return fit, cal, (f"{cal.size} training runs held out from every member (calibration split, "
                      "tail runs in the design's proportion)")


def _metrics(y_true, y_pred, sections_m) -> dict:
    ns = sections_m.size
    peak = section_metrics(y_true[:, :ns], y_pred[:, :ns], sections_m)
    eq = section_metrics(y_true[:, ns:], y_pred[:, ns:], sections_m)
    return {**peak, "equivalent": eq}


def _short(m: dict) -> dict:
    keys = ("r2_mean", "r2_min", "rmse_mpa", "critical_rel_error_p95", "critical_rel_error_max")
    out = {k: m[k] for k in keys}
    out["equivalent_r2_mean"] = m["equivalent"]["r2_mean"]
    out["equivalent_rmse_mpa"] = m["equivalent"]["rmse_mpa"]
    return out


def train_surrogate(train, test=None, *, trials: int = DEFAULT_TRIALS,
                    ensemble: int = DEFAULT_ENSEMBLE, seed: int = 0,
                    storage: str | None = None, targets: TargetSettings | None = None,
                    config: TrainConfig | None = None, baselines: bool = True,
                    learning_curve: bool = True,
                    calibration_fraction: float = DEFAULT_CALIBRATION_FRACTION,
                    interval_level: float = DEFAULT_LEVEL,
                    distill_samples: int | None = DEFAULT_DISTILL_SAMPLES,
                    calibration_ids=None, progress=None) -> TrainingResult:
    # Long: the training run's stages in order (split, tune, ensemble, calibrate, distil, baselines, learning curve) sharing one split.
    """Train, evaluate and describe a surrogate (see the module notes).

    Parameters
    ----------
    train, test : highfidelity.runs.dataset.Dataset
        Training runs and held-out test runs (``test=None``: hold out 20 % of ``train``).
    trials : int
        optuna trials (0: use ``config`` untuned).
    ensemble : int
        Number of seeded members K.
    seed : int
        Seeds every split, the sampler and every member.
    storage : str, optional
        optuna storage URL (default in memory).
    targets : TargetSettings, optional
        Life parameters of the equivalent-stress target.
    config : TrainConfig, optional
        Base configuration (the tuner changes its architecture and optimiser fields).
    calibration_fraction : float
        Share of the training runs held out from every member to calibrate the
        predictive interval (0: no calibration; the model then reports none).
    interval_level : float
        Nominal coverage of the calibrated interval (default 0.9).
    distill_samples : int or None
        Synthetic inputs the distilled student is fitted on (None: no student).
    progress : callable, optional
        ``progress(stage)`` is told each stage as it starts (:data:`TRAIN_STAGES`; the
        baselines and the learning curve only when asked for).

    Returns
    -------
    TrainingResult
    """
    seed = int(check_number("train-surrogate.seed", seed, 0, 2 ** 63 - 1, integer=True))
    ensemble = int(check_number("train-surrogate.ensemble", ensemble, 1, 64, integer=True))
    targets = targets or TargetSettings()
    base = config or TrainConfig()
    cal_frac = float(check_number("--calibration-fraction", calibration_fraction, 0.0, 0.5))
    level = float(check_number("--interval-level", interval_level, 0.5, 0.999))
    _check_pair(train, test)
    ss = np.random.SeedSequence(seed)
    s_test, s_split, s_tune, s_members, s_curve, s_gp = (
        int(c.generate_state(1)[0]) for c in ss.spawn(6))
    # spawned after the original six, so those seeds (and models without calibration)
    # are unchanged
    s_cal, s_student = (int(c.generate_state(1)[0]) for c in ss.spawn(2))

    x_all = np.asarray(train.inputs, dtype=np.float64)
    y_all = build_targets(train, targets)
    sections = np.asarray(train.sections_m, dtype=np.float64)
    ids = designated_calibration(train) if calibration_ids is None else \
        np.asarray(calibration_ids, dtype=np.int64).reshape(-1)
    x_cal = y_cal = None
    cal_how = None
    pool = np.arange(len(train))
    if cal_frac > 0:
        fit_rows, cal_rows, cal_how = _calibration_rows(train, x_all, cal_frac, s_cal, ids)
        x_cal, y_cal = x_all[cal_rows], y_all[cal_rows]
        pool = fit_rows
    if test is None:
        tr_i, te_i = split_indices(pool.size, 0.2, seed=s_test)
        tr_rows, te_rows = pool[tr_i], pool[te_i]
        x_tr, y_tr, x_te, y_te = x_all[tr_rows], y_all[tr_rows], x_all[te_rows], y_all[te_rows]
        test_source = f"held-out 20 % of {train.path} ({te_rows.size} runs)"
    else:
        x_tr, y_tr = x_all[pool], y_all[pool]
        x_te, y_te = np.asarray(test.inputs, dtype=np.float64), build_targets(test, targets)
        test_source = str(test.path)
    if x_cal is not None and x_tr.shape[0] < MIN_TRAIN_CASES:
        raise ParameterError(f"train-surrogate: {x_tr.shape[0]} runs left to fit after the "
                             f"calibration split; need at least {MIN_TRAIN_CASES}")
    n_tr = x_tr.shape[0]

    t0 = time.perf_counter()
    split = split_indices(n_tr, base.val_fraction, seed=s_split)
    scaling = fit_scaling(x_tr[split[0]], y_tr[split[0]])
    x_s, y_s = scaling.scale_x(x_tr), scaling.scale_y(y_tr)
    study_name = f"frog-surrogate-{train.checksum[:16]}-seed{seed}"
    say = progress if progress is not None else (lambda stage: None)
    say("tuning")
    best, tuning = tune(x_s, y_s, split, trials=trials, seed=s_tune, base=base,
                        storage=storage, study_name=study_name)
    say("ensemble")
    members = fit_ensemble(x_s, y_s, best, k=ensemble, seed=s_members, first_split=split)
    train_s = time.perf_counter() - t0

    net = NetConfig(len(INPUT_NAMES), y_tr.shape[1], best.width, best.depth, best.activation)
    layers = [m.layers for m in members]
    fwd = EnsembleForward(layers, best.activation, scaling)
    y_pred = fwd.mean(x_te).astype(np.float64)
    y_mem = fwd.members(x_te).astype(np.float64)
    metrics = _metrics(y_te, y_pred, sections)
    # how well the ensemble's spread covers the error at the critical section
    crit = sections.tolist().index(metrics["critical_section_m"])
    lo_m, hi_m = y_mem[:, :, crit].min(axis=0), y_mem[:, :, crit].max(axis=0)
    metrics["critical_member_interval_coverage"] = float(
        np.mean((y_te[:, crit] >= lo_m) & (y_te[:, crit] <= hi_m)))
    metrics["critical_member_std_mpa_mean"] = float(y_mem[:, :, crit].std(axis=0).mean())
    # test runs outside the box of the training inputs are extrapolation: say how many, and
    # the critical-section error without them
    lo_x, hi_x = x_tr.min(axis=0), x_tr.max(axis=0)
    inside = np.all((x_te >= lo_x) & (x_te <= hi_x), axis=1)
    metrics["n_test_out_of_range"] = int(np.count_nonzero(~inside))
    rel = np.abs(y_pred[:, crit] - y_te[:, crit]) / np.maximum(np.abs(y_te[:, crit]), 1e-12)
    metrics["critical_rel_error_max_in_range"] = float(rel[inside].max()) if inside.any() else None

    # calibrated predictive interval: fitted on the calibration runs, coverage measured
    # on the test runs (held out from training and from calibration)
    calibration = None
    interval_report = None
    if x_cal is not None:
        c_mem = fwd.members(x_cal).astype(np.float64)
        ns = sections.size
        calibration = fit_conformal(y_cal, c_mem.mean(axis=0), c_mem.std(axis=0), level=level)
        interval_report = coverage_report(calibration, y_te, y_mem.mean(axis=0),
                                          y_mem.std(axis=0), y_mem.min(axis=0),
                                          y_mem.max(axis=0), critical=crit)
        peak_only = coverage_report(calibration, y_te[:, :ns], y_mem.mean(axis=0)[:, :ns],
                                    y_mem.std(axis=0)[:, :ns], y_mem.min(axis=0)[:, :ns],
                                    y_mem.max(axis=0)[:, :ns], cols=np.arange(ns))
        interval_report["peak_stress"] = {k: peak_only[k] for k in
                                          ("coverage", "members_min_max_coverage",
                                           "mean_half_width_mpa")}
        interval_report["n_calibration"] = int(x_cal.shape[0])
        interval_report["calibrated_on"] = cal_how
        interval_report["floor_share_critical"] = calibration.floor_share[crit]
        interval_report["floor_share_median"] = {
            "peak_stress_mpa": float(np.median(calibration.floor_share[:ns])),
            "equivalent_stress_mpa": float(np.median(calibration.floor_share[ns:]))}
        interval_report["measured_on"] = test_source
        log.info("calibrated %g %% interval: coverage %.3f on the test runs (members' min-max %.3f)",
                 100 * level, interval_report["coverage"],
                 interval_report["members_min_max_coverage"])

    # the distilled student (the life engine's central value) and what it costs in accuracy
    student = None
    student_report = None
    if distill_samples is not None:
        t1 = time.perf_counter()  # counted in train_s
        sres = distill(fwd, scaling, x_tr, best, seed=s_student, n_samples=distill_samples)
        student = sres.layers
        p_st = EnsembleForward([student], best.activation, scaling).mean(x_te).astype(np.float64)
        sm = _metrics(y_te, p_st, sections)
        student_report = {**_short(sm), "critical_section_m": sm["critical_section_m"],
                          "rmse_vs_ensemble_mpa": float(np.sqrt(np.mean((p_st - y_pred) ** 2))),
                          "max_abs_vs_ensemble_mpa": float(np.max(np.abs(p_st - y_pred))),
                          "distill_samples": int(distill_samples), "epochs": sres.epochs}
        train_s += time.perf_counter() - t1

    report: dict = {
        "vehicle": train.vehicle,
        "vehicle_sha256": train.vehicle_sha256,
        "n_train": int(n_tr),
        "n_test": int(x_te.shape[0]),
        "test_source": test_source,
        **{k: metrics[k] for k in ("r2_mean", "r2_min", "rmse_mpa", "critical_section_m",
                                   "critical_rel_error_p95", "critical_rel_error_max",
                                   "critical_rel_error_max_in_range", "n_test_out_of_range")},
        "train_s": round(train_s, 3),
        "ensemble": ensemble,
        "trials": tuning["trials"],
        "seed": seed,
        "metrics": metrics,
        "tuning": tuning,
        "train_config": best.to_dict(),
        "members": [{"seed": m.seed, "best_val_loss": m.best_val_loss, "best_epoch": m.best_epoch,
                     "epochs": m.epochs, "train_s": round(m.train_s, 3)} for m in members],
        "n_calibration": 0 if x_cal is None else int(x_cal.shape[0]),
        "interval": interval_report,
        "student": student_report,
    }

    baseline_pred = {}
    if baselines:
        say("baselines")
        report["baselines"] = {}
        for name in BASELINES:
            bm, fit_s = fit_baseline(name, x_tr, y_tr, seed=s_gp % (2 ** 31))
            p = bm.predict(x_te)
            baseline_pred[name] = p
            report["baselines"][name] = {**_short(_metrics(y_te, p, sections)),
                                         "fit_s": round(fit_s, 3)}
    if learning_curve:
        say("learning curve")
        report["learning_curve"] = _learning_curve(x_tr, y_tr, x_te, y_te, sections, best,
                                                   seed=s_curve, baselines=baselines)

    lo, hi = x_tr.min(axis=0), x_tr.max(axis=0)
    meta = {
        "vehicle": train.vehicle,
        "vehicle_sha256": train.vehicle_sha256,
        "input_law": train.manifest["input_law"],
        "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "input_names": list(INPUT_NAMES),
        "input_units": [r.unit for r in RANDOM_INPUTS],
        "training_range": {"lo": lo.tolist(), "hi": hi.tolist()},
        "sections_m": sections.tolist(),
        "target_names": list(TARGET_NAMES),
        "output_layout": "outputs = [peak_stress_mpa at every section, "
                         "equivalent_stress_mpa at every section]",
        "targets": targets.to_dict(),
        "datasets": {"train": _dataset_info(train),
                     "test": _dataset_info(test) if test is not None else test_source},
        "metrics": {k: v for k, v in report.items()
                    if k not in ("members", "train_config", "tuning", "metrics")},
        "metrics_detail": metrics,
        "train_config": best.to_dict(),
        "tuning": tuning,
        "seed": seed,
        "member_seeds": [m.seed for m in members],
        "versions": package_versions(),
    }
    if calibration is not None:
        meta["calibration"] = {**calibration.to_dict(), "test_coverage": interval_report}
    if student is not None:
        meta["student"] = {"network": net.to_dict(), "distill_samples": int(distill_samples),
                           "metrics": student_report}
    model = SurrogateModel(layers, net, scaling, meta, student=student)
    return TrainingResult(model, report, y_te, y_pred, y_mem, baseline_pred)


def _learning_curve(x_tr, y_tr, x_te, y_te, sections, config: TrainConfig, *, seed: int,
                    baselines: bool) -> list[dict]:
    """Test error against the number of training runs (nested seeded subsets)."""
    n = x_tr.shape[0]
    perm = np.random.default_rng(seed).permutation(n)
    sizes = sorted({max(MIN_TRAIN_CASES, int(round(f * n))) for f in LEARNING_CURVE_FRACTIONS
                    if round(f * n) <= n} | {n})
    out = []
    s_member = member_seeds(seed, 1)[0]
    for m in sizes:
        rows = perm[:m]
        x, y = x_tr[rows], y_tr[rows]
        split = split_indices(m, config.val_fraction, seed=s_member)
        sc = fit_scaling(x[split[0]], y[split[0]])
        res = fit_member(sc.scale_x(x), sc.scale_y(y), config, seed=s_member, split=split)
        p = EnsembleForward([res.layers], config.activation, sc).mean(x_te)
        row = {"n_train": int(m), "network": _short(_metrics(y_te, p, sections))}
        if baselines:
            for name in BASELINES:
                bm, _ = fit_baseline(name, x, y, seed=seed % (2 ** 31))
                row[name] = _short(_metrics(y_te, bm.predict(x_te), sections))
        out.append(row)
        log.info("learning curve: %d runs → network R² %.4f", m, row["network"]["r2_mean"])
    return out
