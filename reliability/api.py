"""The life query in a notebook: :func:`fatigue_life` (re-exported as
``reliability.fatigue_life``).

The same question ``frog life`` answers, returned as the table ``frog life --csv`` writes
(a pandas DataFrame, one row per survival level and section, columns
:data:`reliability.tables.LIFE_COLUMNS`, units in their names); the JSON summary of
``frog life --json`` rides along in ``table.attrs["summary"]``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

__all__ = ["fatigue_life"]


def fatigue_life(vehicle: str = "mix", *, samples: int = 200_000,
                 traffic=None, target_years: float | None = None,
                 survival: Sequence[float] | None = None, seed: int = 0, method: str = "mc",
                 model_dir: str | Path | None = None, settings=None,
                 models: Mapping[str, object] | None = None):
    """Probabilistic fatigue life of the point rail along its sections.

    Parameters
    ----------
    vehicle : ``mix`` (the traffic mix, default) or one vehicle of the traffic (``crh2``,
        ``passenger``, ``c70`` … as the traffic names it)
    samples : Monte Carlo samples per vehicle (1e3 … 1e9)
    traffic : vehicles per day of any number of vehicle types, e.g.
        ``"crh2=640,c70=750,c70-empty=750"`` (presets, aliases or vehicle TOML files), the
        same as a mapping ``{"crh2": 640, "c70": 750}``, or a
        :class:`reliability.sn.TrafficMix`; default ``"passenger=640,freight=1500"``
    target_years : also compute P(life < target) per section with its Clopper–Pearson
        interval
    survival : survival levels in % (default 99, 99.9, 99.99)
    seed : seed of the sampling (the same seed gives the same table)
    method : ``mc``, ``lhs`` or ``sobol``
    model_dir : surrogate models, a directory with one model directory per vehicle
        (``passenger/`` and ``freight/`` serve crh2 and c70; default: the shipped models)
    settings : :class:`reliability.sn.LifeSettings` (default: the source's S–N/Goodman)
    models : per vehicle of the traffic (its label or name) its model directory or a loaded
        :class:`surrogate.model.SurrogateModel`, e.g. ``{"c70-empty": "models/c70-empty"}``;
        each must have been trained for that vehicle definition (refused otherwise)

    Returns
    -------
    pandas.DataFrame
        One row per survival level and section: ``vehicle``, ``survival_pct``,
        ``section_m``, ``is_critical_section``, life quantiles p0.1/p1/p5/p50 in passages
        and years, ``expected_life_years``, the ensemble members' interval
        (``life_years_pX_low``/``_high``) and, with ``target_years``, ``p_fail_target``
        and its interval.  ``attrs["summary"]`` holds ``frog life --json``'s answer.
    """
    from .life import life_query
    from .tables import life_table

    summary, result = life_query(vehicle, model_dir=model_dir, models=models, samples=samples,
                                 levels=survival,
                                 traffic=traffic, target_years=target_years, seed=seed,
                                 settings=settings, method=method, interval_sections="all")
    table = life_table(result, vehicle=vehicle, members=result.meta.get("member_results", ()))
    table.attrs["summary"] = summary
    return table
