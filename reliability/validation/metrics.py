"""The comparison of the surrogate with the solver on the spot checks (definitions:
:mod:`reliability.validate`)."""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from highfidelity.inputs import INPUT_NAMES
from highfidelity.params import ParameterError

from ..sn import LifeSettings, life_passages
from .tolerances import STRESS_FLOOR_MPA, Tolerances

__all__ = ["compare"]


def _stats(a: np.ndarray) -> dict[str, float | None]:
    a = np.asarray(a, dtype=np.float64)
    if a.size == 0:
        return {"p50": None, "p95": None, "max": None}
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)),
            "max": float(a.max())}


def compare(model, dataset, *, labels: Sequence[str] | None = None,
            tolerances: Tolerances | None = None, life_settings: LifeSettings | None = None,
            z: Sequence[Sequence[float]] | None = None) -> dict[str, Any]:
    # Long: every metric of the verdict from the same aligned solver and surrogate arrays.
    """Compare the surrogate with the solver's results on the same cases.

    Parameters
    ----------
    model : surrogate
        Anything with ``predict(x, warn=False)`` and ``predict_members(x, warn=False)``
        returning ``"peak_stress_mpa"`` (n, ns) resp. (K, n, ns), and ``sections_m``
        (a :class:`surrogate.model.SurrogateModel`).
    dataset : highfidelity.runs.dataset.Dataset
        The solver's runs of the spot-check cases.
    labels, z : optional
        Per case (in the dataset's ``case_id`` order of the design) its label and its
        inputs in standard deviations; indexed by ``case_id``.
    tolerances : Tolerances
    life_settings : LifeSettings
        S–N/Goodman settings of the life error; the peak cycle definition is always used
        (``cycle_definition = amplitude = "peak"``).

    Returns
    -------
    dict
        JSON-ready: the summary numbers, the verdict (``passed`` and every ``checks``
        entry with value, tolerance and outcome), and ``cases`` with per-case numbers and
        the per-section arrays (solver, surrogate mean, members' min and max).
    """
    tol = tolerances or Tolerances()
    st = (life_settings or LifeSettings()).replace(cycle_definition="peak", amplitude="peak")
    sections = np.asarray(dataset.sections_m, dtype=np.float64)
    msec = np.asarray(model.sections_m, dtype=np.float64)
    if msec.shape != sections.shape or not np.allclose(msec, sections, rtol=0, atol=1e-6):
        raise ParameterError(f"validate: the surrogate has {msec.size} output sections, the solver "
                             f"runs {sections.size} that differ; use a model of this solver")
    if len(dataset) == 0:
        raise ParameterError("validate: no spot check produced a solver result")
    x = np.asarray(dataset.inputs, dtype=np.float64)
    s = np.asarray(dataset.peak_stress_mpa, dtype=np.float64)
    p = np.asarray(model.predict(x, warn=False)["peak_stress_mpa"], dtype=np.float64)
    mem = np.asarray(model.predict_members(x, warn=False)["peak_stress_mpa"], dtype=np.float64)
    if p.shape != s.shape or mem.ndim != 3 or mem.shape[1:] != s.shape:
        raise ParameterError(f"validate: surrogate output shape {p.shape} does not match the "
                             f"solver's {s.shape}")
    n, ns = s.shape
    idx = np.arange(n)
    lo, hi = mem.min(axis=0), mem.max(axis=0)
    s_max, p_max = s.max(axis=1), p.max(axis=1)
    ref = np.maximum(s_max, STRESS_FLOOR_MPA)
    e = np.abs(p - s) / ref[:, None]
    crit_s, crit_p = s.argmax(axis=1), p.argmax(axis=1)
    crit_err = (p_max - s_max) / ref
    # the surrogate at the solver's critical section, and where it puts the weakest one
    at_crit_err = (p[idx, crit_s] - s[idx, crit_s]) / ref
    moved = crit_s != crit_p
    misplaced = moved & (np.abs(at_crit_err) > tol.stress_rel_error_p95)
    inside_crit = (s[idx, crit_s] >= lo[idx, crit_s]) & (s[idx, crit_s] <= hi[idx, crit_s])
    inside_all = (s >= lo) & (s <= hi)
    levels = {}
    life_err = None
    for lv in st.survival_levels_pct:
        with np.errstate(divide="ignore", invalid="ignore"):
            lg_s = np.log10(life_passages(s_max, lv, st))
            lg_p = np.log10(life_passages(p_max, lv, st))
            d = lg_p - lg_s
        # a stress below the omission level has infinite life: both → no error, one → inf
        d = np.where(np.isfinite(lg_s) & np.isfinite(lg_p), d,
                     np.where(lg_s == lg_p, 0.0, np.inf))
        levels[f"{lv:g}"] = {"life_log10_error_max": float(np.abs(d).max()),
                             "life_log10_error_mean": float(d.mean()),
                             "solver_life_passages_min": float(10 ** lg_s.min()),
                             "surrogate_life_passages_min": float(10 ** lg_p.min())}
        life_err = d if life_err is None else life_err
    # the calibrated predictive interval (split-conformal, fitted at training time on runs
    # no member saw), where the model has one
    cal = getattr(model, "calibration", None)
    c_lo = c_hi = None
    if cal is not None and hasattr(model, "predict_interval"):
        piv = model.predict_interval(x, targets=("peak_stress_mpa",), warn=False)["peak_stress_mpa"]
        c_lo, c_hi = piv["low"], piv["high"]
        in_cal_crit = (s[idx, crit_s] >= c_lo[idx, crit_s]) & (s[idx, crit_s] <= c_hi[idx, crit_s])
        in_cal_all = (s >= c_lo) & (s <= c_hi)
    # the distilled student (the life engine's central value): its error on the same cases
    student = None
    if getattr(model, "has_student", False):
        ps = np.asarray(model.predict_fast(x, targets=("peak_stress_mpa",), warn=False)
                        ["peak_stress_mpa"], dtype=np.float64)
        es = np.abs(ps - s) / ref[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            lv0 = st.survival_levels_pct[0]
            ds = (np.log10(life_passages(ps.max(axis=1), lv0, st))
                  - np.log10(life_passages(s_max, lv0, st)))
        student = {"stress_rel_error_p95": float(np.percentile(es, 95)),
                   "stress_rel_error_max": float(es.max()),
                   "life_log10_error_max": float(np.nanmax(np.abs(ds))),
                   "note": "the distilled network frog life uses for its central value; "
                           "informative, not part of the verdict"}
    n_oor = int(model.count_out_of_range(x)) if hasattr(model, "count_out_of_range") else None
    oor = (np.zeros(n, bool) if not hasattr(model, "training_range") else
           np.any((x < model.training_range[0]) | (x > model.training_range[1]), axis=1))

    # equivalent stress (rainflow definition), informative: the solver's S_eq from the
    # run's rainflow cycles with the model's own target settings
    eq = None
    ts = getattr(model, "target_settings", None)
    if ts is not None and dataset.cycles:
        from surrogate.targets import equivalent_stress_targets

        s_eq = equivalent_stress_targets(dataset.cycles, ts)
        p_eq = np.asarray(model.predict(x, warn=False)["equivalent_stress_mpa"], dtype=np.float64)
        e_eq = np.abs(p_eq - s_eq) / np.maximum(s_eq.max(axis=1), STRESS_FLOOR_MPA)[:, None]
        eq = {"rel_error": _stats(e_eq), "note": "damage-equivalent stress of the rainflow cycles "
              "(cycle_definition = 'rainflow'), error relative to the case's largest S_eq; "
              "informative, not part of the verdict"}

    summary = {
        "spot_checks": int(n),
        "stress_rel_error_p95": float(np.percentile(e, 95)),
        "stress_rel_error_max": float(e.max()),
        "stress_rel_error_p50": float(np.percentile(e, 50)),
        "critical_stress_rel_error_max": float(np.abs(crit_err).max()),
        "life_log10_error_max": float(np.abs(life_err).max()),
        "coverage": float(inside_crit.mean()),
        "coverage_all_sections": float(inside_all.mean()),
        "interval_level": None if c_lo is None else float(cal.level),
        "interval_coverage": None if c_lo is None else float(in_cal_crit.mean()),
        "interval_coverage_all_sections": None if c_lo is None else float(in_cal_all.mean()),
        "critical_section_agreement": float(np.mean(crit_s == crit_p)),
        "critical_location_failures": int(misplaced.sum()),
        "members": int(mem.shape[0]),
        "out_of_training_range_cases": n_oor,
    }
    checks = {
        "stress_rel_error_p95": (summary["stress_rel_error_p95"], tol.stress_rel_error_p95, "<="),
        "stress_rel_error_max": (summary["stress_rel_error_max"], tol.stress_rel_error_max, "<="),
        "life_log10_error_max": (summary["life_log10_error_max"], tol.life_log10_error_max, "<="),
        # cases (a count): another critical section and off there by > stress_rel_error_p95
        "critical_location_failures": (summary["critical_location_failures"], 0, "<="),
    }
    if tol.coverage_min > 0:
        # the members' coverage is a criterion only where one is asked for (--coverage-min):
        # by default it is reported, not required (a check against 0 could never fail)
        checks["coverage"] = (summary["coverage"], tol.coverage_min, ">=")
    # one key per number: a check's value is the vehicle's key of the same name
    verdict = {k: {"tolerance": t, "rule": r,
                   "passed": bool(v <= t if r == "<=" else v >= t)} for k, (v, t, r) in checks.items()}
    per_section_max = e.max(axis=0)
    ids = [int(c) for c in dataset.case_ids]
    cases = []
    for i in range(n):
        cid = ids[i]
        rec = {
            "case_id": cid,
            "label": (labels[cid] if labels is not None and cid < len(labels) else "case"),
            "inputs": {k: float(v) for k, v in zip(INPUT_NAMES, x[i])},
            "solver_max_peak_mpa": float(s_max[i]),
            "surrogate_max_peak_mpa": float(p_max[i]),
            "solver_critical_section_m": float(sections[crit_s[i]]),
            "surrogate_critical_section_m": float(sections[crit_p[i]]),
            "surrogate_at_solver_critical_mpa": float(p[i, crit_s[i]]),
            "error_at_solver_critical_rel": float(at_crit_err[i]),
            "critical_section_moved": bool(moved[i]),
            "critical_location_failed": bool(misplaced[i]),
            "critical_stress_rel_error": float(crit_err[i]),
            "stress_rel_error_max": float(e[i].max()),
            "life_log10_error": float(life_err[i]),
            "member_interval_mpa": [float(lo[i, crit_s[i]]), float(hi[i, crit_s[i]])],
            "inside_member_interval": bool(inside_crit[i]),
            "interval_mpa": (None if c_lo is None else
                             [float(c_lo[i, crit_s[i]]), float(c_hi[i, crit_s[i]])]),
            "inside_interval": None if c_lo is None else bool(in_cal_crit[i]),
            "out_of_training_range": bool(oor[i]),
            "solver_peak_mpa": np.round(s[i], 4).tolist(),
            "surrogate_peak_mpa": np.round(p[i], 4).tolist(),
            "member_min_mpa": np.round(lo[i], 4).tolist(),
            "member_max_mpa": np.round(hi[i], 4).tolist(),
        }
        if z is not None and cid < len(z):
            rec["z_sigma"] = {k: round(float(v), 4) for k, v in zip(INPUT_NAMES, z[cid])}
        cases.append(rec)
    return {
        **summary,
        "passed": all(c["passed"] for c in verdict.values()),
        "checks": verdict,
        "levels": levels,
        "equivalent_stress": eq,
        "student": student,
        "sections_m": [round(float(v), 6) for v in sections],
        "stress_rel_error_max_per_section": np.round(per_section_max, 6).tolist(),
        "solver_failures": [{"case_id": int(f["case_id"]),
                             "label": (labels[int(f["case_id"])] if labels is not None
                                       and int(f["case_id"]) < len(labels) else "case"),
                             "reason": str(f["reason"])} for f in dataset.failures],
        "cases": cases,
    }
