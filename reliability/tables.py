"""The life table for spreadsheets: ``frog life --csv`` and the tables ``frog report``
writes next to ``report.json`` (``frog predict --csv``: :func:`surrogate.prediction.stress_table`).

One row per survival level and section; the column names carry their units
(:data:`LIFE_COLUMNS`, documented in docs/output_formats.md); ``_low``/``_high`` columns are the
ensemble members' min–max, as in the JSON.  Written by
:func:`highfidelity.tables.write_table` (CSV, or Parquet by the ``.parquet`` extension).
pandas is imported only when a table is made.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from highfidelity.tables import check_table_path, write_table

__all__ = ["LIFE_COLUMNS", "life_table", "write_table", "check_table_path"]

_Q = ("p0.1", "p1", "p5", "p50")

#: Columns of the life table, in order (the ``*_low``/``*_high`` columns only when the
#: ensemble interval was computed, the ``p_fail_*`` ones only with a target life).
LIFE_COLUMNS = (
    "vehicle", "survival_pct", "section_m", "is_critical_section",
    *(f"life_passages_{q}" for q in _Q),
    *(f"life_years_{q}" for q in _Q),
    "expected_life_years",
    *(f"life_years_{q}_{e}" for q in _Q for e in ("low", "high")),
    "target_years", "p_fail_target", "p_fail_target_ci_low", "p_fail_target_ci_high",
    "p_fail_target_upper_bound",
)



def _qkey(p: float) -> str:
    return f"p{100 * p:g}"


def life_table(result, *, vehicle: str, members: Sequence = ()):
    """The life table of a :class:`reliability.engine.LifeResult`.

    Parameters
    ----------
    result : LifeResult
        The main run (its ``traffic`` gives the years, its ``target_passages`` the
        failure probabilities).
    vehicle : the row label (``passenger``, ``freight`` or ``mix``)
    members : the same query answered by each ensemble member (their min/max of every
        life quantile, per section and level, is the interval)

    Returns
    -------
    pandas.DataFrame
        One row per survival level and section, columns as :data:`LIFE_COLUMNS` (inf
        lives — every cycle below the omission level — as ``inf``).
    """
    import pandas as pd

    probs = tuple(result.quantile_probs)
    keys = [_qkey(p) for p in probs]
    sec = (np.arange(result.n_sections, dtype=float) if result.sections_m is None
           else np.asarray(result.sections_m, dtype=float))
    tm = result.traffic
    zero_bound = math.nan
    if result.p_fail is not None:
        from .rare_events import zero_failure_upper_bound  # lazy: scipy.stats

        zero_bound = zero_failure_upper_bound(result.samples, result.confidence)
    rows = []
    for li, lv in enumerate(result.levels):
        q = result.life_quantiles[li]  # (m, Q) passages
        q_years = tm.life_years(q) if tm is not None else None
        exp_years = tm.life_years(result.expected_life_passages[li]) if tm is not None else None
        mq = (np.stack([np.asarray(r.life_quantiles[li]) for r in members]) if members else None)
        for j in range(result.n_sections):
            row = {"vehicle": vehicle, "survival_pct": float(lv), "section_m": float(sec[j]),
                   "is_critical_section": bool(j == int(result.critical_section[li]))}
            for k, key in enumerate(keys):
                row[f"life_passages_{key}"] = float(q[j, k])
            if q_years is not None:
                for k, key in enumerate(keys):
                    row[f"life_years_{key}"] = float(q_years[j, k])
                row["expected_life_years"] = float(exp_years[j])
                if mq is not None:
                    yrs = tm.life_years(mq[:, j, :])  # (K, Q)
                    for k, key in enumerate(keys):
                        row[f"life_years_{key}_low"] = float(np.min(yrs[:, k]))
                        row[f"life_years_{key}_high"] = float(np.max(yrs[:, k]))
            if result.p_fail is not None:
                row["target_years"] = (float(tm.life_years(result.target_passages))
                                       if tm is not None else math.nan)
                # a probability never observed (no failing sample at the section) is an
                # upper bound, not a 0 with an interval
                seen = int(round(float(result.p_fail[li, j]) * result.samples)) > 0
                row["p_fail_target"] = float(result.p_fail[li, j]) if seen else math.nan
                row["p_fail_target_ci_low"] = float(result.p_fail_ci[li, j, 0]) if seen else math.nan
                row["p_fail_target_ci_high"] = float(result.p_fail_ci[li, j, 1]) if seen else math.nan
                row["p_fail_target_upper_bound"] = math.nan if seen else zero_bound
            rows.append(row)
    cols = [c for c in LIFE_COLUMNS if c in rows[0]]
    return pd.DataFrame(rows, columns=cols)


