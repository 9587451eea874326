"""Design of experiments over the 7 random inputs (DESIGN §4), and the design file format.

A design is a table of cases, one row per solver run: ``case_id`` and the 7 inputs named as
:data:`highfidelity.inputs.INPUT_NAMES`, in the units the names carry.  It is made by
:func:`make_design`:

1. a space-filling point set on the unit cube ``[0, 1)^7`` — scrambled Sobol' (Owen
   scrambling, Joe–Kuo directions) or a Latin hypercube, seeded;
2. each coordinate ``u`` mapped through the quantile function of a **normal truncated at
   ±sigma standard deviations** (the input distribution's own truncation,
   :data:`highfidelity.inputs.TRUNCATION_SIGMA` = 4):

   ``z = s · Φ⁻¹( Φ(−a) + u · (Φ(a) − Φ(−a)) )``,  ``a = sigma / s``,
   ``x = mean + z · sd``,  ``mean`` = the vehicle's nominal value, ``sd = cov · mean``,
   the CoVs and the truncation those of the design's input law
   (:class:`highfidelity.inputs.InputLaw`, default the source study's 0.1 / 0.2, ±4 σ).

   With ``spread`` ``s = 1`` (the default) the design points are distributed exactly like
   the inputs (inverse-transform sampling of the truncated normal) and no point can leave
   ±sigma σ, so no stiffness, mass, speed or friction coefficient is ever ≤ 0.2 × its
   mean (CoV ≤ 0.2).  With ``s > 1`` the design normal is wider than the input's, which
   puts more points in the tails (where the 99.99 % life answers live) at the cost of
   fewer near the mean; the truncation at ±sigma σ is unchanged.

A point set of ``n`` points reaches at most about ``|Φ⁻¹(1/(2n))|`` σ per input at
``s = 1`` (3.3 σ for n = 512): :func:`design_coverage` states the reach and the number of
points beyond ±2 σ and ±3 σ, and ``frog design`` prints it.

The nominal case.  With ``include_nominal=True`` (default) case 0 is the vehicle at its
nominal inputs and the ``n`` space-filling points are cases 1 … n (``n + 1`` rows): the
dataset then holds the reference passage every spot check compares against, and the
space-filling set keeps its balance properties (Sobol' points are balanced only as a whole
power-of-two prefix, so the nominal point is added, not substituted).

The vehicle.  A design is for one vehicle definition: its metadata records the vehicle's
name, ``vehicle_sha256`` (:func:`highfidelity.vehicle.presets.vehicle_digest`), the whole
definition (``vehicle_definition``, so ``frog generate`` runs a vehicle file's design
without the file) and the ``input_law``.  :func:`load_design` refuses a design written
before vehicles were data until it is upgraded once (``python -m highfidelity.digest
--vehicle``), and one whose definition does not match its digest.

References
----------
Owen, A. B. (1998). Scrambling Sobol' and Niederreiter–Xing points. J. Complexity 14.
McKay, M. D., Beckman, R. J., Conover, W. J. (1979). A comparison of three methods for
selecting values of input variables in the analysis of output from a computer code.
Technometrics 21(2).
"""
from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..inputs import INPUT_NAMES, RANDOM_INPUTS, InputLaw
from ..params import ParameterError, atomic_open, check_number, did_you_mean, output_file
from ..seeds import as_generator
from ..vehicle.case import nominal_inputs
from ..vehicle.model import Vehicle
from ..vehicle.presets import resolve_vehicle, vehicle_digest

log = logging.getLogger(__name__)

__all__ = [
    "DESIGN_FORMAT", "DESIGN_METHODS", "make_design", "design_coverage", "design_bounds",
    "save_design", "load_design", "design_digest", "input_law_for", "design_vehicle",
    "design_law", "vehicle_meta",
]

DESIGN_FORMAT = "frog-fatigue/design/1"
DESIGN_METHODS = ("sobol", "lhs")
#: key of the design metadata (JSON) in the Parquet schema metadata
_META_KEY = b"frog-fatigue/design"
# relative slack when checking that a stored value lies inside ±sigma σ (float round-off)
_RANGE_RTOL = 1e-9


def input_law_for(vehicle: str | Vehicle, law: InputLaw | None = None) -> InputLaw:
    """``law``, or the default law of ``vehicle``; a law whose means are not the vehicle's
    nominal values is refused (the means of the inputs *are* the vehicle's definition)."""
    v = resolve_vehicle(vehicle)
    if law is None:
        return InputLaw.for_vehicle(v)
    if not isinstance(law, InputLaw):
        raise ParameterError(f"input law: expected an InputLaw, got {type(law).__name__}")
    nominal = nominal_inputs(v)
    for name, m in zip(INPUT_NAMES, law.means):
        if m != nominal[name]:
            raise ParameterError(f"inputs.{name}.mean: {m:g} is not {v.name}'s nominal value "
                                 f"{nominal[name]:g} (the law's means are the vehicle's)")
    return law


def vehicle_meta(vehicle: str | Vehicle, law: InputLaw | None = None) -> dict[str, Any]:
    """The vehicle's identity as a design (and the dataset made from it) records it."""
    v = resolve_vehicle(vehicle)
    return {"vehicle_sha256": vehicle_digest(v), "input_law": input_law_for(v, law).to_dict(),
            "vehicle_definition": v.to_dict()}


def design_vehicle(meta: dict[str, Any], where: str = "design") -> Vehicle:
    """The vehicle a design's metadata records, checked against its ``vehicle_sha256``."""
    if "vehicle_sha256" not in meta or "vehicle_definition" not in meta:
        raise ParameterError(f"{where}: records no vehicle_sha256 (made before vehicles were "
                             "data): add it once with `python -m highfidelity.digest --vehicle`")
    try:
        v = Vehicle.from_dict(meta["vehicle_definition"])
    except ParameterError as exc:
        raise ParameterError(f"{where}: vehicle_definition: {exc}") from None
    if v.name != meta.get("vehicle"):
        raise ParameterError(f"{where}: vehicle {meta.get('vehicle')!r} but its definition is "
                             f"named {v.name!r}")
    if vehicle_digest(v) != meta["vehicle_sha256"]:
        raise ParameterError(f"{where}: the vehicle definition does not match its vehicle_sha256 "
                             "(edited, or a wheel profile file that changed)")
    return v


def design_law(meta: dict[str, Any], where: str = "design") -> InputLaw:
    """The input law a design's metadata records."""
    try:
        return InputLaw.from_dict(meta["input_law"])
    except KeyError:
        raise ParameterError(f"{where}: records no input_law") from None
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def design_bounds(vehicle: str | Vehicle | InputLaw,
                  sigma: float | None = None) -> dict[str, tuple[float, float]]:
    """Per input, the interval ``mean ± sigma·sd`` a design lives in (of a vehicle's
    default law or of the given law; ``sigma`` default: the law's truncation)."""
    law = vehicle if isinstance(vehicle, InputLaw) else input_law_for(vehicle)
    return law.bounds(sigma)


def make_design(vehicle: str | Vehicle, n: int, *, method: str = "sobol", seed=None,
                sigma: float | None = None, spread: float = 1.0,
                include_nominal: bool = True, law: InputLaw | None = None):
    """A space-filling design over the 7 inputs of ``vehicle``, into the tails.

    Parameters
    ----------
    vehicle : a preset (``crh2``, ``c70``, ``c70-empty``), an alias, a vehicle file or a
        :class:`~highfidelity.vehicle.model.Vehicle`
    n : number of space-filling points (a power of two for ``"sobol"`` keeps its balance)
    method : ``"sobol"`` (scrambled Sobol') or ``"lhs"`` (Latin hypercube)
    seed : int, numpy Generator or None (keyword-only); the same int gives the same design
    sigma : truncation of every input, in its standard deviations (≤ the law's own;
        default the law's truncation, 4 for the default law)
    spread : sd of the design normal in units of the input's sd (≥ 1; > 1 fills the tails)
    include_nominal : prepend the nominal case as ``case_id`` 0 (see the module docstring)
    law : :class:`~highfidelity.inputs.InputLaw` of the inputs (means = the vehicle's
        nominal values; default: the source study's CoVs and ±4 σ)

    Returns
    -------
    pandas.DataFrame
        ``case_id`` (int64) and the 7 inputs (float64, the units their names carry);
        ``df.attrs["design"]`` holds the metadata :func:`save_design` stores.
    """
    import pandas as pd
    from scipy.special import ndtr, ndtri
    from scipy.stats import qmc

    from .. import __version__

    n = int(check_number("design.n", n, 1, 1_000_000, integer=True))
    v = resolve_vehicle(vehicle)
    law = input_law_for(v, law)
    if method not in DESIGN_METHODS:
        raise ParameterError(f"design.method: unknown method {method!r}"
                             f"{did_you_mean(method, DESIGN_METHODS)}; allowed: {', '.join(DESIGN_METHODS)}")
    # Beyond the inputs' own truncation the solver would be asked about values that the
    # life model never samples (and a CoV-0.2 input at 5 σ is zero).
    sigma = check_number("design.sigma", law.truncation_sigma if sigma is None else sigma, 0.0,
                         law.truncation_sigma, lo_open=True)
    spread = check_number("design.spread", spread, 1.0, 4.0)
    mean, sd = law.moments()
    seed_meta = int(seed) if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) else None
    rng = as_generator(seed)
    d = len(RANDOM_INPUTS)
    if method == "sobol":
        m = max(0, math.ceil(math.log2(n)))
        if 2 ** m != n:
            log.warning("design: n = %d is not a power of two; the Sobol' prefix is not balanced", n)
        u = qmc.Sobol(d=d, scramble=True, rng=rng).random_base2(m)[:n]
    else:
        u = qmc.LatinHypercube(d=d, rng=rng).random(n)
    a = sigma / spread
    lo, hi = ndtr(-a), ndtr(a)
    z = spread * ndtri(lo + u * (hi - lo))
    # the quantile of u → 0 or 1 is exactly ∓a; clip guards the last ulp of round-off
    z = np.clip(z, -sigma, sigma)
    x = mean + z * sd
    if include_nominal:
        x = np.vstack([mean, x])
    ids = np.arange(x.shape[0], dtype=np.int64) if include_nominal else np.arange(1, n + 1, dtype=np.int64)
    df = pd.DataFrame(x, columns=list(INPUT_NAMES))
    df.insert(0, "case_id", ids)
    _check_physical(df, "design")
    df.attrs["design"] = {
        "format": DESIGN_FORMAT, "vehicle": v.name, "method": method, "n": n,
        "n_cases": int(len(df)), "seed": seed_meta, "sigma": sigma, "spread": spread,
        "include_nominal": bool(include_nominal), "solver_version": __version__,
        "mapping": "truncated-normal quantiles: x = mean + spread*sd*Phi^-1(Phi(-a) + u*(Phi(a)-Phi(-a))), a = sigma/spread",
        **vehicle_meta(v, law),
    }
    return df


def _check_physical(df, where: str) -> None:
    for r in RANDOM_INPUTS:
        col = df[r.name].to_numpy()
        bad = np.flatnonzero((col < r.lo) | (col > r.hi))
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"{where}: {r.name} = {col[i]:g} (case {int(df['case_id'].iloc[i])}) "
                                 f"is outside the admissible range [{r.lo:g}, {r.hi:g}]")


def design_coverage(df, law: InputLaw | str | Vehicle) -> dict[str, Any]:
    """How far the design reaches into each input's tails, in standard deviations of its
    input law (or of a vehicle's default law).

    Returns
    -------
    dict
        ``n_cases``; ``inputs``: per input ``min_sigma``, ``max_sigma`` (the design's extreme
        values as ``(x − mean)/sd``), ``beyond_2sigma``, ``beyond_3sigma`` (number of cases
        with ``|z| > 2`` resp. ``> 3``); ``any_beyond_2sigma`` / ``any_beyond_3sigma``:
        cases with at least one input that far out; ``max_radius_sigma``: the largest
        Euclidean distance from the mean in σ units (the 7-D reach).
    """
    law = law if isinstance(law, InputLaw) else input_law_for(law)
    mean, sd = law.moments()
    x = df[list(INPUT_NAMES)].to_numpy(dtype=float)
    z = np.where(sd > 0, (x - mean) / np.where(sd > 0, sd, 1.0), 0.0)  # CoV 0: a fixed input
    per = {}
    for j, name in enumerate(INPUT_NAMES):
        zj = z[:, j]
        per[name] = {
            "min_sigma": round(float(zj.min()), 4) if zj.size else None,
            "max_sigma": round(float(zj.max()), 4) if zj.size else None,
            "beyond_2sigma": int(np.sum(np.abs(zj) > 2.0)),
            "beyond_3sigma": int(np.sum(np.abs(zj) > 3.0)),
        }
    az = np.abs(z)
    return {
        "n_cases": int(z.shape[0]),
        "inputs": per,
        "any_beyond_2sigma": int(np.sum(np.any(az > 2.0, axis=1))),
        "any_beyond_3sigma": int(np.sum(np.any(az > 3.0, axis=1))),
        "max_radius_sigma": round(float(np.sqrt((z ** 2).sum(axis=1)).max()), 4) if z.size else None,
    }


# ------------------------------------------------------------------------------ files --
def save_design(df, path: str | Path, meta: dict[str, Any] | None = None) -> Path:
    """Write ``df`` as Parquet with the design metadata (atomically: write, then rename).

    ``meta`` defaults to ``df.attrs["design"]`` (set by :func:`make_design`); it must name
    at least ``vehicle``, ``sigma`` and the vehicle's identity (:func:`vehicle_meta`:
    ``vehicle_sha256``, ``input_law``, ``vehicle_definition``).  The coverage is added to it.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    meta = dict(meta if meta is not None else df.attrs.get("design", {}))
    for key in ("vehicle", "sigma", "vehicle_sha256", "input_law", "vehicle_definition"):
        if key not in meta:
            raise ParameterError(f"design metadata: {key!r} missing")
    _validate_table(df, meta, where="design")
    meta.setdefault("format", DESIGN_FORMAT)
    meta["n_cases"] = int(len(df))
    meta["content_sha256"] = _content_digest(df)
    meta["coverage"] = design_coverage(df, design_law(meta))
    table = pa.Table.from_pandas(df[["case_id", *INPUT_NAMES]], preserve_index=False)
    table = table.replace_schema_metadata({_META_KEY: json.dumps(meta, allow_nan=False).encode()})
    path = Path(path)
    output_file(path, "design", parents=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as f:
        pq.write_table(table, f)
    return path


def load_design(path: str | Path):
    """Read and validate a design file.

    Returns
    -------
    (pandas.DataFrame, dict)
        the cases (``case_id`` + the 7 inputs) and the design metadata.

    Raises
    ------
    ParameterError
        One line naming the file and the problem: missing, not Parquet, not a design
        (no metadata), no or a mismatching vehicle identity (a design from before vehicles
        were data: upgrade it once), missing column, NaN, duplicate case id, a value
        outside the design's ±sigma σ range or the input's admissible range.
    """
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"design {path}: file not found")
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises ArrowInvalid, OSError ... for non-Parquet
        raise ParameterError(f"design {path}: not a readable Parquet file ({type(exc).__name__})") from None
    raw = (table.schema.metadata or {}).get(_META_KEY)
    if raw is None:
        raise ParameterError(f"design {path}: not a design file (no {_META_KEY.decode()} metadata); "
                             "make one with `frog design`")
    try:
        meta = json.loads(raw)
    except ValueError:
        raise ParameterError(f"design {path}: design metadata is not valid JSON") from None
    if not isinstance(meta, dict) or meta.get("format") != DESIGN_FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else None
        raise ParameterError(f"design {path}: unsupported design format {got!r}, expected {DESIGN_FORMAT!r}")
    df = table.to_pandas()
    _validate_table(df, meta, where=f"design {path}")
    # files written since the digest exists carry it: a flipped bit in a value that still
    # lies in range (Parquet pages carry no checksum by default) is caught here
    if "content_sha256" in meta and meta["content_sha256"] != _content_digest(df):
        raise ParameterError(f"design {path}: its cases do not match the checksum in its metadata "
                             "(corrupted or edited)")
    df = df[["case_id", *INPUT_NAMES]].reset_index(drop=True)
    df["case_id"] = df["case_id"].astype(np.int64)
    df.attrs["design"] = meta
    return df, meta


def design_digest(df) -> str:
    """SHA-256 of a design's cases (ids as int64, the 7 inputs as float64, row order kept):
    its identity, independent of the file's bytes and metadata (what ``content_sha256`` in
    a design file, ``design_digest`` in a run and ``design.digest`` in a dataset record)."""
    return _content_digest(df)


def _content_digest(df) -> str:
    """SHA-256 of the cases (ids as int64, the 7 inputs as float64, row order kept)."""
    import hashlib

    h = hashlib.sha256()
    h.update(np.ascontiguousarray(df["case_id"].to_numpy(np.int64)).tobytes())
    h.update(np.ascontiguousarray(df[list(INPUT_NAMES)].to_numpy(np.float64)).tobytes())
    return h.hexdigest()


def _validate_table(df, meta: dict, *, where: str) -> None:
    v = design_vehicle(meta, where)
    vehicle = v.name
    law = input_law_for(v, design_law(meta, where))
    try:
        sigma = check_number("sigma", meta.get("sigma"), 0.0, law.truncation_sigma, lo_open=True)
    except ParameterError as exc:
        raise ParameterError(f"{where}: metadata {exc}") from None
    missing = [c for c in ("case_id", *INPUT_NAMES) if c not in df.columns]
    if missing:
        raise ParameterError(f"{where}: missing column(s) {', '.join(missing)}")
    if len(df) == 0:
        raise ParameterError(f"{where}: no cases")
    if "n_cases" in meta and meta["n_cases"] != len(df):
        raise ParameterError(f"{where}: {len(df)} cases, metadata says {meta['n_cases']} (truncated?)")
    ids = df["case_id"].to_numpy()
    if not np.issubdtype(ids.dtype, np.integer):
        raise ParameterError(f"{where}: case_id must be integers, got {ids.dtype}")
    if ids.min() < 0 or np.unique(ids).size != ids.size:
        raise ParameterError(f"{where}: case_id must be unique non-negative integers")
    bounds = law.bounds(sigma)
    for name in INPUT_NAMES:
        col = np.asarray(df[name], dtype=float)
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            raise ParameterError(f"{where}: {name} is not a finite number in case {int(ids[bad[0]])}")
        lo, hi = bounds[name]
        tol = _RANGE_RTOL * max(abs(lo), abs(hi))
        bad = np.flatnonzero((col < lo - tol) | (col > hi + tol))
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"{where}: {name} = {col[i]:g} in case {int(ids[i])} is outside the "
                                 f"design range [{lo:g}, {hi:g}] (mean ± {sigma:g} sd for {vehicle})")
    _check_physical(df, where)
