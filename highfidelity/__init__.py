"""High-fidelity vehicle–turnout coupled dynamics of a movable-point frog (numba).

Pipeline, one subpackage per layer, each importing only those below it
(docs/architecture.md)::

    cli/       command layer: frog track, static, simulate, geometry, design, generate
    runs/      design → generate (Dask) → dataset            (orchestration, no physics)
    solver/    runner (builds once, runs cases) → integrator (numba kernels) → passage;
               table_cache (the contact tables on disk for the next process)
    contact/   tables (real profiles), cone → arrays (ContactArrays); hertz, kalker,
               fastsim (the laws); frog_geometry (the contact geometry without dynamics)
    track/     beam → assembly (build_track) → model (TrackModel, static solve) → stress
               recovery, static, rainflow
    vehicle/   model (the 42-DOF multibody vehicle), presets (crh2, c70, c70-empty, vehicle
               files, vehicle_digest), case (a vehicle + the 7 inputs)
    geometry/  sections, point_rail, profiles, turnout
    core       params, inputs, seeds, checksums, digest, tables, plots, api (this package's
               top-level modules)

Importing the package does no work.
"""
#: Marks this package as frog-fatigue's (``frog`` checks it: PyPI has unrelated
#: projects named ``surrogate`` and ``reliability``).
__distribution__ = "frog-fatigue"
__all__ = ['simulate_passage', 'PassageResult']
__version__ = "0.5.0"

#: Modules and data files whose content decides a passage's numbers: their digest
#: (:func:`solver_source_digest`) is recorded in every dataset, run and model, and data
#: made by another solver is refused where it would be mixed with this one's.
SOLVER_SOURCES = (
    "inputs.py",
    "geometry/point_rail.py", "geometry/profiles.py", "geometry/sections.py",
    "geometry/turnout.py",
    "track/assembly.py", "track/beam.py", "track/model.py", "track/rainflow.py",
    "track/stress.py",
    "vehicle/case.py", "vehicle/model.py",
    "contact/arrays.py", "contact/cone.py", "contact/fastsim.py", "contact/hertz.py",
    "contact/kalker.py", "contact/tables.py",
    "solver/contact_kernel.py", "solver/integrator.py", "solver/kernel_arrays.py",
    "solver/track_kernels.py",
    "solver/numerics.py",
    "solver/passage.py", "solver/runner.py", "solver/settings.py",
    "data/chn60_outline.csv", "data/kalker_coefficients.csv",
    "data/point_rail.toml", "data/wheel_lm.csv", "data/wheel_lma.csv",
)


def solver_sources_bytes_digest() -> str:
    """SHA-256 (hex) over the raw bytes of :data:`SOLVER_SOURCES` (milliseconds): stricter
    than :func:`solver_source_digest` (a comment edited is another value); the key of its
    memo and of the contact-table cache (:mod:`highfidelity.solver.table_cache`)."""
    import hashlib
    from importlib import resources

    h = hashlib.sha256()
    root = resources.files(__name__)
    for name in SOLVER_SOURCES:
        h.update(name.encode() + b"\0" + root.joinpath(name).read_bytes())
    return h.hexdigest()


#: solver_sources_bytes_digest() → solver_source_digest() of this process (the syntax
#: trees take ≈ 0.5–1.6 s to dump, and every run_design, study stage and table key asks).
_SOURCE_DIGESTS: dict[str, str] = {}


def solver_source_digest() -> str:
    """SHA-256 (hex) over the solver's sources and data files (:data:`SOLVER_SOURCES`), in
    that order; computed on call (no work at import), again only when a source's bytes
    changed since this process last computed it.  A Python module enters as its syntax
    tree without docstrings (comments and docstrings do not change the numbers, so
    editing them does not orphan the shipped data); a data file as its bytes."""
    key = solver_sources_bytes_digest()
    if key not in _SOURCE_DIGESTS:
        _SOURCE_DIGESTS[key] = _syntax_digest()
    return _SOURCE_DIGESTS[key]


def _syntax_digest() -> str:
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


def distribution_version() -> str | None:
    """The installed frog-fatigue distribution's version (``importlib.metadata``: what
    ``pip`` installed, pyproject.toml's ``version``), or None when the packages run from
    a source tree that was never installed.  Not the solver's :data:`__version__`."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(__distribution__)
    except PackageNotFoundError:
        return None
