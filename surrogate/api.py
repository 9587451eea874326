"""The surrogate in a notebook: :func:`predict_stress` (re-exported as
``surrogate.predict_stress``).

Answers without the solver, from the shipped models (package data,
:mod:`surrogate.shipped`) or any model directory; the answer is a pandas DataFrame, one
row per case and section, whose column names carry their units.  Loaded models are kept
for later calls.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["predict_stress", "PREDICT_COLUMNS"]

#: Columns after the case number and the 7 inputs, as in ``frog predict --json``:
#: ``_low``/``_high`` the calibrated predictive interval (NaN for an uncalibrated model),
#: ``_members_min``/``_members_max`` the ensemble members' min–max; ``no_damaging_cycle``
#: marks a section no cycle of which reaches the omission level, where
#: ``equivalent_stress_mpa`` is its floor (no damage, not a stress:
#: :func:`surrogate.prediction.no_damaging_cycle`).
PREDICT_COLUMNS = ("section_m", "peak_stress_mpa", "peak_stress_low_mpa", "peak_stress_high_mpa",
                   "peak_stress_members_min_mpa", "peak_stress_members_max_mpa",
                   "equivalent_stress_mpa", "equivalent_stress_low_mpa", "equivalent_stress_high_mpa",
                   "equivalent_stress_members_min_mpa", "equivalent_stress_members_max_mpa",
                   "no_damaging_cycle", "out_of_training_range")

_MODELS: dict = {}


def _model(vehicle, model_dir):
    from highfidelity.params import ParameterError
    from highfidelity.vehicle.presets import vehicle_digest

    from .model_io import load_model
    from .shipped import checked_model_dir

    d = checked_model_dir(vehicle, model_dir, field="model_dir")
    key = (vehicle_digest(vehicle), str(d.resolve()))
    if key not in _MODELS:
        _MODELS[key] = load_model(d, vehicle=vehicle)
    return _MODELS[key]


def _cases(vehicle, inputs: dict) -> np.ndarray:
    """The (n, 7) input matrix: unset inputs nominal, the given ones broadcast together;
    names and the vehicle's ranges checked as ``--set`` checks them."""
    from highfidelity.vehicle.case import Case, nominal_inputs
    from highfidelity.inputs import INPUT_NAMES, RANDOM_INPUTS, input_by_name
    from highfidelity.params import ParameterError, check_number

    values = nominal_inputs(vehicle)
    arrays = {}
    for name, value in inputs.items():
        input_by_name(name)  # unknown names → one line with a hint
        try:
            arrays[name] = np.asarray(value, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            raise ParameterError(f"{name}: expected a number or a sequence of numbers, "
                                 f"got {value!r}") from None
    sizes = {a.size for a in arrays.values()} - {1}
    if len(sizes) > 1:
        raise ParameterError("predict_stress: the inputs given as sequences must have the same "
                             f"length, got {sorted(sizes)}")
    n = sizes.pop() if sizes else 1
    if n == 0:
        raise ParameterError("predict_stress: an input was given as an empty sequence")
    x = np.empty((n, len(INPUT_NAMES)))
    for j, r in enumerate(RANDOM_INPUTS):
        a = arrays.get(r.name, np.array([values[r.name]]))
        for v in (a[~np.isfinite(a)][:1] if not np.isfinite(a).all() else (a.min(), a.max())):
            check_number(r.name, float(v), r.lo, r.hi)
            if r.name in arrays:
                Case.checked(vehicle, **{r.name: float(v)})  # the vehicle's own range
        x[:, j] = a
    return x


def predict_stress(vehicle="passenger", *, model_dir: str | Path | None = None,
                   extrapolate: bool = False, **inputs):
    """Peak and damage-equivalent rail-bottom stress per section from the surrogate.

    Parameters
    ----------
    vehicle : a preset (``crh2``, ``c70``, ``c70-empty``), an alias (``passenger``,
        ``freight``), a vehicle TOML file or a :class:`highfidelity.vehicle.model.Vehicle`
    model_dir : a model directory (default: the shipped model of ``vehicle``, crh2 / c70);
        the model must have been trained for this vehicle definition
    **inputs : any of the 7 random inputs by name, each a number or a sequence of numbers
        (sequences of equal length are cases side by side: ``speed_kmh=[80, 100, 120]``);
        unset ones at the vehicle's nominal values.  Out-of-range values raise
        :class:`highfidelity.params.ParameterError` (one line: the name and its range).
    extrapolate : bool
        Answer also for cases outside the box the surrogate was trained on (its
        design's reach, :attr:`surrogate.model.SurrogateModel.input_box`); by default
        such a case raises ParameterError, as ``frog predict`` refuses it without
        ``--extrapolate``.

    Returns
    -------
    pandas.DataFrame
        One row per case and section: ``case``, the 7 inputs, then
        :data:`PREDICT_COLUMNS` (MPa; ``out_of_training_range`` marks a case the
        network extrapolates to).
    """
    import pandas as pd

    from highfidelity.inputs import INPUT_NAMES

    from highfidelity.vehicle.presets import resolve_vehicle

    vehicle = resolve_vehicle(vehicle)
    x = _cases(vehicle, inputs)
    model = _model(vehicle, model_dir)
    model.check_inside_box(x, extrapolate=extrapolate, hint="extrapolate=True")
    iv = model.predict_interval(x, warn=False)
    lo_x, hi_x = model.training_range
    outside = ~np.all((x >= lo_x) & (x <= hi_x), axis=1)
    n, m = x.shape[0], model.sections_m.size
    cols = {"case": np.repeat(np.arange(n), m)}
    for j, name in enumerate(INPUT_NAMES):
        cols[name] = np.repeat(x[:, j], m)
    cols["section_m"] = np.tile(model.sections_m, n)
    for key in ("peak_stress_mpa", "equivalent_stress_mpa"):
        base, d = key[: -len("_mpa")], iv[key]
        cols[key] = np.asarray(d["mean"], dtype=np.float64).ravel()
        for name, arr in (("low", d["low"]), ("high", d["high"])):
            cols[f"{base}_{name}_mpa"] = (np.full(n * m, np.nan) if arr is None
                                          else np.asarray(arr, dtype=np.float64).ravel())
        cols[f"{base}_members_min_mpa"] = np.asarray(d["members_low"], dtype=np.float64).ravel()
        cols[f"{base}_members_max_mpa"] = np.asarray(d["members_high"], dtype=np.float64).ravel()
    from .prediction import no_damaging_cycle

    cols["no_damaging_cycle"] = no_damaging_cycle(
        model.target_settings, cols["peak_stress_mpa"], cols["equivalent_stress_mpa"])
    cols["out_of_training_range"] = np.repeat(outside, m)
    return pd.DataFrame(cols)
