"""Neural surrogate of the frog solver: per-section peak and damage-equivalent stress from
the 7 random inputs (DESIGN §2, §4).

Pipeline, one module each: :mod:`~surrogate.targets` (what is learnt) →
:mod:`~surrogate.scaling` → :mod:`~surrogate.network` → :mod:`~surrogate.train` /
:mod:`~surrogate.tune` (optuna) → :mod:`~surrogate.pipeline` (the whole run, with
:mod:`~surrogate.baselines` and :mod:`~surrogate.metrics`) → :mod:`~surrogate.model` /
:mod:`~surrogate.model_io` (the saved model the reliability layer loads).
"""
#: Marks this package as frog-fatigue's (``frog`` checks it: PyPI has unrelated
#: projects named ``surrogate`` and ``reliability``).
__distribution__ = "frog-fatigue"
from .model import OutOfRangeWarning, SurrogateModel
from .model_io import load_model, save_model
from .targets import TARGET_NAMES, TargetSettings

__all__ = ["load_model", "save_model", "SurrogateModel", "OutOfRangeWarning",
           "TargetSettings", "TARGET_NAMES", "predict_stress"]


# The Python API (README "Python API"), imported on first use so that importing the
# package stays cheap: surrogate.predict_stress.
_API = ('predict_stress',)


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
