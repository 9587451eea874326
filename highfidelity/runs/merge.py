"""One dataset from several runs of the same solver: an adaptive design's rounds.

An adaptive design (:mod:`surrogate.adaptive`) runs its cases in rounds, each round a
design file run by :func:`highfidelity.runs.generate.run_design` into its own directory
(``run_design`` pins one design per directory, so a round's cases resume there and
nowhere else).  :func:`merge_datasets` writes the union as one dataset in the format
``run_design`` produces — ``cases.parquet``, ``failures.parquet``, ``manifest.json``
(:mod:`highfidelity.runs.dataset`) — for the union design file, so everything that reads
a dataset (``train-surrogate``, ``frog validate``'s comparison, a study's stages) reads
it unchanged.  The rows are copied as stored (no value is recomputed); the runs must share
the solver (version and source digest), vehicle definition (``vehicle_sha256``) and input
law, turnout, solver settings, output sections and rainflow floor, and together hold every case of the union design once.

:func:`subset_dataset` is the in-memory counterpart: the rows of given case ids of a
loaded dataset (the held-out check runs of an adaptive design, for instance).
"""
from __future__ import annotations

import dataclasses
import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..lineage import records_agree
from ..params import ParameterError
from .dataset import CASES_FILE, FAILURES_FILE, Dataset, load_dataset, sha256_file, write_dataset
from .generate import _timing  # the run manifest's timing block, as generate writes it

__all__ = ["merge_datasets", "subset_dataset", "SHARED_KEYS"]

#: Manifest entries the merged runs must agree on.
SHARED_KEYS = ("solver_version", "solver_source_sha256", "vehicle", "vehicle_sha256", "input_law",
               "turnout", "solver_settings", "sections_m", "cycle_floor_mpa", "dt_s",
               "sections_rail")


def merge_datasets(directories: Sequence[str | Path], design_path: str | Path,
                   out_dir: str | Path, *, command: str = "merge_datasets",
                   extra: dict[str, Any] | None = None) -> Path:
    """Write the union of the datasets in ``directories`` as one dataset in ``out_dir``.

    Parameters
    ----------
    directories : dataset directories (each complete, as ``run_design`` leaves it)
    design_path : the union design file (:func:`highfidelity.runs.design.save_design`):
        its cases must be exactly the datasets' cases (ok and failed), each once
    out_dir : where the merged dataset is written (atomically, file by file)
    command : recorded in the manifest
    extra : further manifest entries (JSON-able)

    Returns
    -------
    Path of the merged dataset (it is loaded back once to check it).
    """
    import pyarrow.parquet as pq

    from .design import design_coverage, design_law, load_design

    if not directories:
        raise ParameterError("merge: no dataset to merge")
    datasets = [load_dataset(d) for d in directories]
    first = datasets[0].manifest
    for ds in datasets[1:]:
        for key in SHARED_KEYS:  # the solver digest by its numbers (highfidelity/lineage.py)
            if not records_agree(key, ds.manifest.get(key), first.get(key)):
                raise ParameterError(f"merge: {ds.path} differs from {datasets[0].path} in {key}; "
                                     "only runs of one solver, vehicle, turnout and settings merge")
    rows: list[dict] = []
    failures: list[dict] = []
    for ds in datasets:
        rows.extend(pq.read_table(ds.path / CASES_FILE).to_pylist())
        failures.extend(pq.read_table(ds.path / FAILURES_FILE).to_pylist())
    ids = [int(r["case_id"]) for r in rows] + [int(f["case_id"]) for f in failures]
    if len(set(ids)) != len(ids):
        raise ParameterError("merge: a case id occurs in more than one of the runs")
    df, meta = load_design(design_path)
    if set(ids) != set(int(i) for i in df["case_id"]):
        raise ParameterError(f"merge: the runs hold {len(ids)} cases, the design {design_path} "
                             f"{len(df)}; they must be the same cases")
    if meta.get("vehicle") != first["vehicle"].get("name") or \
            meta.get("vehicle_sha256") != first.get("vehicle_sha256"):
        raise ParameterError(f"merge: the design is for {meta.get('vehicle')!r} (vehicle_sha256 "
                             f"{str(meta.get('vehicle_sha256'))[:12]}…), the runs for "
                             f"{first['vehicle'].get('name')!r} "
                             f"({str(first.get('vehicle_sha256'))[:12]}…)")
    design_path = Path(design_path)
    walls = [float(r["wall_s"]) for r in rows]
    keep = {k: first[k] for k in SHARED_KEYS if k in first}
    design_meta = {k: v for k, v in meta.items() if k != "coverage"}
    manifest = {
        **keep,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": command,
        "design": {**design_meta, "file": design_path.name, "sha256": sha256_file(design_path),
                   "digest": meta.get("content_sha256"), "n_design": int(len(df)),
                   "coverage": design_coverage(df, design_law(meta))},
        "seeds": {"design": meta.get("seed")},
        "columns": first.get("columns", {}),
        "timing": {"wall_s": _timing(walls)},
        "run": {"design_digest": meta.get("content_sha256"), "n_design": int(len(df))},
        "sessions": [s for ds in datasets for s in ds.manifest.get("sessions", [])],
        "merged_from": [{"path": str(ds.path), "sha256": ds.checksum, "n_cases": len(ds),
                         "n_failed": len(ds.failures)} for ds in datasets],
        **(extra or {}),
    }
    out = write_dataset(out_dir, rows, failures, manifest)
    load_dataset(out)  # what was written must load
    return out


def subset_dataset(dataset: Dataset, case_ids, *, name: str | None = None) -> Dataset:
    """The rows of ``dataset`` whose case id is in ``case_ids`` (in the dataset's order),
    as an in-memory :class:`~highfidelity.runs.dataset.Dataset` with the same manifest
    (its checksum entry names the subset, so it is never taken for the whole)."""
    want = np.isin(dataset.case_ids, np.asarray(list(case_ids), dtype=np.int64))
    idx = np.flatnonzero(want)
    if idx.size == 0:
        raise ParameterError(f"dataset {dataset.path}: none of the asked case ids is in it")
    manifest = json.loads(json.dumps(dataset.manifest))
    tag = f"subset-{idx.size}-of-{dataset.checksum[:16]}"
    manifest["sha256"] = dict(manifest.get("sha256", {}), **{CASES_FILE: tag})
    manifest["subset"] = {"of": str(dataset.path), "n_cases": int(idx.size), "name": name}
    return dataclasses.replace(
        dataset, manifest=manifest, case_ids=dataset.case_ids[idx], inputs=dataset.inputs[idx],
        peak_stress_mpa=dataset.peak_stress_mpa[idx], min_stress_mpa=dataset.min_stress_mpa[idx],
        cycles=[dataset.cycles[i] for i in idx], wall_s=dataset.wall_s[idx], failures=[],
        diagnostics=(None if dataset.diagnostics is None else
                     {k: v[idx] for k, v in dataset.diagnostics.items()}))
