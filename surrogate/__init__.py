"""Neural surrogate of the frog solver: per-section peak and damage-equivalent stress from
the 7 random inputs (DESIGN §2, §4).

Pipeline, one module each: :mod:`~surrogate.targets` (what is learnt) →
:mod:`~surrogate.scaling` → :mod:`~surrogate.network` → :mod:`~surrogate.train` /
:mod:`~surrogate.tune` (optuna) → :mod:`~surrogate.pipeline` (the whole run, with
:mod:`~surrogate.baselines`, :mod:`~surrogate.metrics`, :mod:`~surrogate.conformal` (the
calibrated interval) and :mod:`~surrogate.distill` (the student network)) →
:mod:`~surrogate.model` / :mod:`~surrogate.model_io` (the saved model the reliability
layer loads and serves with numpy alone) → :mod:`~surrogate.prediction` (``frog predict``'s
answer).  The command layer is :mod:`~surrogate.cli` (``train-surrogate``, ``frog predict``);
the package imports :mod:`highfidelity` (datasets, inputs, rainflow), never :mod:`reliability`.

The names below — and the Python API, :func:`surrogate.predict_stress` (README "Python
API") — are imported on first use (PEP 562), so that ``import surrogate.cli`` (``frog
--help``) loads neither numpy nor numba.
"""
#: Marks this package as frog-fatigue's (``frog`` checks it: PyPI has unrelated
#: projects named ``surrogate`` and ``reliability``).
__distribution__ = "frog-fatigue"

__all__ = ["load_model", "save_model", "SurrogateModel", "OutOfRangeWarning",
           "TargetSettings", "TARGET_NAMES", "predict_stress"]

_WHERE = {"load_model": "model_io", "save_model": "model_io", "SurrogateModel": "model",
          "OutOfRangeWarning": "model", "TargetSettings": "targets", "TARGET_NAMES": "targets",
          "predict_stress": "api"}


def __getattr__(name: str):
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
