"""High-fidelity vehicle–turnout coupled dynamics of a movable-point frog (numba).

Pipeline, one module each: parameters (:mod:`.params`, :mod:`.inputs`, :mod:`.case`) →
geometry (:mod:`.sections`, :mod:`.point_rail`) → FE track (:mod:`.beam`,
:mod:`.turnout`, :mod:`.track`) + multibody vehicle (:mod:`.vehicle`) → contact
(:mod:`.contact`, :mod:`.contact_geometry`) → integrator (:mod:`.integrator`) → stress
recovery (:mod:`.stress`, :mod:`.rainflow`) → runner (:mod:`.simulate`) → `Passage`
(:mod:`.passage`).  Importing the package does no work.
"""
#: Marks this package as frog-fatigue's (``frog`` checks it: PyPI has unrelated
#: projects named ``surrogate`` and ``reliability``).
__distribution__ = "frog-fatigue"
__all__ = ['simulate_passage', 'PassageResult']
__version__ = "0.1.0"


# The Python API (README "Python API"), imported on first use so that importing the
# package stays cheap: highfidelity.simulate_passage, highfidelity.PassageResult.
_API = ('simulate_passage', 'PassageResult')


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
