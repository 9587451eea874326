"""The settings tables of a study file (``[design.train]``, ``[design.test]``,
``[design.rounds]``, ``[solver]``,
``[surrogate]``, ``[validate]``, ``[life]``, ``[report]``, ``[artifacts]``): their values
and their checks (layout: :mod:`.config`), and the checks every table shares."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from highfidelity.params import ParameterError, check_number, did_you_mean

__all__ = ["SplitDesign", "AdaptiveRounds", "SurrogateSettings", "ValidateSettings",
           "LifeQuerySettings", "ReportSettings", "min_train_runs", "SPLIT_KEYS", "ROUNDS_KEYS",
           "REPORT_KEYS"]


@dataclass(frozen=True)
class SplitDesign:
    """One design of a vehicle: ``n`` space-filling points (the training design also
    the nominal case as case 0), ``method``, ``seed``, ``spread`` (DESIGN §4 mapping,
    :func:`highfidelity.runs.design.make_design`)."""

    n: int
    method: str
    seed: int
    spread: float
    include_nominal: bool

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class AdaptiveRounds:
    """The adaptive design of a vehicle's training data (``[design] adaptive = true``,
    settings in ``[design.rounds]``; :func:`surrogate.adaptive.adaptive_design`, the keys
    and defaults of ``frog adapt``'s options): ``initial`` Sobol' points + the nominal
    case and ``check_initial`` check runs, then rounds of ``batch`` acquired runs among
    ``candidates`` and ``check`` check runs, until a stopping rule (the calibrated
    median-life interval within ± ``median_life_halfwidth``, the check error p95 at most
    ``check_error``; 0 turns a rule off) or the ``budget`` of solver runs; ``ensemble``
    members per round, ``trials`` optuna trials at the start, ``spread`` of the design
    law, ``seed`` of every draw."""

    initial: int = 64
    check_initial: int = 16
    batch: int = 32
    check: int = 8
    budget: int = 256
    candidates: int = 8192
    spread: float = 1.5
    seed: int = 0
    ensemble: int = 4
    trials: int = 12
    median_life_halfwidth: float = 0.05
    check_error: float = 0.01

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def stop_rules(self):
        """The stopping targets as :class:`surrogate.adaptive.StopRules` (0: rule off)."""
        from surrogate.adaptive import StopRules

        return StopRules(median_life_rel_half_width=self.median_life_halfwidth or None,
                         check_rel_error=self.check_error or None)


@dataclass(frozen=True)
class SurrogateSettings:
    """What ``train-surrogate`` is given (:func:`surrogate.pipeline.train_surrogate`)."""

    trials: int = 12
    ensemble: int = 5
    seed: int = 0
    calibration_fraction: float = 0.15
    interval_level: float = 0.9
    distill_samples: int = 16384          # 0: no student network
    max_epochs: int = 800
    baselines: bool = True
    learning_curve: bool = True

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class ValidateSettings:
    spot_checks: int = 8
    seed: int = 0
    tolerances: Any = None  # reliability.validate.Tolerances

    def to_dict(self) -> dict[str, Any]:
        return {"spot_checks": self.spot_checks, "seed": self.seed,
                "tolerances": self.tolerances.to_dict()}


@dataclass(frozen=True)
class LifeQuerySettings:
    samples: int = 200_000
    seed: int = 0
    method: str = "mc"
    target_years: float | None = None
    interval_samples: int = 20_000
    settings: Any = None  # reliability.sn.LifeSettings

    def to_dict(self) -> dict[str, Any]:
        return {"samples": self.samples, "seed": self.seed, "method": self.method,
                "target_years": self.target_years, "interval_samples": self.interval_samples,
                "settings": self.settings.to_dict()}


@dataclass(frozen=True)
class ReportSettings:
    samples: int = 1_000_000
    seed: int = 0
    target_years: float = 15.0
    box_samples: int = 20_000
    sobol_samples: int = 4096
    interval_samples: int = 20_000
    compare_with: Path | None = None
    pf_samples: int | None = None  # None: frog life's default (1e4)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["compare_with"] = None if self.compare_with is None else str(self.compare_with)
        if self.pf_samples is None:  # unset: the dict (a stage key's input) as before the key
            del d["pf_samples"]
        return d


SPLIT_KEYS = ("n", "method", "seed", "spread")
ROUNDS_KEYS = tuple(f.name for f in dataclasses.fields(AdaptiveRounds))
REPORT_KEYS = ("samples", "seed", "target_years", "box_samples", "sobol_samples",
               "interval_samples", "compare_with", "pf_samples")
_DEFAULT_SPLITS = {"train": dict(n=512, method="sobol", seed=20261213, spread=1.5),
                   "test": dict(n=128, method="lhs", seed=20261214, spread=1.0)}


def _table(data: Mapping[str, Any], key: str) -> dict[str, Any]:
    t = data.get(key, {})
    if not isinstance(t, dict):
        raise ParameterError(f"{key}: expected a table ([{key}]), got {type(t).__name__}")
    return t


def _check_keys(table: Mapping[str, Any], where: str, allowed) -> None:
    for k in table:
        if k not in allowed:
            raise ParameterError(f"{where}: unknown key {k!r}{did_you_mean(k, allowed)}; "
                                 f"allowed: {', '.join(allowed)}")


def _int(where: str, v, lo, hi) -> int:
    return int(check_number(where, v, lo, hi, integer=True))


def _bool(where: str, v) -> bool:
    if not isinstance(v, bool):
        raise ParameterError(f"{where}: expected true or false, got {v!r}")
    return v


def _str(where: str, v) -> str:
    if not isinstance(v, str) or not v:
        raise ParameterError(f"{where}: expected a non-empty string, got {v!r}")
    return v


def _file(root: Path, where: str, v) -> Path:
    p = Path(_str(where, v)).expanduser()
    p = p if p.is_absolute() else (root / p)
    if not p.is_file():
        raise ParameterError(f"{where}: file {str(v)!r} not found (relative paths are relative "
                             f"to the study file's directory {root})")
    return p.resolve()


def _split(d: Mapping[str, Any], which: str) -> SplitDesign:
    from highfidelity.runs.design import DESIGN_METHODS

    t = d.get(which, {})
    if not isinstance(t, dict):
        raise ParameterError(f"design.{which}: expected a table ([design.{which}])")
    _check_keys(t, f"design.{which}", SPLIT_KEYS)
    v = {**_DEFAULT_SPLITS[which], **t}
    method = _str(f"design.{which}.method", v["method"])
    if method not in DESIGN_METHODS:
        raise ParameterError(f"design.{which}.method: unknown method {method!r}"
                             f"{did_you_mean(method, DESIGN_METHODS)}; allowed: {', '.join(DESIGN_METHODS)}")
    return SplitDesign(n=_int(f"design.{which}.n", v["n"], 1, 1_000_000), method=method,
                       seed=_int(f"design.{which}.seed", v["seed"], 0, 2 ** 63 - 1),
                       spread=float(check_number(f"design.{which}.spread", v["spread"], 1.0, 4.0)),
                       include_nominal=(which == "train"))


def _rounds(d: Mapping[str, Any], sur: "SurrogateSettings", cycle_floor_mpa: float) -> AdaptiveRounds:
    """``[design.rounds]``, checked by the adaptive design's own rules
    (:func:`surrogate.adaptive.check_settings`: the check runs must calibrate a
    ``surrogate.interval_level`` interval, the budget must hold the first round)."""
    from surrogate.adaptive import check_settings

    t = d.get("rounds", {})
    if not isinstance(t, dict):
        raise ParameterError("design.rounds: expected a table ([design.rounds])")
    _check_keys(t, "design.rounds", ROUNDS_KEYS)
    v = {**AdaptiveRounds().to_dict(), **t}
    stops = {k: float(check_number(f"design.rounds.{k}", v[k], 0.0, 1.0))
             for k in ("median_life_halfwidth", "check_error")}
    c = check_settings(**{k: v[k] for k in ROUNDS_KEYS if k not in stops},
                       interval_level=sur.interval_level, cycle_floor_mpa=cycle_floor_mpa,
                       where="design.rounds")
    return AdaptiveRounds(**{k: c[k] for k in ROUNDS_KEYS if k not in stops}, **stops)


def _solver(t: Mapping[str, Any]):
    from highfidelity.solver.runner import SolverSettings

    names = [f.name for f in dataclasses.fields(SolverSettings)]
    _check_keys(t, "solver", (*names, "cycle_floor_mpa"))
    floor = float(check_number("solver.cycle_floor_mpa", t.get("cycle_floor_mpa", 1.0), 0.0, 10.0))
    kw = {k: v for k, v in t.items() if k != "cycle_floor_mpa"}
    try:
        return SolverSettings(**kw), floor
    except ParameterError as exc:
        raise ParameterError(f"solver: {exc}") from None


def _surrogate(t: Mapping[str, Any]) -> SurrogateSettings:
    _check_keys(t, "surrogate", tuple(f.name for f in dataclasses.fields(SurrogateSettings)))
    d = SurrogateSettings()
    v = {**d.to_dict(), **t}
    return SurrogateSettings(
        trials=_int("surrogate.trials", v["trials"], 0, 10_000),
        ensemble=_int("surrogate.ensemble", v["ensemble"], 1, 64),
        seed=_int("surrogate.seed", v["seed"], 0, 2 ** 63 - 1),
        calibration_fraction=float(check_number("surrogate.calibration_fraction",
                                                v["calibration_fraction"], 0.0, 0.5)),
        interval_level=float(check_number("surrogate.interval_level", v["interval_level"], 0.5, 0.999)),
        distill_samples=_int("surrogate.distill_samples", v["distill_samples"], 0, 10_000_000),
        max_epochs=_int("surrogate.max_epochs", v["max_epochs"], 1, 1_000_000),
        baselines=_bool("surrogate.baselines", v["baselines"]),
        learning_curve=_bool("surrogate.learning_curve", v["learning_curve"]))


def _validate(t: Mapping[str, Any]) -> ValidateSettings:
    from ..validate import Tolerances

    tol_names = Tolerances.field_names()
    _check_keys(t, "validate", ("spot_checks", "seed", *tol_names))
    tol = Tolerances.from_dict({k: v for k, v in t.items() if k in tol_names})
    return ValidateSettings(spot_checks=_int("validate.spot_checks", t.get("spot_checks", 8), 1, 10_000),
                            seed=_int("validate.seed", t.get("seed", 0), 0, 2 ** 63 - 1),
                            tolerances=tol)


def _life(t: Mapping[str, Any]) -> LifeQuerySettings:
    from ..sn import LifeSettings

    query = ("samples", "seed", "method", "target_years", "interval_samples")
    names = LifeSettings.field_names()
    _check_keys(t, "life", (*query, *names))
    st = LifeSettings.from_dict({k: v for k, v in t.items() if k in names})
    method = _str("life.method", t.get("method", "mc"))
    if method not in ("mc", "lhs", "sobol"):
        raise ParameterError(f"life.method: unknown method {method!r}"
                             f"{did_you_mean(method, ('mc', 'lhs', 'sobol'))}; allowed: mc, lhs, sobol")
    ty = t.get("target_years")
    return LifeQuerySettings(
        samples=_int("life.samples", t.get("samples", 200_000), 1000, 1_000_000_000),
        seed=_int("life.seed", t.get("seed", 0), 0, 2 ** 63 - 1), method=method,
        target_years=None if ty is None else float(check_number("life.target_years", ty, 0, 1e4,
                                                                lo_open=True)),
        interval_samples=_int("life.interval_samples", t.get("interval_samples", 20_000), 0, 10_000_000),
        settings=st)


def _report(t: Mapping[str, Any], root: Path) -> ReportSettings:
    from ..failure_probability import check_pf_samples  # lazy: it imports the life kernels

    _check_keys(t, "report", REPORT_KEYS)
    d = ReportSettings()
    cw = t.get("compare_with")
    if cw is not None:
        p = Path(_str("report.compare_with", cw)).expanduser()
        cw = (p if p.is_absolute() else root / p).resolve()
        if not cw.is_dir():
            raise ParameterError(f"report.compare_with: study directory {str(t['compare_with'])!r} "
                                 "not found")
    return ReportSettings(
        samples=_int("report.samples", t.get("samples", d.samples), 1000, 1_000_000_000),
        seed=_int("report.seed", t.get("seed", d.seed), 0, 2 ** 63 - 1),
        target_years=float(check_number("report.target_years", t.get("target_years", d.target_years),
                                        0, 1e4, lo_open=True)),
        box_samples=_int("report.box_samples", t.get("box_samples", d.box_samples), 100, 10_000_000),
        sobol_samples=_int("report.sobol_samples", t.get("sobol_samples", d.sobol_samples), 16, 1_000_000),
        interval_samples=_int("report.interval_samples", t.get("interval_samples", d.interval_samples),
                              0, 10_000_000),
        compare_with=cw,
        pf_samples=(None if t.get("pf_samples") is None
                    else check_pf_samples(t["pf_samples"], "report.pf_samples")))


def _search(t: Mapping[str, Any], root: Path) -> tuple[Path, ...]:
    _check_keys(t, "artifacts", ("search",))
    s = t.get("search", [])
    if not isinstance(s, list) or not all(isinstance(x, str) and x for x in s):
        raise ParameterError("artifacts.search: expected a list of directory paths")
    out = []
    for x in s:
        p = Path(x).expanduser()
        p = (p if p.is_absolute() else root / p).resolve()
        if not p.is_dir():
            raise ParameterError(f"artifacts.search: directory {x!r} not found (relative paths "
                                 f"are relative to {root})")
        out.append(p)
    return tuple(out)


def min_train_runs(n_cases: int, calibration_fraction: float) -> int:
    """Runs left to fit the surrogate from ``n_cases`` training runs after the calibration
    split (:func:`surrogate.train.split_indices`' count)."""
    if calibration_fraction <= 0 or n_cases < 2:
        return n_cases
    n_cal = int(min(n_cases - 1, max(1, round(calibration_fraction * n_cases))))
    return n_cases - n_cal


def _check_sizes(train: SplitDesign, test: SplitDesign, sur: SurrogateSettings, *,
                 adaptive: bool = False) -> None:
    """The training design must leave the surrogate enough runs to fit and to calibrate
    (an adaptive design's sizes are :func:`_rounds`' to check), the test design 2 runs."""
    if not adaptive:
        _check_train_size(train, sur)
    if test.n < 2:
        raise ParameterError(f"design.test.n: {test.n} held-out runs; the surrogate's test "
                             "needs at least 2")


def _check_train_size(train: SplitDesign, sur: SurrogateSettings) -> None:
    from surrogate.pipeline import MIN_TRAIN_CASES

    n_cases = train.n + (1 if train.include_nominal else 0)
    left = min_train_runs(n_cases, sur.calibration_fraction)
    if left < MIN_TRAIN_CASES:
        need = next(n for n in range(1, 10_000)
                    if min_train_runs(n + 1, sur.calibration_fraction) >= MIN_TRAIN_CASES)
        raise ParameterError(
            f"design.train.n: {train.n} gives {n_cases} training runs, {left} after the "
            f"calibration split (surrogate.calibration_fraction = {sur.calibration_fraction:g}); "
            f"the surrogate needs at least {MIN_TRAIN_CASES}: design.train.n >= {need}")
    if sur.calibration_fraction > 0:
        from surrogate.conformal import min_calibration_runs

        n_cal = n_cases - left
        need_cal = min_calibration_runs(sur.interval_level)
        if n_cal < need_cal:
            raise ParameterError(
                f"design.train.n: {train.n} gives {n_cases} training runs, {n_cal} of them for "
                f"the calibration (surrogate.calibration_fraction = {sur.calibration_fraction:g}); "
                f"a {100 * sur.interval_level:g} % interval needs at least {need_cal}: raise "
                "design.train.n or surrogate.calibration_fraction, lower "
                "surrogate.interval_level, or set surrogate.calibration_fraction = 0")
