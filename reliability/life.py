"""Probabilistic life queries on the surrogate: what ``frog life`` answers.

Wires the shipped surrogate models, the input distributions and the traffic into the
streaming engine (:func:`reliability.engine.run_life_analysis`), and propagates the
surrogate's own uncertainty to two intervals on the life answers:

* the **calibrated predictive interval** (``predictive_interval_life_*``, at the model's
  calibrated level, default 90 %): every sample's stress at the lower and at the upper
  end of the surrogate's split-conformal interval (:mod:`surrogate.conformal`), each run
  through the engine — the life quantiles with every sample's stress at its upper bound
  give the interval's lower end and vice versa.  This treats the surrogate's errors of
  all samples as fully correlated (one model, one bias), the conservative reading of a
  per-prediction interval; a model without calibration reports it as unavailable;
* the **members' min–max** (``surrogate_interval_life_*``): each ensemble member run
  through the same samples, the min/max of their answers.

The central answer uses :meth:`surrogate.model.SurrogateModel.predict_fast` (the
distilled student where the model has one) for the outputs the cycle definition needs;
both intervals are computed on the first ``interval_samples`` samples (same seed), where
the members are evaluated once and shared by all the interval runs.

Default traffic (:data:`DEFAULT_TRAFFIC`, an *estimate* for a 200 km/h mixed line:
80 passenger trains of 8 cars and 30 freight trains of 50 wagons a day, ≈ 64 MGT/year).

Fleets: a traffic of any number of vehicle types (``crh2=640,c70=750,c70-empty=750``,
presets, aliases or vehicle files), each answered by its own surrogate (``models``: a
mapping from the vehicle's label or name to its model directory; default the shipped
model of crh2 / c70, or ``model_dir/<name>``).  Every model must have been trained for
that vehicle's definition (``vehicle_sha256``), else the query is refused; each vehicle's
inputs are drawn from the input law its model records.  The mix's life: per sample, the
damage of one passage of each type weighted by its share of the traffic, summed, its
weakest section (:mod:`reliability.engine`).
"""
from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from highfidelity.params import ParameterError, check_number, did_you_mean
from highfidelity.vehicle.presets import (PRESET_NAMES, VEHICLE_ALIASES, resolve_vehicle,
                                          vehicle_digest, vehicle_identity)

from surrogate.shipped import default_model_dir, model_dir_of

from .distributions import InputDistribution
from .engine import run_life_analysis
from .sn import LifeSettings, TrafficMix

__all__ = ["DEFAULT_TRAFFIC", "default_model_dir", "life_query", "load_models",
           "INTERVAL_SAMPLES", "DEFAULT_SAMPLES", "LIFE_FORMAT", "SAMPLES_RANGE", "check_samples"]

#: ``format`` of the JSON of ``frog life`` (layout in docs/output_formats.md, "JSON layouts").
LIFE_FORMAT = "frog-fatigue/life/2"  # 2: a probability never observed is null + its upper bound

DEFAULT_TRAFFIC = "passenger=640,freight=1500"
#: The samples per vehicle a life query takes (``--samples``, ``samples=``).
SAMPLES_RANGE = (1000, 1e9)


def check_samples(samples, field: str = "samples") -> int:
    """A life query's samples per vehicle, checked (one line naming ``field``: the API's
    ``samples``, the command line's ``--samples``)."""
    return int(check_number(field, samples, *SAMPLES_RANGE, integer=True))

#: Samples per vehicle of ``frog life`` by default.
DEFAULT_SAMPLES = 200_000
#: Samples of the surrogate-uncertainty intervals (per member for the min–max).
INTERVAL_SAMPLES = 20_000
#: Up to this many interval samples the members' stresses are kept between the interval
#: runs (≈ 8 B × sections × (K + 4) per sample: 70 MB at 2e5); beyond, they are recomputed
#: per run so that memory stays bounded by the batch size.
MAX_CACHED_INTERVAL_SAMPLES = 200_000


def select_vehicles(vehicle: str, traffic: TrafficMix) -> tuple[str, ...]:
    """The labels of the traffic's vehicle types a query is about: every one for ``mix``,
    else the one ``vehicle`` names (its label, or a preset, alias or file of the same
    definition)."""
    if vehicle == "mix":
        return traffic.vehicles
    if vehicle in traffic.vehicles:
        return (vehicle,)
    try:
        v = resolve_vehicle(vehicle)
    except ParameterError:
        choices = tuple(dict.fromkeys((*PRESET_NAMES, *VEHICLE_ALIASES, *traffic.vehicles, "mix")))
        raise ParameterError(f"--vehicle: unknown vehicle {vehicle!r}{did_you_mean(vehicle, choices)}; "
                             f"allowed: mix or one vehicle of the traffic "
                             f"({', '.join(traffic.vehicles)})") from None
    h = vehicle_digest(v)
    for label, d in zip(traffic.vehicles, traffic.definitions):
        if vehicle_digest(d) == h:
            return (label,)
    raise ParameterError(f"--traffic: no vehicles per day given for {vehicle}")


def load_models(vehicles: Sequence[str], model_dir: str | Path | None = None, *,
                models: Mapping[str, object] | None = None,
                traffic: TrafficMix | None = None) -> dict:
    """The surrogate of each vehicle (by label), checked to have been trained for that
    vehicle's definition.

    ``models`` maps a label or a vehicle name to a model directory (or a loaded
    :class:`surrogate.model.SurrogateModel`); the others come from ``model_dir`` (one
    sub-directory per vehicle, or for a single vehicle that model's own directory) or the
    shipped models.  ``traffic`` gives the labels' definitions (default: the presets they
    name)."""
    defs = None if traffic is None else {v: traffic.definition(v) for v in vehicles
                                         if v in traffic.vehicles}
    return {v: m for v, (m, _) in _load_models(vehicles, model_dir, models, defs).items()}


def _load_models(vehicles, model_dir, models, definitions=None, known=None) -> dict:
    """{label: (model, directory)} (see :func:`load_models`); ``definitions``: {label:
    Vehicle} where a label is not a preset's name; ``known``: the labels and names a key
    of ``models`` may name (default: those of ``vehicles``; a query about one vehicle of
    a traffic ignores the models of the others)."""
    from surrogate.model import SurrogateModel
    from surrogate.model_io import load_model
    from surrogate.shipped import checked_model_dir

    models = dict(models or {})
    defs = {v: (definitions or {}).get(v) or resolve_vehicle(v) for v in vehicles}
    known = set(known) if known is not None else set(defs) | {d.name for d in defs.values()}
    unknown = [k for k in models if k not in known]
    if unknown:
        raise ParameterError(f"--model-dir: {unknown[0]} is not a vehicle of the query "
                             f"({', '.join(sorted(known))}){did_you_mean(unknown[0], sorted(known))}")
    out = {}
    for v in vehicles:
        given = models.get(v, models.get(defs[v].name))
        if given is not None and not isinstance(given, (str, os.PathLike)):
            # a loaded model (or any predictor with its interface, e.g. a test's twin)
            if isinstance(given, SurrogateModel):
                given.check_compatible(vehicle=defs[v])
            out[v] = (given, getattr(given, "path", None))
            continue
        if given is None:
            d = checked_model_dir(defs[v], model_dir)
        else:
            d = Path(given)
            if not d.is_dir():
                raise ParameterError(f"--model-dir {d}: no such model directory")
        out[v] = (load_model(d, vehicle=defs[v]), d)
    return out


def _model_info(model, directory: Path) -> dict:
    """What identifies a model in the JSON: where it was read, its training data, members."""
    ds = model.metadata.get("datasets")
    train = ds.get("train") if isinstance(ds, dict) else None
    return {"path": str(directory), "vehicle": model.vehicle, "vehicle_sha256": model.vehicle_sha256,
            "train_dataset_sha256": train.get("sha256") if isinstance(train, dict) else None,
            "weights_sha256": model.metadata.get("weights_sha256"),
            "members": int(model.n_members)}


def _check_targets(model, settings: LifeSettings) -> None:
    """The equivalent-stress targets must have been computed with the life model's
    parameters when the rainflow definition uses them."""
    if settings.cycle_definition != "rainflow":
        return
    if not model.target_settings.matches(
            sn_b_mpa=settings.sn_b_mpa, goodman_factor=settings.goodman_factor,
            amplitude=settings.amplitude, omission_level_mpa=settings.omission_level_mpa):
        raise ParameterError(
            "life: the surrogate's equivalent stresses were computed with other S-N/Goodman/"
            f"omission settings ({model.target_settings.to_dict()}); retrain with these life "
            "settings or use cycle_definition = 'peak'")


def life_query(
    vehicle: str = "mix",
    *,
    model_dir: str | Path | None = None,
    models: Mapping[str, object] | None = None,
    samples: int = DEFAULT_SAMPLES,
    levels: Sequence[float] | None = None,
    traffic: str | TrafficMix | None = None,
    target_years: float | None = None,
    seed: int = 0,
    settings: LifeSettings | None = None,
    method: str = "mc",
    interval_samples: int = INTERVAL_SAMPLES,
    interval_sections: str = "critical",
    keep_samples: int = 0,
    pf_method: str = "auto",
    pf_samples: int | None = None,
    progress=None,
) -> tuple[dict, object]:
    # Long: every option checked first, then the query and its JSON answer, so the order of the checks stays visible.
    """Run a life query; returns ``(json_dict, LifeResult)``.

    ``vehicle``: ``mix`` (every vehicle type of ``traffic``) or one of them (its label, or a
    preset / alias / file of the same definition).  ``traffic``: vehicles per day of any
    number of types (default :data:`DEFAULT_TRAFFIC`).  ``models``: per vehicle (label or
    name) its model directory or loaded model; ``model_dir``: a directory with one model
    sub-directory per vehicle (``<name>/``, or ``passenger/`` / ``freight/`` for crh2 /
    c70) — what neither gives comes from the shipped models.

    The JSON holds the engine's summary (per survival level: critical section, life
    quantiles p0.1/p1/p5/p50 in passages and years, P(life < target) with its interval)
    plus, per level, ``life_years`` (quantiles at the critical section for the traffic),
    ``predictive_interval_life_passages`` / ``_years`` (the calibrated interval of those
    quantiles, None where a model is uncalibrated), ``surrogate_interval_life_*``
    (members' min/max of those quantiles), the samples beyond the surrogate's training
    range, and what produced the answer (models, settings, seed).  The interval runs
    (``interval_samples`` samples, each member and both ends of the calibrated interval)
    answer at the main run's critical sections only (``interval_sections="critical"``,
    the default) or at every section (``"all"``); only then are the ensemble members'
    own results in ``LifeResult.meta["member_results"]`` (for
    :func:`reliability.tables.life_table`; an empty list otherwise).  ``progress(n)`` is
    told 0 once when every option is checked and the work starts, then the samples of
    every finished batch of the main run.

    With ``target_years``, P(life < target) per level is answered by ``pf_method``
    (:mod:`reliability.failure_probability`: ``auto`` = Monte Carlo switching to subset
    simulation below 100 failing samples, ``mc``, ``is``, ``subset``; ``pf_samples``
    importance samples or subset samples per level): ``p_fail_rail``/``p_fail_rail_ci``
    are that method's answer, ``p_fail_method``, ``p_fail_surrogate_evaluations`` and
    ``p_fail_mc*`` (the Monte Carlo count) say how it was reached.
    """
    t0 = time.perf_counter()
    st = settings or LifeSettings()
    n = check_samples(samples)
    seed = int(check_number("--seed", seed, 0, 2**63 - 1, integer=True))
    tm = traffic if isinstance(traffic, TrafficMix) else TrafficMix.parse(traffic or DEFAULT_TRAFFIC)
    vehicles = select_vehicles(vehicle, tm)
    known = {*tm.vehicles, *(d.name for d in tm.definitions)}
    tm = tm.subset(vehicles)
    from .failure_probability import DEFAULT_PF_SAMPLES, check_pf_method, check_pf_samples

    pf_method = check_pf_method(pf_method)
    if interval_sections not in ("critical", "all"):
        raise ParameterError(f"interval_sections: {interval_sections!r} is not one of "
                             "'critical', 'all'")
    pf_samples = check_pf_samples(DEFAULT_PF_SAMPLES if pf_samples is None else pf_samples)
    if target_years is not None:
        target_years = float(check_number("--target-years", target_years, 0, 1e4, lo_open=True))
    if levels is not None:  # unknown levels are refused before any model is loaded
        levels = tuple(st.survival_levels_pct[st.level_index(v)] for v in levels)
    loaded = _load_models(vehicles, model_dir, models, {v: tm.definition(v) for v in vehicles}, known)
    models = {v: m for v, (m, _) in loaded.items()}
    dirs = {v: d for v, (_, d) in loaded.items()}
    sections = models[vehicles[0]].sections_m
    for v, m in models.items():
        _check_targets(m, st)
        if m.sections_m.shape != sections.shape or not np.allclose(m.sections_m, sections):
            raise ParameterError(f"--model-dir: the {v} surrogate has other output sections than the "
                                 f"{vehicles[0]} one; a mix needs the same sections")
    # each vehicle's inputs follow the law its model was trained on (the default law,
    # nominal means and the source's CoVs, for the shipped models)
    dists = {v: (InputDistribution.from_law(models[v].input_law) if models[v].input_law is not None
                 else InputDistribution.for_vehicle(tm.definition(v))) for v in vehicles}
    out_of_range = {v: 0 for v in vehicles}

    need = "equivalent_stress_mpa" if st.cycle_definition == "rainflow" else "peak_stress_mpa"

    def as_stress(model, arr):
        if st.cycle_definition != "rainflow":
            return {need: arr}
        # the network's equivalent stress is floored where no cycle reaches the
        # omission level: that floor means "no damaging cycle"
        floor = model.target_settings.equivalent_floor_mpa
        return {need: np.where(arr <= floor, 0.0, arr)}

    def predictor(v):
        model = models[v]

        def predict(x):
            # the model counts the samples beyond its training box as it serves them
            # (counting them apart as well validated and scanned every batch twice)
            before = model.n_out_of_range
            y = model.predict_fast(x, targets=(need,), warn=False)[need]
            out_of_range[v] += model.n_out_of_range - before
            return as_stress(model, y)
        return predict

    # the interval runs see the same samples (same seed and batches): the members are
    # evaluated once per batch and shared by every run
    interval_cache: dict = {}

    cache_on = min(n, int(interval_samples)) <= MAX_CACHED_INTERVAL_SAMPLES

    def interval_predictor(v, which):
        model = models[v]

        def predict(x):
            key = (v, x.shape, hashlib.sha1(np.ascontiguousarray(x).view(np.uint8)).hexdigest())
            iv = interval_cache.get(key)
            if iv is None:
                iv = model.predict_interval(x, targets=(need,), sections=only, warn=False)[need]
                if cache_on:
                    interval_cache[key] = iv
            if isinstance(which, int):
                return as_stress(model, iv["members"][which])
            return as_stress(model, iv[which])
        return predict

    kwargs = dict(levels=levels, method=method, seed=seed, traffic=tm,
                  target_years=target_years, sections_m=sections)
    if progress is not None:  # every check passed, the models are loaded: the work starts
        progress(0)
    main = run_life_analysis({v: predictor(v) for v in vehicles}, dists, st, samples=n,
                             keep_samples=keep_samples, progress=progress, **kwargs)
    result = main.to_dict()

    n_iv = min(n, int(interval_samples))
    # the intervals are answered at the critical sections of the main run only (one to
    # three of the 75), unless every section's members are wanted (the --csv life table):
    # each section's life quantiles depend on that section's stresses alone, so they are
    # the same numbers, for a few per cent of the cost
    only = None if interval_sections == "all" else sorted({int(c) for c in main.critical_section})
    picked = range(len(sections)) if only is None else only
    pos = {j: i for i, j in enumerate(picked)}  # section index -> column of the interval runs
    iv_kwargs = {**kwargs, "sections_m": np.asarray(sections)[list(picked)]}
    k_members = min(m.n_members for m in models.values())
    calibrated = all(m.calibration is not None for m in models.values())
    cal_levels = {m.calibration.level for m in models.values() if m.calibration is not None}
    member_q, bound_q = [], {}
    if n_iv > 0:
        # the surrogate's uncertainty: the same question answered by each ensemble member…
        if k_members > 1:
            for k in range(k_members):
                member_q.append(run_life_analysis(
                    {v: interval_predictor(v, k) for v in vehicles}, dists, st,
                    samples=n_iv, **iv_kwargs))
        # … and with every sample's stress at either end of the calibrated interval
        if calibrated and len(cal_levels) == 1:
            for which in ("low", "high"):
                bound_q[which] = run_life_analysis(
                    {v: interval_predictor(v, which) for v in vehicles}, dists, st,
                    samples=n_iv, **iv_kwargs)
    interval_cache.clear()
    for li, lv in enumerate(main.levels):
        d = result["levels"][f"{lv:g}"]
        cs = int(main.critical_section[li])
        # one key per number: the critical section's entry is life_passages_quantiles; the
        # lives of every section are the table's (--csv, reliability.tables.life_table)
        d.pop("life_passages_quantiles_per_section", None)
        # ... and the rail's quantiles (per sample its weakest section) are the critical
        # section's for one vehicle, and differ from them by < 1 % for the mix: not repeated
        for k in ("rail_life_passages_quantiles", "rail_life_years_quantiles"):
            d.pop(k, None)
        if main.p_fail is not None:
            # never observed at the critical section: an upper bound, not a 0
            seen = int(round(float(main.p_fail[li, cs]) * main.samples)) > 0
            if not seen:
                d["p_fail_critical_section"] = None
            d["p_fail_critical_section_upper_bound"] = (
                None if seen else _zero_bound(main.samples, main.confidence))
        names = [f"p{100 * p:g}" for p in main.quantile_probs]
        if bound_q:
            # high stress → short life: the upper stress bound gives the lower life bound
            lo_q = bound_q["high"].life_quantiles[li, pos[cs]]
            hi_q = bound_q["low"].life_quantiles[li, pos[cs]]
            d["predictive_interval_life_passages"] = {
                k: [_life(a), _life(b)] for k, a, b in zip(names, lo_q, hi_q)}
            d["predictive_interval_life_years"] = {
                k: [_life(tm.life_years(a)), _life(tm.life_years(b))] for k, a, b in zip(names, lo_q, hi_q)}
        else:
            d["predictive_interval_life_passages"] = None
            d["predictive_interval_life_years"] = None
        if member_q:
            q = np.array([r.life_quantiles[li, pos[cs]] for r in member_q])
            d["surrogate_interval_life_passages"] = {
                k: [_life(q[:, j].min()), _life(q[:, j].max())] for j, k in enumerate(names)}
            d["surrogate_interval_life_years"] = {
                k: [_life(tm.life_years(q[:, j].min())), _life(tm.life_years(q[:, j].max()))]
                for j, k in enumerate(names)}
    if target_years is not None:
        _add_failure_probabilities(result, main, predictor, vehicles, dists, st, tm,
                                   target_years, pf_method, pf_samples, seed, out_of_range)
    if bound_q:
        piv = {"available": True, "level": cal_levels.pop(),
               "method": "every sample's stress at the lower / upper end of the surrogate's "
                         "split-conformal interval (errors of all samples taken as fully "
                         "correlated), life quantiles at the critical section",
               "samples": n_iv}
    else:
        why = ("a model has no calibration (train it with this version's train-surrogate)"
               if not calibrated else "the models are calibrated at different levels"
               if len(cal_levels) > 1 else "interval_samples = 0")
        piv = {"available": False, "level": None, "note": f"unavailable: {why}"}
    # every section's member answers only where they were computed for every section
    main.meta["member_results"] = member_q if only is None else []
    result = {"format": LIFE_FORMAT, **result}
    result.update(
        vehicle=vehicle,
        out_of_training_range_samples=out_of_range,
        seed=seed,
        models={v: _model_info(m, d) for v, m, d in
                ((v, models[v], dirs[v]) for v in vehicles)},
        predictive_interval=piv,
        ensemble_members_interval=len(member_q),
        surrogate_interval="min-max over the ensemble members' answers",
        central_value=("distilled student network" if all(m.has_student for m in models.values())
                       else "ensemble mean"),
        interval_samples=n_iv if (member_q or bound_q) else 0,
        wall_s=round(time.perf_counter() - t0, 3),
    )
    return result, main


def _zero_bound(n: int, confidence: float) -> float:
    from .rare_events import zero_failure_upper_bound  # lazy: it imports scipy.stats

    return zero_failure_upper_bound(n, confidence)


def _life(v) -> float | None:
    """A life for the JSON: an infinite one (every cycle below the omission level) is None,
    as in the engine's own answer."""
    v = float(v)
    return v if np.isfinite(v) else None


def _add_failure_probabilities(result, main, predictor, vehicles, dists, st, tm, target_years,
                               pf_method, pf_samples, seed, out_of_range) -> None:
    """P(life < target) per level by ``pf_method`` into ``result["levels"]`` (the rare-event
    points are counted apart from the Monte Carlo samples' out-of-range count)."""
    from .failure_probability import failure_probabilities

    before = dict(out_of_range)
    L = len(main.levels)
    counts = [int(round(p * main.samples)) for p in main.rail_p_fail]
    pf = failure_probabilities({v: predictor(v) for v in vehicles}, dists, st, tm,
                               target_years=target_years, levels=main.levels,
                               mc_failures=counts, mc_samples=main.samples,
                               mc_ci=[main.rail_p_fail_ci[i] for i in range(L)],
                               method=pf_method, samples=pf_samples, seed=seed,
                               confidence=main.confidence)
    for lv in main.levels:
        result["levels"][f"{lv:g}"].update(pf[f"{lv:g}"])
    result["p_fail_out_of_training_range_points"] = {
        v: out_of_range[v] - before[v] for v in vehicles}
    out_of_range.update(before)
    result["pf_method"] = pf_method
