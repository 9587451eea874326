"""The answer of ``frog predict`` for one case — the surrogate's stress per section with its
calibrated interval and the members' spread — and its stress table (``--csv``; the
report's ``stress.csv``).

Library: imports :mod:`surrogate.model` and numpy / pandas (on call); never the command layer.
"""
from __future__ import annotations

import warnings

__all__ = ["PREDICT_FORMAT", "STRESS_COLUMNS", "stress_table", "predict_summary",
           "no_damaging_cycle"]


#: ``format`` of the JSON of ``frog predict`` (layout in docs/output_formats.md, "JSON layouts").
PREDICT_FORMAT = "frog-fatigue/predict/1"

#: Columns of the stress table of ``frog predict --csv``, in order: the JSON's per-section
#: keys (``_low``/``_high``: the calibrated predictive interval, empty for an uncalibrated
#: model; ``_members_min``/``_members_max``: the ensemble members' min–max).
STRESS_COLUMNS = ("vehicle", "section_m", "peak_stress_mpa", "peak_stress_low_mpa",
                  "peak_stress_high_mpa", "peak_stress_members_min_mpa",
                  "peak_stress_members_max_mpa", "peak_stress_std_mpa", "equivalent_stress_mpa",
                  "equivalent_stress_low_mpa", "equivalent_stress_high_mpa",
                  "equivalent_stress_members_min_mpa", "equivalent_stress_members_max_mpa",
                  "no_damaging_cycle", "is_critical_section")


def stress_table(summary: dict):
    """The stress table of one :func:`predict_summary`: a pandas DataFrame with one row per
    section, columns :data:`STRESS_COLUMNS`."""
    import numpy as np
    import pandas as pd

    df = pd.DataFrame({c: summary[c if c != "section_m" else "sections_m"]
                       for c in STRESS_COLUMNS[1:-1]})
    df.insert(0, "vehicle", summary["vehicle"])
    df["is_critical_section"] = np.isclose(df["section_m"].to_numpy(), summary["critical_section_m"])
    return df[list(STRESS_COLUMNS)]


def no_damaging_cycle(targets, peak_mpa, equivalent_mpa):
    """Where no cycle of a section reaches the omission level (bool array, the shape of
    ``peak_mpa``): the predicted S_eq at or below its floor (``targets`` a
    :class:`surrogate.targets.TargetSettings`; what the life engine reads as no damage),
    or, with ``amplitude = "peak"`` (a cycle's stress is its peak, at most the section's),
    the predicted peak stress below the omission level."""
    import numpy as np

    none = np.asarray(equivalent_mpa, dtype=np.float64) <= targets.equivalent_floor_mpa
    if targets.amplitude == "peak":
        none |= np.asarray(peak_mpa, dtype=np.float64) < targets.omission_level_mpa
    return none


def predict_summary(model, case, *, extrapolate: bool = False) -> dict:
    """The answer of ``frog predict`` for one :class:`highfidelity.vehicle.case.Case`.

    A case outside the box the surrogate was trained on
    (:attr:`surrogate.model.SurrogateModel.input_box`) is refused (ParameterError, one
    line) unless ``extrapolate``; then ``extrapolated`` lists the inputs outside it and
    ``out_of_training_range_note`` says so.

    ``*_low_mpa`` / ``*_high_mpa`` are the calibrated predictive interval at
    ``interval_level`` (split-conformal, :mod:`surrogate.conformal`; None for a model
    trained without calibration), ``*_members_min_mpa`` / ``*_members_max_mpa`` the
    ensemble members' min–max, ``*_std_mpa`` the members' standard deviation.

    ``equivalent_stress_mpa`` is the network's damage-equivalent stress S_eq: the stress of
    the one cycle per passage that does the damage of the section's rainflow cycles
    (:mod:`surrogate.targets`; ``frog life --cycles rainflow``), so it exceeds the peak
    where several axles load the section.  Where no cycle reaches the omission level it
    was trained on its floor (``targets.equivalent_floor_mpa``, the omission level), which
    stands for *no damage*, not for a stress.  ``no_damaging_cycle`` marks those sections:
    the predicted S_eq is at or below the floor (what the life engine reads as no damage),
    or — with ``amplitude = "peak"``, where a cycle's stress is at most the section's peak —
    the predicted peak stress is below the omission level, so no cycle can reach it and the
    network's value near the floor there (±1 MPa) is its error about the floor.
    """
    import numpy as np

    from .model import OutOfRangeWarning

    x = case.as_array()[None, :]
    outside = model.check_inside_box(x, extrapolate=extrapolate, hint="--extrapolate")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutOfRangeWarning)
        n_out = model.count_out_of_range(x)
        iv = model.predict_interval(x, warn=False)
    r = lambda a: None if a is None else np.round(np.asarray(a)[0], 3).tolist()  # noqa: E731
    out = {"format": PREDICT_FORMAT, "vehicle": case.vehicle,
           "vehicle_sha256": case.vehicle_sha256, "inputs": case.inputs(),
           "sections_m": np.round(model.sections_m, 4).tolist()}
    for t in ("peak_stress_mpa", "equivalent_stress_mpa"):
        d, base = iv[t], t[:-len("_mpa")]
        out[t] = r(d["mean"])
        out[f"{base}_low_mpa"] = r(d["low"])
        out[f"{base}_high_mpa"] = r(d["high"])
        out[f"{base}_members_min_mpa"] = r(d["members_low"])
        out[f"{base}_members_max_mpa"] = r(d["members_high"])
        out[f"{base}_std_mpa"] = r(d["std"])
    peak = iv["peak_stress_mpa"]["mean"][0]
    crit = int(np.argmax(peak))
    out["no_damaging_cycle"] = no_damaging_cycle(
        model.target_settings, peak, iv["equivalent_stress_mpa"]["mean"][0]).tolist()
    level = iv["level"]
    out.update({
        "interval_level": level,
        "interval": (f"calibrated {100 * level:g} % predictive interval (split-conformal on "
                     f"{model.calibration.n_calibration} held-out training runs, scaled by the "
                     "members' spread)" if level is not None else
                     "unavailable: the model was trained without calibration"),
        "members_interval": f"min–max over the {model.n_members} ensemble members",
        "critical_section_m": float(model.sections_m[crit]),
        "max_peak_stress_mpa": float(peak[crit]),
        "out_of_training_range": bool(n_out),
        "extrapolated": outside,
        "targets": model.target_settings.to_dict(),
    })
    if outside:
        lo, hi = model.input_box
        out["out_of_training_range_note"] = "; ".join(
            f"{n} {x[0, j]:g} is outside the box the surrogate was trained on "
            f"[{lo[j]:.4g}, {hi[j]:.4g}]" for j, n in enumerate(model.input_names)
            if n in outside) + ": the network extrapolates (--extrapolate)"
    return out
