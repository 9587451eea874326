# Size: over 500 lines: the adaptive loop with its resumable round state, the stopping rules and the final model in one place, so every crash point is visibly handled.
"""Adaptive design: solver runs added in batches where the life answer needs them.

``adaptive_design(vehicle, out_dir)`` is the library call behind ``frog adapt`` (and the
hook of a study's design stage):

1. **Round 0** — ``initial`` scrambled-Sobol' points of the design law (the inputs'
   normals truncated at ±4σ, widened by ``spread``, as ``frog design``) plus the nominal
   case, and ``check_initial`` **check runs**: independent draws from the input law itself.
2. The acquired runs (everything but the check runs) fit the surrogate: optuna at the
   start (``trials``), then every round an ensemble of ``ensemble`` members with that
   tuned configuration (:func:`surrogate.rounds.fit_round`).  The check runs are never
   fitted: they are the conformal calibration set, drawn from the law the life engine
   samples, so the calibrated interval is exchangeable with what it certifies.
3. **Round r ≥ 1** — ``batch`` runs chosen among ``candidates`` fresh Sobol' points of the
   design law by the life-targeted acquisition (:mod:`surrogate.acquisition`: the members'
   disagreement at the governing sections × the damage weight of the S–N slope × the
   input density, diverse by weighted k-means), plus ``check`` new check runs.  Every
   round's cases are one design file run by :func:`highfidelity.runs.generate.run_design`
   (Dask, durable parts) in its own directory.
4. **Stopping** (:class:`StopRules`) after each round, the first that holds:
   ``"interval"`` — the calibrated interval of the median life at the critical section
   lies within ± ``median_life_rel_half_width`` (:func:`surrogate.rounds.median_life_interval`);
   ``"check"`` — the previous round's model met the round's **fresh** check batch with a
   critical-section error (p95) ≤ ``check_rel_error`` (:func:`surrogate.rounds.check_error`);
   ``"budget"`` — another round would exceed ``budget`` solver runs (check runs
   included).  The result says which.
5. **Final** — the union of the rounds is written as one design (``design.parquet``) and
   one dataset (``dataset/``, :func:`highfidelity.runs.merge.merge_datasets`) in the
   formats ``frog design`` and ``frog generate`` write; the design names its check runs
   (``calibration_case_ids``), so ``train-surrogate --data OUT/dataset`` calibrates on
   them.  With ``train_final`` the final model is trained here (optuna again, the full
   ensemble, the student) into ``model/``.

**Resuming.**  ``adaptive.json`` holds the settings and every round's state; it is
rewritten atomically after each step (design chosen → runs complete → model trained).  A
rerun of the same call (after a crash, Ctrl-C or ``kill -9`` of the driver) continues from
the last finished step: a round whose design exists reruns ``run_design`` on it (which
computes only the cases without a part, each exactly once), a round whose model is saved
is not retrained, and the choice of a batch is a deterministic function of the saved
model and the seed.  Settings that differ from the state's are refused, one line.

Layout of ``out_dir``::

    adaptive.json              settings, rounds, stopping, results
    rounds/NNN/design.parquet  the round's cases (batch + check runs)
    rounds/NNN/run/            run_design's parts, run.json and the round's dataset
    rounds/NNN/model/          the round's ensemble (model.json + weights)
    design.parquet, dataset/   the union (after every round)
    model/                     the final model (train_final)
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

import numpy as np

from highfidelity.inputs import INPUT_NAMES
from highfidelity.params import ParameterError, atomic_write_text, check_number

from .conformal import DEFAULT_LEVEL
from .targets import TargetSettings

__all__ = ["StopRules", "AdaptiveResult", "RoundIncomplete", "adaptive_design", "check_settings",
           "load_state", "input_law_draws", "rules_met", "stop_reason", "ADAPTIVE_FORMAT",
           "STATE_FILE", "STOP_REASONS"]

log = logging.getLogger(__name__)

ADAPTIVE_FORMAT = "frog-fatigue/adaptive/1"
STATE_FILE = "adaptive.json"
STOP_REASONS = ("interval", "check", "budget")
#: Input-law samples the median-life interval of the stopping rule is computed on.
LIFE_SAMPLES = 8192


@dataclass(frozen=True)
class StopRules:
    """The targets that end an adaptive design before its budget (None: rule off).

    median_life_rel_half_width : the calibrated interval of the median life at the
        critical section within ± this fraction (default ±5 %)
    check_rel_error : the critical-section relative error (p95) on a fresh check batch
        at most this (default 1 %)
    """

    median_life_rel_half_width: float | None = 0.05
    check_rel_error: float | None = 0.01

    def __post_init__(self) -> None:
        for name in ("median_life_rel_half_width", "check_rel_error"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, check_number(f"stop.{name}", v, 0.0, 1.0,
                                                            lo_open=True))


class RoundIncomplete(RuntimeError):
    """A round's solver runs left cases without a result (a worker lost, a timeout): not
    bad input; the same call again computes them."""


@dataclass
class AdaptiveResult:
    """What an adaptive design produced (paths inside ``out_dir``) and why it stopped."""

    out_dir: Path
    design_path: Path
    dataset_path: Path
    model_path: Path | None
    stopped_by: str
    n_runs: int
    n_check: int
    rounds: list[dict] = field(default_factory=list)
    report: dict | None = None

    def to_dict(self) -> dict:
        return {"out_dir": str(self.out_dir), "design": str(self.design_path),
                "dataset": str(self.dataset_path),
                "model": None if self.model_path is None else str(self.model_path),
                "stopped_by": self.stopped_by, "n_runs": self.n_runs, "n_check": self.n_check,
                "rounds": self.rounds, "final": self.report}


# ----------------------------------------------------------------------- the draws --
def _seeds(seed: int, r: int) -> dict[str, int]:
    """Round r's seeds (candidates, check runs, fit, k-means), children of ``seed``."""
    ss = np.random.SeedSequence([int(seed), 22, int(r)])
    return dict(zip(("candidates", "check", "fit", "select"),
                    (int(c.generate_state(1)[0]) for c in ss.spawn(4))))


def input_law_draws(vehicle, n: int, *, seed: int, law=None) -> np.ndarray:
    """n independent draws (n, 7) from the inputs' law (``law``, default the vehicle's:
    normals at its nominal values, truncated at ±4σ): a Latin hypercube of one point is
    one uniform draw in the unit cube, so n of them with independent child seeds, mapped
    by the design's own quantile map (:func:`highfidelity.runs.design.make_design`,
    spread 1), are i.i.d."""
    from highfidelity.runs.design import make_design

    out = np.empty((int(n), len(INPUT_NAMES)))
    for i, c in enumerate(np.random.SeedSequence(int(seed)).spawn(int(n))):
        df = make_design(vehicle, 1, method="lhs", seed=int(c.generate_state(1)[0]),
                         include_nominal=False, law=law)
        out[i] = df[list(INPUT_NAMES)].to_numpy()[0]
    return out


def _sobol(vehicle, n: int, *, seed: int, spread: float, nominal: bool, law) -> np.ndarray:
    from highfidelity.runs.design import make_design

    df = make_design(vehicle, n, method="sobol", seed=seed, spread=spread, include_nominal=nominal,
                     law=law)
    return df[list(INPUT_NAMES)].to_numpy()


# ----------------------------------------------------------------------- the state --
def _settings_dict(vehicle, law, initial, batch, budget, stop, seed, check_initial, check,
                   candidates, spread, ensemble, trials, cycle_floor_mpa, level, solver_settings,
                   turnout) -> dict:
    from highfidelity import __version__, solver_source_digest
    from highfidelity.vehicle.presets import vehicle_digest

    return {"vehicle": vehicle.name, "vehicle_sha256": vehicle_digest(vehicle),
            "input_law": law.to_dict(), "initial": initial, "batch": batch, "budget": budget,
            "stop": dataclasses.asdict(stop), "seed": seed, "check_initial": check_initial,
            "check": check, "candidates": candidates, "spread": spread, "ensemble": ensemble,
            "trials": trials, "cycle_floor_mpa": cycle_floor_mpa, "interval_level": level,
            "solver_version": __version__, "solver_source_sha256": solver_source_digest(),
            "solver_settings": dataclasses.asdict(solver_settings), "turnout": turnout.to_dict()}


def load_state(out_dir: str | Path) -> dict | None:
    """The adaptive run's state in ``out_dir`` (None when there is none yet)."""
    path = Path(out_dir) / STATE_FILE
    if not path.is_file():
        return None
    try:
        state = json.loads(path.read_text())
    except ValueError:
        raise ParameterError(f"{path}: not valid JSON (damaged); use a new --out") from None
    if not isinstance(state, dict) or state.get("format") != ADAPTIVE_FORMAT:
        raise ParameterError(f"{path}: not an adaptive run of this version "
                             f"(format {state.get('format') if isinstance(state, dict) else None!r})")
    return state


def _save_state(out: Path, state: dict) -> None:
    state["updated_utc"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    atomic_write_text(out / STATE_FILE, json.dumps(state, indent=2, allow_nan=False))


def _open_state(out: Path, settings: dict) -> dict:
    state = load_state(out)
    if state is None:
        if out.exists() and any(out.iterdir()):
            raise ParameterError(f"out {out}: exists and holds no {STATE_FILE}; use a new --out")
        out.mkdir(parents=True, exist_ok=True)
        state = {"format": ADAPTIVE_FORMAT, "settings": settings, "rounds": [], "status": "running",
                 "config": None, "stopped_by": None}
        _save_state(out, state)
        return state
    for key, value in settings.items():
        old = state["settings"].get(key)
        if key == "budget":
            continue  # a larger budget may continue a run that stopped on it
        if json.dumps(old, sort_keys=True) != json.dumps(value, sort_keys=True):
            raise ParameterError(f"out {out}: holds an adaptive run with a different {key} "
                                 f"({old!r}); rerun with the same settings or use a new --out")
    state["settings"]["budget"] = settings["budget"]
    return state


def _round_dir(out: Path, r: int) -> Path:
    return out / "rounds" / f"{r:03d}"


def rules_met(stop: StopRules, *, median_life_rel_half_width: float | None,
              check_rel_error_p95: float | None, n_runs: int, next_round_runs: int,
              budget: int) -> dict[str, bool]:
    """Which stopping rules hold after a round (a measure that is None — no calibration
    yet, no fresh check batch in round 0 — or a rule that is off never holds)."""
    return {"interval": (median_life_rel_half_width is not None
                         and stop.median_life_rel_half_width is not None
                         and median_life_rel_half_width <= stop.median_life_rel_half_width),
            "check": (check_rel_error_p95 is not None and stop.check_rel_error is not None
                      and check_rel_error_p95 <= stop.check_rel_error),
            "budget": n_runs + next_round_runs > budget}


def stop_reason(met: dict[str, bool]) -> str | None:
    """The first rule of :data:`STOP_REASONS` that holds (targets before the budget)."""
    return next((k for k in STOP_REASONS if met.get(k)), None)


def _reopen_if_budget_grew(state: dict) -> None:
    """A run stopped by its budget continues when called again with a larger one."""
    st = state["settings"]
    if state.get("stopped_by") != "budget" or not state["rounds"]:
        return
    n = state["rounds"][-1]["n_runs_total"]
    if n + st["batch"] + st["check"] <= st["budget"]:
        log.info("adaptive: budget raised to %d: continuing after round %d", st["budget"],
                 len(state["rounds"]) - 1)
        state.update(status="running", stopped_by=None, final=None)


# ------------------------------------------------------------------------ the loop --
def check_settings(*, initial: int = 64, batch: int = 32, budget: int = 256, seed: int = 0,
                   check_initial: int = 16, check: int = 8, candidates: int = 8192,
                   spread: float = 1.5, ensemble: int = 4, trials: int = 12,
                   final_ensemble: int = 5, interval_level: float = DEFAULT_LEVEL,
                   cycle_floor_mpa: float = 1.0, where: str = "adaptive") -> dict[str, Any]:
    """The adaptive design's settings checked (one line naming ``where.KEY`` — or, with
    ``where="--"``, the command line's ``--key`` — and the allowed range) and normalised (ints, floats): what :func:`adaptive_design` runs with,
    and what a study checks its ``[design.rounds]`` table with before anything runs."""
    from .pipeline import MIN_TRAIN_CASES

    def name(key):  # where="--": the command line's flags (--check-initial)
        return f"--{key.replace('_', '-')}" if where == "--" else f"{where}.{key}"

    def num(key, v, lo, hi, integer=True):
        out = check_number(name(key), v, lo, hi, integer=integer)
        return int(out) if integer else float(out)

    out = {"initial": num("initial", initial, MIN_TRAIN_CASES, 100_000),
           "batch": num("batch", batch, 1, 100_000),
           "check_initial": num("check_initial", check_initial, 1, 100_000),
           "check": num("check", check, 0, 100_000),
           "candidates": num("candidates", candidates, 1, 10_000_000),
           "spread": num("spread", spread, 1.0, 4.0, integer=False),
           "ensemble": num("ensemble", ensemble, 2, 64),
           "final_ensemble": num("final_ensemble", final_ensemble, 1, 64),
           "trials": num("trials", trials, 0, 10_000),
           "seed": num("seed", seed, 0, 2 ** 63 - 1),
           "interval_level": num("interval_level", interval_level, 0.5, 0.999, integer=False),
           "cycle_floor_mpa": num("cycle_floor_mpa", cycle_floor_mpa, 0.0, 10.0, integer=False)}
    level = out["interval_level"]
    need = next(n for n in range(1, 10_000) if np.ceil((n + 1) * level) <= n)
    if out["check_initial"] < need:
        raise ParameterError(f"{name('check_initial')}: {out['check_initial']} check runs cannot "
                             f"calibrate a {100 * level:g} % interval; need at least {need}")
    first = out["initial"] + 1 + out["check_initial"]
    out["budget"] = num("budget", budget, first, 10_000_000)
    if out["candidates"] < out["batch"]:
        raise ParameterError(f"{name('candidates')}: {out['candidates']} candidates cannot give a "
                             f"batch of {out['batch']}; need at least as many as the batch")
    return out


def adaptive_design(vehicle, out_dir: str | Path, *, law=None, initial: int = 64, batch: int = 32,
                    budget: int = 256, stop: StopRules | None = None, seed: int = 0,
                    check_initial: int = 16, check: int = 8, candidates: int = 8192,
                    spread: float = 1.5, ensemble: int = 4, trials: int = 12,
                    final_ensemble: int = 5, train_final: bool = True, test=None,
                    distill_samples: int | None = 16384, interval_level: float = DEFAULT_LEVEL,
                    targets: TargetSettings | None = None, scheduler: str | None = None,
                    workers: int | None = None, settings=None, turnout=None,
                    cycle_floor_mpa: float = 1.0, config=None,
                    progress: Callable[[dict], Any] | None = None, bars: bool = False,
                    command: str | None = None, where: str = "adaptive") -> AdaptiveResult:
    # Long: the checks of every setting before anything is written, then the round loop's three steps and the final model.
    """Run an adaptive design for ``vehicle`` into ``out_dir`` (module notes); resumable.

    Parameters
    ----------
    vehicle : a preset (``crh2``, ``c70``, ``c70-empty``), an alias, a vehicle TOML file or
        a :class:`highfidelity.vehicle.model.Vehicle`; every design, dataset and model
        written records its name, ``vehicle_sha256`` and definition
    law : :class:`highfidelity.inputs.InputLaw` of the inputs (means = the vehicle's
        nominal values; default: the source study's CoVs and ±4 σ), as ``frog design``
        takes it: round 0, the candidates, the check runs and the stopping rule's life
        samples are drawn from it, and the designs, dataset and models record it
    out_dir : the run's directory (created; a rerun of the same call resumes there)
    initial, batch : Sobol' points of round 0 (plus the nominal case), runs acquired per round
    budget : most solver runs in all (check runs included)
    stop : the targets (:class:`StopRules`; default ±5 % median-life interval, 1 % check error)
    seed : seeds every draw (designs, candidates, check runs, fits, tuning, k-means)
    check_initial, check : check runs (draws from the input law, never fitted) in round 0
        and in every later round
    candidates : Sobol' candidates of the design law per round
    spread : the design law's widening of the inputs' normals (round 0 and candidates)
    ensemble, trials : members of a round's ensemble; optuna trials at the start and at
        the end
    final_ensemble, train_final, test, distill_samples : the final model's members, whether
        to train it here, its held-out test dataset (path or Dataset; default: the check
        runs, whose errors are then held out but whose coverage is the calibration's own)
        and its student's inputs
    interval_level : nominal coverage of the calibrated interval
    targets : life parameters of the equivalent-stress target and of the damage weight
    scheduler, workers, settings, turnout, cycle_floor_mpa : as
        :func:`highfidelity.runs.generate.run_design` (without a scheduler one local cluster
        serves every round, so its workers keep their built solvers)
    config : :class:`surrogate.train.TrainConfig` the tuning starts from (with
        ``trials = 0``: the configuration used)
    progress : ``progress(event)`` is told every step (a dict: ``round``, ``stage``, …)
    bars : draw run_design's progress bars on stderr
    command : recorded in the datasets' manifests
    where : what a refused setting is named after (:func:`check_settings`: ``adaptive.KEY``,
        or ``"--"`` for ``frog adapt``'s options, ``--check-initial``)

    Returns
    -------
    AdaptiveResult
    """
    from highfidelity.geometry.turnout import Turnout
    from highfidelity.runs.design import input_law_for
    from highfidelity.solver.runner import SolverSettings
    from highfidelity.vehicle.presets import resolve_vehicle

    vehicle = resolve_vehicle(vehicle)  # an unknown vehicle: one line, nothing written
    law = input_law_for(vehicle, law)
    mean, sd = law.moments()
    c = check_settings(initial=initial, batch=batch, budget=budget, seed=seed,
                       check_initial=check_initial, check=check, candidates=candidates,
                       spread=spread, ensemble=ensemble, trials=trials,
                       final_ensemble=final_ensemble, interval_level=interval_level,
                       cycle_floor_mpa=cycle_floor_mpa, where=where)
    initial, batch, budget, seed = c["initial"], c["batch"], c["budget"], c["seed"]
    check_initial, check, candidates, spread = c["check_initial"], c["check"], c["candidates"], c["spread"]
    ensemble, trials, final_ensemble = c["ensemble"], c["trials"], c["final_ensemble"]
    level, cycle_floor_mpa = c["interval_level"], c["cycle_floor_mpa"]
    stop = stop or StopRules()
    targets = targets or TargetSettings()
    settings = SolverSettings() if settings is None else settings
    turnout = Turnout.default() if turnout is None else turnout
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"out {out}: exists and is not a directory")
    from .train import TrainConfig

    config = config or TrainConfig()
    sd_ = _settings_dict(vehicle, law, initial, batch, budget, stop, seed, check_initial, check,
                         candidates, spread, ensemble, trials, cycle_floor_mpa, level, settings,
                         turnout)
    sd_["train_config"] = config.to_dict()
    state = _open_state(out, sd_)
    _reopen_if_budget_grew(state)
    tell = progress if progress is not None else (lambda event: None)
    with contextlib.ExitStack() as stack:
        ctx = _Context(vehicle, law, out, state, mean, sd, targets, settings, turnout, scheduler,
                       workers, cycle_floor_mpa, bars,
                       command or f"frog adapt --vehicle {vehicle.name}", tell, stack)
        _rounds(ctx, stop)
    if train_final and state.get("final") is None:
        tell({"round": None, "stage": "final"})
        _final(ctx, test=test, trials=trials, ensemble=final_ensemble,
               distill_samples=distill_samples, level=level, seed=seed)
    state["status"] = "done"
    _save_state(out, state)
    last = state["rounds"][-1]
    return AdaptiveResult(out, out / "design.parquet", out / "dataset",
                          (out / "model") if state.get("final") else None, state["stopped_by"],
                          int(last["n_runs_total"]), int(last["n_check_total"]),
                          [dict(rs) for rs in state["rounds"]], state.get("final"))


def _rounds(ctx: "_Context", stop: StopRules) -> None:
    """Select → run → train, round after round, until a rule stops the design."""
    state, tell = ctx.state, ctx.tell
    while state["status"] == "running":
        r = sum(1 for rs in state["rounds"] if rs["status"] == "trained")
        if r == len(state["rounds"]):
            tell({"round": r, "stage": "select"})
            _select(ctx, r)
        rs = state["rounds"][r]
        if rs["status"] == "selected":
            tell({"round": r, "stage": "generate", "n_cases": rs["n_cases"]})
            _run(ctx, r)
        if rs["status"] == "ran":
            tell({"round": r, "stage": "train"})
            _train(ctx, r, stop)
            tell({"round": r, "stage": "trained", **{k: rs.get(k) for k in (
                "n_runs_total", "check_rel_error_p95", "median_life_rel_half_width")},
                  "stopped_by": state.get("stopped_by")})


@dataclass
class _Context:
    vehicle: Any                      # highfidelity.vehicle.model.Vehicle
    law: Any                          # highfidelity.inputs.InputLaw
    out: Path
    state: dict
    mean: np.ndarray
    sd: np.ndarray
    targets: TargetSettings
    settings: Any
    turnout: Any
    scheduler: str | None
    workers: int | None
    cycle_floor_mpa: float
    bars: bool
    command: str
    tell: Callable[[dict], Any]
    stack: Any = None

    def scheduler_address(self) -> str:
        """The given scheduler, or one local cluster for all rounds (started on first use)."""
        if self.scheduler is None:
            from highfidelity.runs.generate import open_client

            client, _k, _desc = self.stack.enter_context(open_client(None, self.workers))
            self.scheduler = client.scheduler.address
            self.workers = None
        return self.scheduler


def _select(ctx: _Context, r: int) -> None:
    """Choose round r's cases and write its design file (step 1 of a round)."""
    import pandas as pd

    from highfidelity.runs.design import save_design

    st = ctx.state["settings"]
    seeds = _seeds(st["seed"], r)
    info: dict[str, Any] = {}
    if r == 0:
        x_new = _sobol(ctx.vehicle, st["initial"], seed=seeds["candidates"], spread=st["spread"],
                       nominal=True, law=ctx.law)
        n_check = st["check_initial"]
    else:
        model, ns = _round_model(ctx, r - 1)
        cand = _sobol(ctx.vehicle, st["candidates"], seed=seeds["candidates"], spread=st["spread"],
                      nominal=False, law=ctx.law)
        from .rounds import propose

        picked, info = propose(model, cand, ns, mean=ctx.mean, sd=ctx.sd, spread=st["spread"],
                               batch=st["batch"], seed=seeds["select"], targets=ctx.targets,
                               truncation_sigma=ctx.law.truncation_sigma)
        x_new = cand[picked]
        n_check = st["check"]
    x_check = input_law_draws(ctx.vehicle, n_check, seed=seeds["check"], law=ctx.law) if n_check else \
        np.empty((0, len(INPUT_NAMES)))
    start = ctx.state["rounds"][-1]["next_case_id"] if ctx.state["rounds"] else 0
    x = np.vstack([x_new, x_check])
    ids = np.arange(start, start + x.shape[0], dtype=np.int64)
    check_ids = [int(i) for i in ids[x_new.shape[0]:]]
    df = pd.DataFrame(x, columns=list(INPUT_NAMES))
    df.insert(0, "case_id", ids)
    d = _round_dir(ctx.out, r)
    d.mkdir(parents=True, exist_ok=True)
    from highfidelity import __version__
    from highfidelity.runs.design import vehicle_meta

    save_design(df, d / "design.parquet", {
        "vehicle": ctx.vehicle.name, "sigma": ctx.law.truncation_sigma, "method": "adaptive round",
        "round": r, "n": int(len(df)), "seed": st["seed"], "spread": st["spread"],
        "include_nominal": r == 0, "check_case_ids": check_ids, "solver_version": __version__,
        **vehicle_meta(ctx.vehicle, ctx.law)})
    ctx.state["rounds"].append({"round": r, "status": "selected", "n_cases": int(len(df)),
                                "n_acquired": int(x_new.shape[0]), "check_case_ids": check_ids,
                                "first_case_id": int(start), "next_case_id": int(ids[-1] + 1),
                                "acquisition": info})
    _save_state(ctx.out, ctx.state)


def _run(ctx: _Context, r: int) -> None:
    """Run round r's cases on the solver, then write the union (step 2 of a round)."""
    from highfidelity.runs.generate import run_design

    d = _round_dir(ctx.out, r)
    summary = run_design(d / "design.parquet", d / "run", scheduler=ctx.scheduler_address(),
                         settings=ctx.settings, turnout=ctx.turnout,
                         progress=ctx.bars, cycle_floor_mpa=ctx.cycle_floor_mpa,
                         command=f"{ctx.command} (round {r})")
    if not summary["complete"]:
        reasons = "; ".join(e["reason"] for e in summary["errors"][:2])
        raise RoundIncomplete(f"adaptive: round {r}: {summary.get('n_missing')} case(s) got no "
                             f"result ({reasons}); rerun the same command to compute them")
    rs = ctx.state["rounds"][r]
    rs.update(status="ran", n_ok=int(summary["n_ok"]), n_failed=int(summary["n_failed"]))
    _write_union(ctx, r)
    _save_state(ctx.out, ctx.state)


def _write_union(ctx: _Context, r: int) -> None:
    """``design.parquet`` and ``dataset/`` of rounds 0 … r."""
    import pandas as pd

    from highfidelity import __version__
    from highfidelity.runs.design import load_design, save_design, vehicle_meta
    from highfidelity.runs.merge import merge_datasets

    st = ctx.state["settings"]
    frames = [load_design(_round_dir(ctx.out, k) / "design.parquet")[0] for k in range(r + 1)]
    df = pd.concat(frames, ignore_index=True)
    check_ids = [i for rs in ctx.state["rounds"][:r + 1] for i in rs["check_case_ids"]]
    meta = {"vehicle": ctx.vehicle.name, "sigma": ctx.law.truncation_sigma, "method": "adaptive",
            "n": int(len(df)), "seed": st["seed"], "spread": st["spread"], "include_nominal": True,
            "rounds": r + 1, "calibration_case_ids": check_ids,
            "calibration": "check runs: independent draws from the input law, never fitted",
            "adaptive": {k: st[k] for k in ("initial", "batch", "check_initial", "check",
                                             "candidates", "ensemble", "budget", "stop")},
            "solver_version": __version__, **vehicle_meta(ctx.vehicle, ctx.law)}
    save_design(df, ctx.out / "design.parquet", meta)
    merge_datasets([_round_dir(ctx.out, k) / "run" for k in range(r + 1)],
                   ctx.out / "design.parquet", ctx.out / "dataset",
                   command=f"{ctx.command} (union of rounds 0-{r})")


def _round_model(ctx: _Context, r: int):
    from .model_io import load_model
    from .rounds import RoundModel

    m = load_model(_round_dir(ctx.out, r) / "model")
    return RoundModel.from_surrogate(m), m.n_sections


def _train(ctx: _Context, r: int, stop: StopRules) -> None:
    # Long: the round's fit, its two stopping measures and the stop decision, with the state written once at the end.
    """Fit round r's ensemble, measure the stopping rules, decide (step 3 of a round)."""
    from highfidelity.runs.dataset import load_dataset
    from highfidelity.runs.design import make_design

    from .model_io import save_model
    from .rounds import check_error, fit_round, median_life_interval, tune_config
    from .targets import build_targets
    from .train import TrainConfig

    st = ctx.state["settings"]
    rs = ctx.state["rounds"][r]
    ds = load_dataset(ctx.out / "dataset")
    ns = ds.sections_m.size
    y = build_targets(ds, ctx.targets)
    check_all = np.asarray([i for k in ctx.state["rounds"][:r + 1] for i in k["check_case_ids"]],
                           dtype=np.int64)
    is_cal = np.isin(ds.case_ids, check_all)
    fit = np.flatnonzero(~is_cal)
    cal = np.flatnonzero(is_cal)
    t0 = time.perf_counter()
    ce = None
    if r > 0:
        fresh = np.flatnonzero(np.isin(ds.case_ids, rs["check_case_ids"]))
        if fresh.size:
            prev, _ = _round_model(ctx, r - 1)
            ce = check_error(prev, ds.inputs[fresh], ds.peak_stress_mpa[fresh])
    if ctx.state.get("config") is None:
        cfg, tuning = tune_config(ds.inputs[fit], y[fit], trials=st["trials"],
                                  seed=_seeds(st["seed"], 0)["fit"],
                                  base=TrainConfig(**st["train_config"]))
        ctx.state["config"] = cfg.to_dict()
        ctx.state["tuning"] = tuning
    cfg = TrainConfig(**ctx.state["config"])
    model = fit_round(ds.inputs[fit], y[fit], cfg, k=st["ensemble"], seed=_seeds(st["seed"], r)["fit"])
    iv = None
    try:
        model.calibrate(ds.inputs[cal], y[cal], level=st["interval_level"])
    except ParameterError as exc:  # too few check runs left (failed cases): no interval rule
        log.warning("adaptive: round %d is not calibrated (%s)", r, exc)
    if model.calibration is not None:
        x_life = make_design(ctx.vehicle, LIFE_SAMPLES, method="lhs", seed=st["seed"],
                             include_nominal=False, law=ctx.law)[list(INPUT_NAMES)].to_numpy()
        iv = median_life_interval(model, x_life, ns, targets=ctx.targets)
    save_model(model.to_surrogate(vehicle=ctx.vehicle.name, vehicle_sha256=ds.vehicle_sha256,
                                  input_law=ds.manifest["input_law"], sections_m=ds.sections_m,
                                  targets=ctx.targets, x_fit=ds.inputs[fit],
                                  extra={"adaptive_round": r, "n_fit": int(fit.size),
                                         "n_calibration": int(cal.size)}),
               _round_dir(ctx.out, r) / "model")
    n_total = sum(k["n_cases"] for k in ctx.state["rounds"][:r + 1])
    rs.update(status="trained", n_runs_total=int(n_total), n_fit=int(fit.size),
              n_check_total=int(check_all.size), train_s=round(time.perf_counter() - t0, 2),
              check_rel_error_p95=None if ce is None else ce["rel_error_p95"],
              check_rel_error_max=None if ce is None else ce["rel_error_max"],
              check_critical_section_m=None if ce is None else float(ds.sections_m[ce["critical_section"]]),
              median_life_rel_half_width=None if iv is None else iv["rel_half_width"],
              median_life_interval=iv)
    met = rules_met(stop, median_life_rel_half_width=None if iv is None else iv["rel_half_width"],
                    check_rel_error_p95=None if ce is None else ce["rel_error_p95"],
                    n_runs=n_total, next_round_runs=st["batch"] + st["check"], budget=st["budget"])
    rs["rules_met"] = met
    reason = stop_reason(met)
    if reason is not None:
        ctx.state.update(status="stopped", stopped_by=reason)
        log.info("adaptive %s: stopped after round %d (%d runs) by %s", ctx.vehicle.name, r,
                 n_total, reason)
    _save_state(ctx.out, ctx.state)


def _final(ctx: _Context, *, test, trials: int, ensemble: int, distill_samples, level: float,
           seed: int) -> None:
    """The final model on the union: optuna again, the full ensemble, the student."""
    from highfidelity.runs.dataset import atomic_write_text as write_text
    from highfidelity.runs.dataset import load_dataset
    from highfidelity.runs.merge import subset_dataset

    from .model_io import save_model
    from .pipeline import designated_calibration, train_surrogate
    from .plots import plot_training

    ds = load_dataset(ctx.out / "dataset")
    cal_ids = designated_calibration(ds)
    if test is None:
        test_ds = subset_dataset(ds, cal_ids, name="the adaptive design's check runs")
        note = ("the check runs (never fitted: their errors are held-out errors; they are also the "
                "calibration runs, so the coverage measured on them is the calibration's own)")
    else:
        test_ds = test if not isinstance(test, (str, Path)) else load_dataset(test)
        note = str(getattr(test_ds, "path", test))
    res = train_surrogate(ds, test_ds, trials=trials, ensemble=ensemble, seed=seed,
                          targets=ctx.targets, baselines=False, learning_curve=False,
                          interval_level=level, distill_samples=distill_samples,
                          calibration_ids=cal_ids)
    res.report["test_source"] = note
    if res.report.get("interval"):
        res.report["interval"]["measured_on"] = note
    res.model.metadata["adaptive"] = {"stopped_by": ctx.state["stopped_by"],
                                      "rounds": len(ctx.state["rounds"]),
                                      "n_runs": ctx.state["rounds"][-1]["n_runs_total"]}
    model_dir = ctx.out / "model"
    save_model(res.model, model_dir)
    report = {"format": "frog-fatigue/train-surrogate/1", **res.report, "model_dir": str(model_dir)}
    report["figures"] = plot_training(res, model_dir)
    write_text(model_dir / "report.json", json.dumps(report, indent=2, allow_nan=False))
    ctx.state["final"] = {k: res.report.get(k) for k in (
        "n_train", "n_test", "n_calibration", "critical_section_m", "critical_rel_error_p95",
        "critical_rel_error_max", "r2_mean", "rmse_mpa", "train_s", "test_source")}
    ctx.state["final"]["model_dir"] = str(model_dir)
    _save_state(ctx.out, ctx.state)
