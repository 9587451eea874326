"""Probabilistic life queries on the surrogate: what ``frog life`` answers.

Wires the shipped surrogate models, the input distributions and the traffic into the
streaming engine (:func:`reliability.engine.run_life_analysis`), and propagates the
surrogate's own uncertainty — the spread of its ensemble members — to an interval on
the life answers (each member is run through the same samples; the interval is the
members' min/max).

Default traffic (:data:`DEFAULT_TRAFFIC`, an *estimate* for a 200 km/h mixed line:
80 passenger trains of 8 cars and 30 freight trains of 50 wagons a day, ≈ 64 MGT/year).
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Sequence

import numpy as np

from highfidelity.params import ParameterError, check_number, did_you_mean
from highfidelity.vehicle import VEHICLE_NAMES

from surrogate.cli import default_model_dir

from .distributions import InputDistribution
from .engine import run_life_analysis
from .sn import LifeSettings, TrafficMix

__all__ = ["DEFAULT_TRAFFIC", "default_model_dir", "life_query", "load_models",
           "INTERVAL_SAMPLES", "LIFE_FORMAT"]

#: ``format`` of the JSON of ``frog life`` (layout in the README's "JSON layouts").
LIFE_FORMAT = "frog-fatigue/life/1"

DEFAULT_TRAFFIC = "passenger=640,freight=1500"
#: Samples per ensemble member for the surrogate-uncertainty interval.
INTERVAL_SAMPLES = 20_000


def _vehicles(vehicle: str) -> tuple[str, ...]:
    if vehicle == "mix":
        return VEHICLE_NAMES
    if vehicle not in VEHICLE_NAMES:
        raise ParameterError(f"--vehicle: unknown vehicle {vehicle!r}"
                             f"{did_you_mean(vehicle, (*VEHICLE_NAMES, 'mix'))}; "
                             "allowed: passenger, freight, mix")
    return (vehicle,)


def model_dir_of(vehicle: str, model_dir: str | Path | None = None) -> Path:
    """Where ``vehicle``'s surrogate is read from: the shipped one (package data) or
    ``model_dir/vehicle`` (or ``model_dir`` itself, a single model's directory)."""
    if model_dir is None:
        return default_model_dir(vehicle)
    root = Path(model_dir)
    return root / vehicle if (root / vehicle).is_dir() else root


def load_models(vehicles: Sequence[str], model_dir: str | Path | None = None) -> dict:
    """The surrogate of each vehicle; ``model_dir`` holds one sub-directory per vehicle
    (or, for a single vehicle, may be that model's own directory)."""
    from surrogate.model_io import load_model

    return {v: load_model(model_dir_of(v, model_dir), vehicle=v) for v in vehicles}


def _model_info(model, directory: Path) -> dict:
    """What identifies a model in the JSON: where it was read, its training data, members."""
    ds = model.metadata.get("datasets")
    train = ds.get("train") if isinstance(ds, dict) else None
    return {"path": str(directory),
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
    samples: int = 200_000,
    levels: Sequence[float] | None = None,
    traffic: str | TrafficMix | None = None,
    target_years: float | None = None,
    seed: int = 0,
    settings: LifeSettings | None = None,
    method: str = "mc",
    interval_samples: int = INTERVAL_SAMPLES,
    keep_samples: int = 0,
    progress=None,
) -> tuple[dict, object]:
    """Run a life query; returns ``(json_dict, LifeResult)``.

    The JSON holds the engine's summary (per survival level: critical section, life
    quantiles p0.1/p1/p5/p50 in passages and years, P(life < target) with its interval)
    plus, per level, ``surrogate_interval_life_passages``/``_years`` (the members'
    min/max of the critical section's quantiles), the samples beyond the surrogate's
    training range, and what produced the answer (models, settings, seed).  The
    ensemble members' own results are in ``LifeResult.meta["member_results"]`` (for
    :func:`reliability.tables.life_table`).  ``progress(n)`` is told the samples of every
    finished batch of the main run.
    """
    t0 = time.perf_counter()
    st = settings or LifeSettings()
    vehicles = _vehicles(vehicle)
    n = int(check_number("--samples", samples, 1000, 1e9, integer=True))
    seed = int(check_number("--seed", seed, 0, 2**63 - 1, integer=True))
    tm = traffic if isinstance(traffic, TrafficMix) else TrafficMix.parse(traffic or DEFAULT_TRAFFIC)
    missing = [v for v in vehicles if v not in tm.vehicles]
    if missing:
        raise ParameterError(f"--traffic: no vehicles per day given for {', '.join(missing)}")
    tm = TrafficMix.from_counts({v: tm.vehicles_per_day[tm.vehicles.index(v)] for v in vehicles},
                                {v: tm.gross_tonnes[tm.vehicles.index(v)] for v in vehicles})
    if target_years is not None:
        target_years = float(check_number("--target-years", target_years, 0, 1e4, lo_open=True))
    if levels is not None:  # unknown levels are refused before any model is loaded
        levels = tuple(st.survival_levels_pct[st.level_index(v)] for v in levels)
    dirs = {v: model_dir_of(v, model_dir) for v in vehicles}
    models = load_models(vehicles, model_dir)
    sections = models[vehicles[0]].sections_m
    for v, m in models.items():
        _check_targets(m, st)
        if not np.allclose(m.sections_m, sections):
            raise ParameterError(f"--model: the {v} surrogate has other output sections than the "
                                 f"{vehicles[0]} one; a mix needs the same sections")
    dists = {v: InputDistribution.for_vehicle(v) for v in vehicles}
    out_of_range = {v: 0 for v in vehicles}

    def predictor(v, member=None):
        model = models[v]

        floor = model.target_settings.equivalent_floor_mpa

        def predict(x):
            out_of_range[v] += model.count_out_of_range(x) if member is None else 0
            if member is None:
                out = model.predict(x, warn=False)
            else:
                m = model.predict_members(x, warn=False)
                out = {k: a[member] for k, a in m.items()}
            if st.cycle_definition != "rainflow":
                return out
            # the network's equivalent stress is floored where no cycle reaches the
            # omission level: that floor means "no damaging cycle"
            eq = out["equivalent_stress_mpa"]
            return {"peak_stress_mpa": out["peak_stress_mpa"],
                    "equivalent_stress_mpa": np.where(eq <= floor, 0.0, eq)}
        return predict

    kwargs = dict(levels=levels, method=method, seed=seed, traffic=tm,
                  target_years=target_years, sections_m=sections)
    main = run_life_analysis({v: predictor(v) for v in vehicles}, dists, st, samples=n,
                             keep_samples=keep_samples, progress=progress, **kwargs)
    result = main.to_dict()

    # surrogate uncertainty: the same question answered by each ensemble member
    k_members = min(m.n_members for m in models.values())
    member_q = []
    if k_members > 1 and interval_samples > 0:
        for k in range(k_members):
            r = run_life_analysis({v: predictor(v, k) for v in vehicles}, dists, st,
                                  samples=min(n, int(interval_samples)), **kwargs)
            member_q.append(r)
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
        if member_q:
            q = np.array([r.life_quantiles[li, cs] for r in member_q])
            d["surrogate_interval_life_passages"] = {
                f"p{100 * p:g}": [float(q[:, j].min()), float(q[:, j].max())]
                for j, p in enumerate(main.quantile_probs)}
            d["surrogate_interval_life_years"] = {
                k: [float(tm.life_years(a)), float(tm.life_years(b))]
                for k, (a, b) in d["surrogate_interval_life_passages"].items()}
    main.meta["member_results"] = member_q
    result = {"format": LIFE_FORMAT, **result}
    result.update(
        vehicle=vehicle,
        out_of_training_range_samples=out_of_range,
        seed=seed,
        models={v: _model_info(m, d) for v, m, d in
                ((v, models[v], dirs[v]) for v in vehicles)},
        ensemble_members_interval=len(member_q),
        interval_samples=min(n, int(interval_samples)) if member_q else 0,
        wall_s=round(time.perf_counter() - t0, 3),
    )
    return result, main
