"""The spot-check cases of ``frog validate`` and their solver runs (scheme:
:mod:`reliability.validate`)."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
from pathlib import Path

import numpy as np

from highfidelity.inputs import INPUT_NAMES, TRUNCATION_SIGMA
from highfidelity.params import ParameterError, check_number

from .tolerances import TAIL_SIGMA

log = logging.getLogger(__name__)

__all__ = ["spot_check_cases", "run_spot_checks"]


def spot_check_cases(vehicle, n: int, *, seed: int | np.random.Generator | None = 0,
                     law=None):
    """The ``n`` spot-check cases of ``vehicle`` (scheme: module docstring), drawn from
    ``law`` (an :class:`highfidelity.inputs.InputLaw`, the model's record; default the
    vehicle's default law), the tail cases at ±3 sd of it (or its truncation, if smaller).

    Returns
    -------
    pandas.DataFrame
        ``case_id`` 0 … n−1 and the 7 inputs; ``df.attrs["labels"]`` names every case
        (``"nominal"``, ``"speed_kmh +3σ"``, ``"random"``), ``df.attrs["z"]`` holds the
        inputs in standard deviations from the mean.
    """
    import pandas as pd

    from ..distributions import InputDistribution

    n = int(check_number("--spot-checks", n, 1, 10_000, integer=True))
    rng = np.random.default_rng(seed)
    dist = (InputDistribution.for_vehicle(vehicle) if law is None
            else InputDistribution.from_law(law))
    mean, sd = dist.means, dist.sds
    tail = min(TAIL_SIGMA, dist.truncation_sigma)
    n_random = n // 2
    n_tail = n - 1 - n_random
    x = np.empty((n, len(INPUT_NAMES)))
    labels = ["nominal"]
    x[0] = mean
    order = rng.permutation(len(INPUT_NAMES))
    if n_tail:
        x[1:1 + n_tail] = dist.sample(n_tail, method="mc", seed=rng)
    for k in range(n_tail):
        j = int(order[k % len(INPUT_NAMES)])
        sign = 1.0 if k % 2 == 0 else -1.0
        x[1 + k, j] = mean[j] + sign * tail * sd[j]
        labels.append(f"{INPUT_NAMES[j]} {'+' if sign > 0 else '−'}{tail:g}σ")
    if n_random:
        x[1 + n_tail:] = dist.sample(n_random, method="mc", seed=rng)
        labels.extend(["random"] * n_random)
    df = pd.DataFrame(x, columns=list(INPUT_NAMES))
    df.insert(0, "case_id", np.arange(n, dtype=np.int64))
    df.attrs["labels"] = labels
    df.attrs["z"] = np.where(sd > 0, (x - mean) / np.where(sd > 0, sd, 1.0), 0.0).tolist()
    df.attrs["input_law"] = dist.law.to_dict()  # JSON, as every attrs entry (pyarrow)
    return df


def _run_key(vehicle: str, df, settings, vehicle_sha256: str = "", turnout=None) -> str:
    """Identity of a spot-check run: the cases' inputs, vehicle (label and definition),
    solver settings and version, and the turnout where it is not the default — a rerun
    with the same ones reuses (and resumes) the same run directory."""
    from highfidelity import __version__
    from highfidelity.geometry.turnout import Turnout
    from highfidelity.lineage import current_numbers_digest

    h = hashlib.sha256()
    h.update(vehicle.encode())
    h.update(vehicle_sha256.encode())
    h.update(current_numbers_digest().encode())  # a solver with the same numbers: the same run
    h.update(np.ascontiguousarray(df[list(INPUT_NAMES)].to_numpy(np.float64)).tobytes())
    h.update(json.dumps(dataclasses.asdict(settings), sort_keys=True).encode())
    h.update(__version__.encode())
    if turnout is not None and turnout != Turnout.default():
        # the geometry file by its content: a run of another geometry is another run
        d = turnout.to_dict()
        path = d.pop("point_geometry_path", None)
        h.update(json.dumps(d, sort_keys=True).encode())
        if path is not None:
            h.update(Path(path).read_bytes())
    return f"{vehicle}-{h.hexdigest()[:12]}"


def _complete_dataset(run_dir: Path, n: int):
    """The run's dataset if it is complete (every case ok or failed), else None."""
    from highfidelity.runs.dataset import load_dataset

    if not (run_dir / "manifest.json").is_file():
        return None
    try:
        ds = load_dataset(run_dir)
    except ParameterError:
        return None
    return ds if len(ds) + len(ds.failures) == n else None


def run_spot_checks(vehicle: str, cases, runs_dir: str | Path, *, scheduler: str | None = None,
                    workers: int | None = None, settings=None, progress: bool = False,
                    definition=None, turnout=None):
    """Run the solver on ``cases`` (a :func:`spot_check_cases` frame) on Dask, for the
    vehicle labelled ``vehicle`` (``definition``: its Vehicle; default the preset it names).

    The cases become a design file in ``runs_dir/<vehicle>-<key>/`` and are run there by
    :func:`highfidelity.runs.generate.run_design` (durable parts, resumable, failures recorded);
    a complete run is reused without starting a cluster.  ``turnout`` is the solver's
    (default ``Turnout.default()``).

    Returns
    -------
    (Dataset, dict)
        the loaded dataset and the run summary (``None`` when reused).
    """
    from highfidelity import __version__
    from highfidelity.runs.dataset import load_dataset
    from highfidelity.runs.design import DESIGN_FORMAT, save_design, vehicle_meta
    from highfidelity.runs.generate import run_design
    from highfidelity.solver.runner import SolverSettings
    from highfidelity.vehicle.presets import resolve_vehicle, vehicle_digest

    settings = settings if settings is not None else SolverSettings()
    definition = resolve_vehicle(vehicle if definition is None else definition)
    run_dir = Path(runs_dir) / _run_key(vehicle, cases, settings, vehicle_digest(definition), turnout)
    n = len(cases)
    ds = _complete_dataset(run_dir, n)
    if ds is not None:
        log.info("%s: reusing the %d spot-check runs in %s", vehicle, n, run_dir)
        return ds, None
    run_dir.mkdir(parents=True, exist_ok=True)
    design = run_dir / "design.parquet"
    from highfidelity.inputs import InputLaw

    law = cases.attrs.get("input_law")
    law = None if law is None else InputLaw.from_dict(law)
    meta = {"format": DESIGN_FORMAT, "vehicle": definition.name, "method": "validation spot checks",
            "n": n, "sigma": TRUNCATION_SIGMA if law is None else law.truncation_sigma,
            "tail_sigma": TAIL_SIGMA, "labels": list(cases.attrs.get("labels", [])),
            "include_nominal": True, "solver_version": __version__, "seed": None,
            **vehicle_meta(definition, law)}
    table = cases[["case_id", *INPUT_NAMES]].copy()
    table.attrs = {}  # labels, z and the law are in ``meta``: pyarrow cannot store an InputLaw
    save_design(table, design, meta)
    summary = run_design(design, run_dir, scheduler=scheduler, workers=workers, settings=settings,
                         turnout=turnout, progress=progress,
                         command=f"frog validate ({vehicle} spot checks)")
    if not summary["complete"]:
        raise ParameterError(f"validate: {summary.get('n_missing')} {vehicle} spot check(s) got no "
                             f"result ({'; '.join(e['reason'] for e in summary['errors'][:2])}); "
                             "rerun the same command to compute them")
    return load_dataset(run_dir), summary
