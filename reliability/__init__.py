"""Probabilistic fatigue life of the point rail: input distributions → sampling →
surrogate → S–N/Goodman/Miner (:mod:`.sn`) → streaming life engine (:mod:`.engine`) →
queries (:mod:`.life`), sensitivity, rare events, validation against the solver and the
report; the ``frog`` program (:mod:`.cli`).  Importing the package does no work.
"""
#: Marks this package as frog-fatigue's (``frog`` checks it: PyPI has unrelated
#: projects named ``surrogate`` and ``reliability``).
__distribution__ = "frog-fatigue"
__all__ = ['fatigue_life']


# The Python API (README "Python API"), imported on first use so that importing the
# package stays cheap: reliability.fatigue_life.
_API = ('fatigue_life',)


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
