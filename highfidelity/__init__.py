"""High-fidelity vehicle–turnout coupled dynamics of a movable-point frog (numba).

Pipeline, one module each: parameters (:mod:`.params`, :mod:`.inputs`, :mod:`.case`) →
geometry (:mod:`.sections`, :mod:`.point_rail`, :mod:`.profiles`) → FE track
(:mod:`.beam`, :mod:`.turnout`, :mod:`.track`) + multibody vehicle (:mod:`.vehicle`) →
contact (:mod:`.contact`; the profile tables :mod:`.contact_geometry`, the conical-tread
model :mod:`.contact_cone`) → integrator (:mod:`.integrator`) → stress recovery
(:mod:`.stress`, :mod:`.rainflow`) → runner (:mod:`.simulate`) → `Passage`
(:mod:`.passage`); :mod:`.frog_geometry` shows the contact geometry without dynamics.
Importing the package does no work.
"""
#: Marks this package as frog-fatigue's (``frog`` checks it: PyPI has unrelated
#: projects named ``surrogate`` and ``reliability``).
__distribution__ = "frog-fatigue"
__all__ = ['simulate_passage', 'PassageResult']
__version__ = "0.3.0"

#: Modules and data files whose content decides a passage's numbers: their digest
#: (:func:`solver_source_digest`) is recorded in every dataset, run and model, and data
#: made by another solver is refused where it would be mixed with this one's.
SOLVER_SOURCES = (
    "beam.py", "case.py", "contact.py", "contact_cone.py", "contact_geometry.py",
    "inputs.py", "integrator.py", "passage.py", "point_rail.py", "profiles.py",
    "rainflow.py", "sections.py", "simulate.py", "stress.py", "track.py", "turnout.py",
    "vehicle.py", "data/chn60_outline.csv", "data/kalker_coefficients.csv",
    "data/point_rail.toml", "data/wheel_lm.csv", "data/wheel_lma.csv",
)


def solver_source_digest() -> str:
    """SHA-256 (hex) over the solver's sources and data files (:data:`SOLVER_SOURCES`), in
    that order; computed on call (no work at import).  A Python module enters as its
    syntax tree without docstrings (comments and docstrings do not change the numbers, so
    editing them does not orphan the shipped data); a data file as its bytes."""
    import ast
    import hashlib
    from importlib import resources

    h = hashlib.sha256()
    root = resources.files(__name__)
    for name in SOLVER_SOURCES:
        data = root.joinpath(name).read_bytes()
        if name.endswith(".py"):
            tree = ast.parse(data)
            for node in ast.walk(tree):
                body = getattr(node, "body", None)
                if (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                        and isinstance(getattr(body[0], "value", None), ast.Constant)
                        and isinstance(body[0].value.value, str)):
                    body.pop(0)
            data = ast.dump(tree, include_attributes=False).encode()
        h.update(name.encode() + b"\0" + data)
    return h.hexdigest()


# The Python API (README "Python API"), imported on first use so that importing the
# package stays cheap: highfidelity.simulate_passage, highfidelity.PassageResult.
_API = ('simulate_passage', 'PassageResult')


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
