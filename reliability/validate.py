"""Spot checks of the surrogate against the full solver: what ``frog validate`` answers.

For each vehicle, N cases are drawn (:func:`spot_check_cases`), run through the
high-fidelity solver on Dask exactly as ``frog generate`` runs a design
(:func:`highfidelity.runs.generate.run_design` on a design written with
:func:`highfidelity.runs.design.save_design`, loaded back with
:func:`highfidelity.runs.dataset.load_dataset`), and compared with the surrogate
(:func:`compare`).  The verdict is against declared :class:`Tolerances`.

The spot-check cases (seeded, independent of the model)
-------------------------------------------------------
* case 0 — the **nominal** case (every input at its mean);
* ``N − 1 − N//2`` **tail** cases — one input exactly at ±3 standard deviations, the
  other six drawn from their distributions.  The input is taken in a seeded random order
  and the sign alternates, so 14 tail cases visit every input at both +3σ and −3σ.  3σ
  is beyond the 99.87th percentile of each input and inside the ±4σ range the shipped
  training designs cover, i.e. where the 99.9 / 99.99 % answers come from but where the
  network should still interpolate;
* ``N//2`` **random** cases drawn from the input distribution (truncated normals,
  Monte Carlo), as the life engine samples them.

Definitions (``frog validate`` states them in its JSON)
-------------------------------------------------------
Let ``S_ij`` be the solver's peak rail-bottom stress of case i at section j and ``P_ij``
the surrogate's (ensemble mean).

* **Relative stress error** ``e_ij = |P_ij − S_ij| / max(max_j S_ij, 1 MPa)`` — every
  section's error relative to the case's highest peak (the critical section's).  A plain
  per-section ratio blows up at the point-rail tip, which carries almost no stress, and
  says nothing about life; normalised by the peak, the error bounds the life error of
  *every* section: ``|Δ lg N_j| = (k/b) |ΔS_j| ≤ (k/b) e_ij max_j S_ij``.
  ``stress_rel_error_p95`` / ``_max`` are the 95th percentile and the maximum over all
  cases and sections.
* **Critical-section stress error** ``(max_j P_ij − max_j S_ij) / max_j S_ij`` — each
  model at its own critical section, so a wrong location of the weakest section counts.
* **Error at the solver's critical section** ``(P_ij* − S_ij*) / max_j S_ij`` with j* the
  solver's critical section.  A case whose surrogate puts the critical section elsewhere
  (``surrogate_critical_section_m`` ≠ ``solver_critical_section_m``) *and* is off there by
  more than the stress tolerance (``stress_rel_error_p95``: a typical error) has
  misplaced the weakest section: it counts in ``critical_location_failures``, and one such
  case fails the verdict.  Two sections whose peaks lie within the tolerance are the same
  answer for life, so a different location alone does not fail.
* **Life error** ``lg L(max_j P_ij) − lg L(max_j S_ij)`` in decades, with ``L`` the life
  in passages of the peak cycle definition (:func:`reliability.sn.life_passages`, each
  passage counted ``cycles_per_passage`` times at the section's peak stress), per survival
  level.  The three P–S–N curves share the slope b, so the error is the same at 99, 99.9
  and 99.99 % (it is still reported per level).  ``life_log10_error_max`` is the maximum
  of its absolute value.
* **Interval coverage** — the fraction of cases whose solver peak at the solver's critical
  section lies inside the surrogate's calibrated predictive interval (default 90 %,
  :mod:`surrogate.conformal`; and over all sections); reported, not part of the verdict
  (8 cases per vehicle resolve a coverage only to ±10 points).
* **Coverage** — the fraction of cases whose solver peak at the solver's critical section
  lies inside the ensemble members' [min, max] there (and, reported alongside, over all
  sections).  With K exchangeable members even a perfect ensemble covers the truth with
  probability (K − 1)/(K + 1) (67 % for K = 5), so coverage is reported but is not part
  of the default verdict (``coverage_min = 0``: then it is no entry of ``checks`` and the
  text answer prints it as information, beside the calibrated interval's coverage);
  ``--coverage-min`` above 0 makes it a check.

  Neither coverage is gated against a binomial bound (e.g. the 5 % quantile of
  Binomial(n, 0.9) for the calibrated interval: 6 of 8): the interval is calibrated on
  runs drawn like the training design, while ``N − 1 − N//2`` of the N spot checks put an
  input at ±3σ on purpose, so the checks are not the exchangeable draws such a bound
  assumes, and 8 cases would resolve it only to ±10 points.
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping, Sequence

from highfidelity.params import ParameterError, check_number, did_you_mean, output_directory
from highfidelity.vehicle.model import VEHICLE_NAMES

from .sn import LifeSettings
from .validation.cases import _complete_dataset, _run_key, run_spot_checks, spot_check_cases
from .validation.figures import plot_errors_along_rail, plot_parity
from .validation.metrics import compare
from .validation.tolerances import (DEFAULT_OUT, DEFAULT_SPOT_CHECKS, RUNS_DIR, STRESS_FLOOR_MPA,
                                    TAIL_SIGMA, VALIDATION_FILE, VALIDATION_FORMAT, Tolerances)

log = logging.getLogger(__name__)

__all__ = [
    "Tolerances", "VALIDATION_FORMAT", "TAIL_SIGMA", "STRESS_FLOOR_MPA", "DEFAULT_SPOT_CHECKS",
    "DEFAULT_OUT", "RUNS_DIR", "VALIDATION_FILE",
    "spot_check_cases", "run_spot_checks", "compare", "validate", "plot_parity",
    "plot_errors_along_rail", "summarize", "model_dirs", "model_info",
]


def _relative_to(path: str | Path, base: Path) -> str:
    """``path`` relative to ``base`` (POSIX separators) where it lies inside it, else as
    given: validation.json names its figures and runs relative to its own directory."""
    try:
        return Path(path).resolve().relative_to(Path(base).resolve()).as_posix()
    except ValueError:
        return str(path)


def _vehicles(vehicle: str) -> tuple[str, ...]:
    """The labels validated: ``both`` (or ``mix``) the two shipped vehicles (``passenger``,
    ``freight``), else the one vehicle given (a preset or alias as given, a file by its
    vehicle's name; :func:`_definitions` resolves them)."""
    return tuple(_definitions(vehicle))


def _definitions(vehicle: str) -> dict[str, Any]:
    """{label: Vehicle} of a ``--vehicle`` value (see :func:`_vehicles`)."""
    from highfidelity.vehicle.presets import (PRESET_NAMES, VEHICLE_ALIASES, given_label,
                                              resolve_vehicle)

    if vehicle in ("both", "mix"):
        return {v: resolve_vehicle(v) for v in VEHICLE_NAMES}
    try:
        d = resolve_vehicle(vehicle)
    except ParameterError:
        choices = (*PRESET_NAMES, *VEHICLE_ALIASES, "both")
        raise ParameterError(f"--vehicle: unknown vehicle {vehicle!r}{did_you_mean(vehicle, choices)}; "
                             "allowed: both (passenger and freight), a preset, an alias or a "
                             "vehicle TOML file") from None
    return {given_label(vehicle) or d.name: d}


@contextlib.contextmanager
def _cluster(scheduler: str | None, workers: int | None, needed: bool):
    """The scheduler address to run on: the given one, or a local cluster started once
    for all vehicles (``generate``'s own cluster set-up), or None when nothing is run."""
    if scheduler is not None:
        if workers is not None:
            raise ParameterError("workers: give --workers only without --scheduler "
                                 "(an existing cluster has its own workers)")
        yield scheduler
        return
    if workers is not None:
        check_number("workers", workers, 1, 4096, integer=True)
    if not needed:
        yield None
        return
    from highfidelity.runs.generate import open_client

    with open_client(None, workers) as (client, _k, _desc):
        yield client.scheduler.address


def model_dirs(vehicles: Sequence[str], model_dir: str | Path | None,
               definitions: Mapping[str, Any] | None = None) -> dict[str, Path]:
    """Where each vehicle's surrogate is read from (as :func:`reliability.life.load_models`)."""
    from surrogate.shipped import model_dir_of

    return {v: model_dir_of((definitions or {}).get(v, v), model_dir) for v in vehicles}


def model_info(model, path: str | Path | None = None) -> dict[str, Any]:
    """What identifies a surrogate: path, vehicle, creation, weights and dataset checksums."""
    meta = getattr(model, "metadata", {}) or {}
    ds = meta.get("datasets", {}) if isinstance(meta.get("datasets"), dict) else {}
    return {
        "path": "" if path is None else str(path),
        "vehicle": meta.get("vehicle"),
        "vehicle_sha256": meta.get("vehicle_sha256"),
        "created_utc": meta.get("created_utc"),
        "weights_sha256": meta.get("weights_sha256"),
        "members": int(getattr(model, "n_members", 0) or 0),
        "datasets_sha256": {k: v.get("sha256") for k, v in ds.items() if isinstance(v, dict)},
    }


def summarize(results: Mapping[str, Mapping[str, Any]], *, tolerances: Tolerances | None = None,
              life_settings: LifeSettings | None = None, seed: int | None = None,
              spot_checks_per_vehicle: int | None = None, settings=None) -> dict[str, Any]:
    """The ``validation.json`` document for per-vehicle :func:`compare` results.

    Top level: the worst vehicle's ``stress_rel_error_p95``, ``stress_rel_error_max`` and
    ``life_log10_error_max``; ``coverage`` over all cases; ``passed`` when every vehicle
    passed; the tolerances, the scheme of the cases, the definitions and the settings.
    """
    from highfidelity import __version__

    tol = tolerances or Tolerances()
    st = (life_settings or LifeSettings()).replace(cycle_definition="peak", amplitude="peak")
    if not results:
        raise ParameterError("validate: no vehicle was validated")
    n_tot = sum(r["spot_checks"] for r in results.values())
    coverage = sum(r["coverage"] * r["spot_checks"] for r in results.values()) / max(n_tot, 1)
    cal = [r for r in results.values() if r.get("interval_coverage") is not None]
    levels = {r.get("interval_level") for r in cal}
    interval_coverage = (sum(r["interval_coverage"] * r["spot_checks"] for r in cal)
                         / sum(r["spot_checks"] for r in cal)
                         if cal and len(cal) == len(results) and len(levels) == 1 else None)
    return {
        "format": VALIDATION_FORMAT,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "vehicles_validated": list(results),
        "spot_checks": int(n_tot),
        "spot_checks_per_vehicle": spot_checks_per_vehicle,
        "stress_rel_error_p95": max(r["stress_rel_error_p95"] for r in results.values()),
        "stress_rel_error_max": max(r["stress_rel_error_max"] for r in results.values()),
        "life_log10_error_max": max(r["life_log10_error_max"] for r in results.values()),
        "coverage": float(coverage),
        "interval_level": levels.pop() if interval_coverage is not None else None,
        "interval_coverage": interval_coverage,
        "passed": all(r["passed"] for r in results.values()),
        "tolerances": tol.to_dict(),
        "seed": seed,
        "scheme": (f"Per vehicle: case 0 at the nominal inputs; then tail cases, each with one "
                   f"input at ±{TAIL_SIGMA:g} sd (the inputs in a seeded order, the sign "
                   "alternating) and the other six drawn from their distributions; the last "
                   "half of the cases drawn from the input distribution (Monte Carlo)"),
        "definitions": {
            "stress_rel_error": f"|surrogate - solver| / max(case's solver peak over the sections, "
                                f"{STRESS_FLOOR_MPA:g} MPa), per case and section; p95 and max over all",
            "life_log10_error": "lg life(surrogate's max peak) - lg life(solver's max peak), "
                                "peak cycle definition, decades (same at every survival level)",
            "coverage": "fraction of cases whose solver peak at its critical section lies inside "
                        "the ensemble members' [min, max]; reported, a check of the verdict "
                        "only with coverage_min > 0",
            "error_at_solver_critical_rel": "(surrogate - solver) at the solver's critical section "
                                            "/ the case's solver peak",
            "critical_location_failures": "cases whose surrogate puts the critical section "
                                          "elsewhere than the solver and is off at the solver's "
                                          "by more than the stress_rel_error_p95 tolerance; any "
                                          "such case fails",
            "interval_coverage": "fraction of cases whose solver peak at its critical section lies "
                                 "inside the surrogate's calibrated predictive interval at "
                                 "interval_level (split-conformal, fitted at training time on "
                                 "runs held out from every member); null for uncalibrated "
                                 "models; reported, not part of the verdict",
            "top_level": "errors: the worst vehicle's; coverage: over all cases; passed: every "
                         "vehicle passed",
        },
        "life_settings": st.to_dict(),
        "solver_settings": None if settings is None else dataclasses.asdict(settings),
        "solver_version": __version__,
        "figures": {},
        "vehicles": dict(results),
    }


def validate(vehicle: str = "both", *, model_dir: str | Path | None = None,
             spot_checks: int = DEFAULT_SPOT_CHECKS, seed: int = 0,
             scheduler: str | None = None, workers: int | None = None,
             out: str | Path = DEFAULT_OUT, tolerances: Tolerances | None = None,
             life_settings: LifeSettings | None = None, settings=None,
             progress: bool = False, models: Mapping[str, Any] | None = None,
             figures: bool = True, turnout=None, definition=None) -> dict[str, Any]:
    # Long: the verdict's pipeline per vehicle: cases, solver runs, comparison, figures, summary.
    """Spot-check the surrogate(s) against the solver; writes ``out/validation.json``.

    Parameters
    ----------
    vehicle : "both" (passenger and freight: the shipped crh2 and c70), or one vehicle: a
        preset, an alias or a vehicle TOML file
    model_dir : a directory with one model directory per vehicle (``passenger/`` and
        ``freight/`` serve crh2 and c70), or one model's directory for a single vehicle
        (default: the shipped models, package data ``surrogate/models``)
    spot_checks : cases per vehicle (scheme: module docstring)
    seed : seed of the cases
    scheduler, workers : an existing Dask scheduler, or the local cluster's processes
    out : output directory: ``validation.json``, ``runs/`` (the solver runs) and figures
    tolerances : :class:`Tolerances` of the verdict
    life_settings : S–N/Goodman settings of the life error (peak definition)
    settings : :class:`highfidelity.solver.runner.SolverSettings` (default: production — the
        ones the shipped surrogates were trained on)
    progress : draw the Dask runs' progress bars on stderr
    models : per vehicle (label or name) a loaded surrogate or its model directory
        (instead of ``model_dir``); each must have been trained for that vehicle definition
    turnout : :class:`highfidelity.geometry.turnout.Turnout` of the solver runs (default:
        ``Turnout.default()``, the shipped surrogates')
    definition : the Vehicle of a single ``vehicle`` label that names no preset or file
        (a study's vehicle)
    figures : write the parity and error figures

    Returns
    -------
    dict
        Top level: ``spot_checks`` (cases compared, all vehicles), ``stress_rel_error_p95``,
        ``stress_rel_error_max``, ``life_log10_error_max`` (the worst vehicle's),
        ``coverage`` (over all cases), ``passed`` (every vehicle passed); per vehicle the
        full :func:`compare` result (its ``runs_dir`` relative to ``out``); the tolerances,
        definitions and settings; ``figures`` (names relative to ``out``) and
        ``validation_file`` (the path written).
    """
    from highfidelity.solver.runner import SolverSettings

    from highfidelity.vehicle.presets import vehicle_digest

    from .life import _load_models

    t0 = time.perf_counter()
    defs = {vehicle: definition} if definition is not None else _definitions(vehicle)
    vehicles = tuple(defs)
    seed = int(check_number("--seed", seed, 0, 2 ** 63 - 1, integer=True))
    tol = tolerances or Tolerances()
    st = (life_settings or LifeSettings()).replace(cycle_definition="peak", amplitude="peak")
    settings = settings if settings is not None else SolverSettings()
    loaded = _load_models(vehicles, model_dir, models, defs)
    dirs = {v: d for v, (_, d) in loaded.items()}
    models = {v: m for v, (m, _) in loaded.items()}
    out = output_directory(out, "--out", make=False)  # a bad --out refused before the runs
    runs = out / RUNS_DIR
    cases = {v: spot_check_cases(defs[v], spot_checks, seed=seed,
                                 law=getattr(models[v], "input_law", None)) for v in vehicles}
    needed = any(_complete_dataset(runs / _run_key(v, cases[v], settings, vehicle_digest(defs[v]),
                                                   turnout), len(cases[v])) is None for v in vehicles)
    results: dict[str, Any] = {}
    run_summaries: dict[str, Any] = {}
    with _cluster(scheduler, workers, needed) as address:
        for v in vehicles:
            log.info("validate %s: %d spot checks", v, len(cases[v]))
            ds, summ = run_spot_checks(v, cases[v], runs, scheduler=address, settings=settings,
                                       progress=progress, definition=defs[v], turnout=turnout)
            run_summaries[v] = summ
            res = compare(models[v], ds, labels=cases[v].attrs["labels"], z=cases[v].attrs["z"],
                          tolerances=tol, life_settings=st)
            # relative to the validation file's directory: the file stays true when the
            # directory is moved or renamed (a study writes it in validate.partial/)
            res["runs_dir"] = _relative_to(ds.path, out)
            res["dataset_sha256"] = ds.checksum
            res["solver_wall_s"] = (None if summ is None else summ.get("timing"))
            res["model"] = model_info(models[v], dirs.get(v))
            results[v] = res
    out.mkdir(parents=True, exist_ok=True)
    figs: dict[str, str] = {}
    if figures:
        for v, r in results.items():
            figs[f"parity-{v}"] = _relative_to(plot_parity(
                r, out / f"parity-{v}.png", f"{v}: surrogate vs solver, {r['spot_checks']} spot checks"), out)
            figs[f"errors-{v}"] = _relative_to(plot_errors_along_rail(
                r, out / f"errors-{v}.png", f"{v}: spot-check error along the point rail"), out)
    summary = summarize(results, tolerances=tol, life_settings=st, seed=seed,
                        spot_checks_per_vehicle=spot_checks, settings=settings)
    summary["turnout"] = None if turnout is None else turnout.to_dict()
    summary["figures"] = figs
    summary["wall_s"] = round(time.perf_counter() - t0, 3)
    from highfidelity.runs.dataset import atomic_write_text

    path = atomic_write_text(out / VALIDATION_FILE, json.dumps(summary, indent=2, allow_nan=False))
    summary["validation_file"] = str(path)
    return summary
