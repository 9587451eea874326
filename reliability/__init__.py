"""Probabilistic fatigue life of the point rail, the pipeline's last stage::

    distributions → sampling → surrogate (served with numpy) → S–N/Goodman/Miner (sn)
      → streaming life engine (engine) → queries (life), rare_events, sensitivity
      → validate (surrogate against the solver) → report (report.json → report.html)

The ``frog`` program is assembled in the command layer :mod:`.cli` (with the ``life``,
``validate`` and ``report`` commands).  The package imports :mod:`highfidelity` and
:mod:`surrogate`; nothing imports it but the program.  Importing it does no work.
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
