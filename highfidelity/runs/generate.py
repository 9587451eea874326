# Size: over 500 lines: the resumable Dask generation: worker task, part files, run file, consolidation.
"""Run the solver over a design on Dask distributed, losing nothing, and build the dataset.

``run_design(design, out_dir)`` is the library call behind ``frog generate``:

* **Cluster.**  No scheduler → a ``LocalCluster`` of ``workers`` processes (default one
  per core) with one thread each (the solver is a serial numba loop; the nanny pins
  OMP/MKL/OpenBLAS to one thread) and Dask's housekeeping slowed (:data:`LOCAL_CLUSTER_CONFIG`);
  ``scheduler="tcp://host:port"`` → an existing cluster.  Cases are submitted longest
  passage (lowest speed) first.
* **Build once.**  Every case is a small task (a case dict in, a row dict out).  A worker
  process keeps the compiled :class:`~highfidelity.solver.runner.Solver` in a module-level
  cache keyed by (vehicle definition, turnout, settings), so it builds the track model and
  contact tables once and reuses them for every case it runs.  The vehicle travels as its
  definition (the design records it), so a vehicle file's design runs on any worker.
* **Durable, resumable.**  The client writes every finished case as its own file under
  ``out_dir/parts/`` the moment it completes — ``case-NNNNNNNN.ok.parquet`` (one row) or
  ``case-NNNNNNNN.failed.json`` (the reason) — by writing a temporary file, ``fsync`` and
  ``os.replace``, so a part either exists whole or not at all.  A rerun of the same
  command lists the parts and submits only the cases that have none, so a crash, Ctrl-C
  or ``kill -9`` loses at most the cases in flight and no case is ever written twice.
  ``out_dir/run.json`` pins the design (a digest of its content), the vehicle definition
  (``vehicle_sha256``), the solver version, turnout and settings: a rerun with anything
  different is refused rather than mixed.
* **Failures.**  A case whose run raises :class:`~highfidelity.solver.runner.SimulationError`
  or :class:`~highfidelity.params.ParameterError` (unstable, invalid) is recorded with its
  reason and never written as data; ``retry_failed=True`` submits those again.  A task
  that dies with its worker is rescheduled by the Dask scheduler (up to
  ``distributed.scheduler.allowed-failures`` times) and the nanny restarts the worker;
  other exceptions are retried ``TASK_RETRIES`` times.  A case still without a result
  after that is reported as an error (no part), so the next rerun tries it again.
* **Consolidation.**  When every case of the design has a part, the parts become the
  dataset (:func:`highfidelity.runs.dataset.write_dataset`: ``cases.parquet``,
  ``failures.parquet``, ``manifest.json``).  The parts stay (they are the durable record);
  a rerun of a complete run does nothing.

The library logs; only the optional tqdm progress bar (stderr) is drawn here.
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import logging
import os
import shlex
import socket
import sys
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from ..inputs import INPUT_NAMES
from ..params import ParameterError, atomic_open, check_number, did_you_mean, read_toml
from .dataset import (DIAGNOSTIC_COLUMNS, MANIFEST_FILE, atomic_write_text, load_dataset, sha256_file,
                      write_dataset)

log = logging.getLogger(__name__)

__all__ = ["run_design", "run_case", "cached_solver", "load_settings", "open_client", "LOCAL_CLUSTER_CONFIG",
           "PARTS_DIR", "RUN_FILE", "TASK_RETRIES"]

PARTS_DIR = "parts"
RUN_FILE = "run.json"
RUN_FORMAT = "frog-fatigue/generate-run/1"
#: Dask retries of a task that raised something other than a case failure
TASK_RETRIES = 2
_OK_SUFFIX = ".ok.parquet"
_FAILED_SUFFIX = ".failed.json"


# ====================================================================== worker side ==
#: per worker process: (vehicle, turnout JSON, settings JSON) → Solver.  A few entries
#: at most (one per design being run); a worker is a separate process, so no locking.
_SOLVERS: dict[tuple[str, str, str], Any] = {}
_MAX_SOLVERS = 4


def _vehicle_of(vehicle: str):
    """A task's vehicle: the JSON of its definition (what :func:`run_design` sends) or a
    preset name / alias."""
    if vehicle.lstrip().startswith("{"):
        from ..vehicle.model import Vehicle

        return Vehicle.from_dict(json.loads(vehicle))
    return vehicle


def _worker_solver(vehicle: str, turnout_json: str, settings_json: str):
    """The cached solver of this worker process, built on first use; (solver, build_s)."""
    key = (vehicle, turnout_json, settings_json)
    solver = _SOLVERS.get(key)
    if solver is not None:
        return solver, 0.0
    from ..geometry.turnout import Turnout
    from ..solver.runner import Solver, SolverSettings

    t0 = time.perf_counter()
    turnout = Turnout.from_dict(json.loads(turnout_json))
    solver = Solver(_vehicle_of(vehicle), turnout, SolverSettings(**json.loads(settings_json)))
    if len(_SOLVERS) >= _MAX_SOLVERS:
        _SOLVERS.pop(next(iter(_SOLVERS)))
    _SOLVERS[key] = solver
    return solver, time.perf_counter() - t0


def cached_solver(vehicle, turnout=None, settings=None):
    """This process's solver of a vehicle (a Vehicle, preset or alias), turnout and
    settings from the same cache the tasks use: built once per process, shared with the
    cases an in-process worker runs (a study's report reuses its stages' solver)."""
    from dataclasses import asdict

    from ..geometry.turnout import Turnout
    from ..solver.runner import SolverSettings
    from ..vehicle.presets import resolve_vehicle

    v = resolve_vehicle(vehicle)
    t = Turnout.default() if turnout is None else turnout
    st = SolverSettings() if settings is None else settings
    return _worker_solver(json.dumps(v.to_dict(), sort_keys=True),
                          json.dumps(t.to_dict(), sort_keys=True),
                          json.dumps(asdict(st), sort_keys=True))[0]


def run_case(case: dict[str, Any], vehicle: str, turnout_json: str, settings_json: str,
             cycle_floor_mpa: float = 0.0) -> dict[str, Any]:
    """One task: run one design row on this worker's cached solver.  ``vehicle`` is the
    JSON of the vehicle's definition (``Vehicle.to_dict()``) or a preset name / alias.

    Returns a row dict with ``status`` ``"ok"`` (peak/min stress and rainflow cycles of
    the point-rail output sections, timings) or ``"failed"`` (``reason``) when the case
    itself is invalid or its run unstable.  Anything else (a bug, a broken turnout file)
    raises, so Dask retries it and the client reports it without recording the case.

    ``cycle_floor_mpa`` > 0 drops rainflow cycles with a smaller range (a compact
    equivalent: with a Basquin slope m ≥ 3 a 0.5 MPa cycle does < 1e-6 of the damage of a
    50 MPa one); 0 keeps every cycle.
    """
    from ..solver.runner import SimulationError
    from ..vehicle.case import Case

    t0 = time.perf_counter()
    solver, build_s = _worker_solver(vehicle, turnout_json, settings_json)
    base = {"case_id": int(case["case_id"]), **{n: float(case[n]) for n in INPUT_NAMES},
            "worker": f"{socket.gethostname()}:{os.getpid()}", "build_s": build_s}
    cpu0 = time.process_time()
    try:
        passage = solver.run(Case.from_mapping(case, vehicle=solver.base_vehicle))
    except (SimulationError, ParameterError) as exc:
        return {**base, "status": "failed", "reason": f"{type(exc).__name__}: {exc}",
                "task_s": time.perf_counter() - t0 - build_s}
    nh = solver.n_hist
    cycles = [passage.cycles_of(i) for i in range(nh)]
    if cycle_floor_mpa > 0:
        cycles = [tuple(a[c[0] >= cycle_floor_mpa] for a in c) for c in cycles]
    return {
        **base, "status": "ok",
        "peak_stress_mpa": passage.peak_stress_mpa[:nh].tolist(),
        "min_stress_mpa": passage.min_stress_mpa[:nh].tolist(),
        "cycles_ranges_mpa": [c[0].tolist() for c in cycles],
        "cycles_means_mpa": [c[1].tolist() for c in cycles],
        "cycles_counts": [c[2].tolist() for c in cycles],
        **passage.diagnostics(),
        "sections_m": passage.section_x_m[:nh].tolist(),
        "dt_s": float(passage.meta["dt_s"]), "steps": int(passage.meta["steps"]),
        "wall_s": float(passage.meta["wall_s"]),
        # CPU seconds of the run: cpu_s / wall_s < 1 means the core was shared
        "cpu_s": time.process_time() - cpu0,
        "task_s": time.perf_counter() - t0 - build_s,
    }


# ======================================================================= part files ==
def _part_schema():
    import pyarrow as pa

    f64, lst = pa.float64(), pa.list_(pa.float64())
    fields = [("case_id", pa.int64()), *[(n, f64) for n in INPUT_NAMES],
              ("peak_stress_mpa", lst), ("min_stress_mpa", lst),
              ("cycles_ranges_mpa", pa.list_(lst)), ("cycles_means_mpa", pa.list_(lst)),
              ("cycles_counts", pa.list_(lst)), *[(n, f64) for n in DIAGNOSTIC_COLUMNS],
              ("sections_m", lst), ("dt_s", f64),
              ("steps", pa.int64()), ("wall_s", f64), ("cpu_s", f64), ("task_s", f64), ("build_s", f64),
              ("worker", pa.string())]
    return pa.schema(fields)


def _part_name(case_id: int, suffix: str) -> str:
    return f"case-{case_id:08d}{suffix}"


def _write_ok_part(parts: Path, row: dict[str, Any]) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = _part_schema()
    table = pa.Table.from_pylist([{k: row[k] for k in schema.names}], schema=schema)
    path = parts / _part_name(row["case_id"], _OK_SUFFIX)
    with atomic_open(path, "wb", sync_dir=True) as f:  # no temporary left on error or Ctrl-C
        pq.write_table(table, f)
    return path


def _write_failed_part(parts: Path, row: dict[str, Any]) -> Path:
    keep = ("case_id", *INPUT_NAMES, "reason", "worker", "task_s")
    path = parts / _part_name(row["case_id"], _FAILED_SUFFIX)
    atomic_write_text(path, json.dumps({k: row[k] for k in keep if k in row}, allow_nan=False))
    return path


def _scan_parts(parts: Path) -> tuple[dict[int, Path], dict[int, Path]]:
    """(ok, failed) part files by case id; stale temporaries and unreadable parts removed."""
    import pyarrow.parquet as pq

    ok: dict[int, Path] = {}
    failed: dict[int, Path] = {}
    if not parts.is_dir():
        return ok, failed
    for p in sorted(parts.iterdir()):
        name = p.name
        if name.startswith("."):  # a temporary left by a killed run: never a part
            p.unlink(missing_ok=True)
            continue
        for suffix, store in ((_OK_SUFFIX, ok), (_FAILED_SUFFIX, failed)):
            if name.startswith("case-") and name.endswith(suffix):
                try:
                    cid = int(name[5:-len(suffix)])
                    if suffix == _OK_SUFFIX:
                        pq.read_metadata(p)
                    else:
                        json.loads(p.read_text())
                except Exception as exc:  # noqa: BLE001 - any damage (pyarrow, JSON, OS errors)
                    log.warning("part %s is unreadable (%s); its case will be recomputed",
                                p, type(exc).__name__)
                    p.unlink(missing_ok=True)
                    break
                store[cid] = p
                break
    for cid in set(ok) & set(failed):  # a retried failure that later succeeded
        failed.pop(cid).unlink(missing_ok=True)
    return ok, failed


def _read_ok_part(path: Path) -> dict[str, Any]:
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(path).to_pylist()
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
        raise ParameterError(f"part {path}: unreadable ({type(exc).__name__}); delete it and rerun") from None
    if len(rows) != 1:
        raise ParameterError(f"part {path}: expected one row, found {len(rows)}; delete it and rerun")
    return rows[0]


# ======================================================================== settings ==
def load_settings(path: str | Path | None):
    """:class:`~highfidelity.solver.runner.SolverSettings` from a TOML file (``[settings]`` table
    or top-level keys); keys not given keep the defaults, unknown keys get a hint."""

    from ..solver.runner import SolverSettings

    if path is None:
        return SolverSettings()
    path = Path(path)
    data = read_toml(path)
    data = data.get("settings", data)
    if not isinstance(data, dict):
        raise ParameterError(f"settings: expected a table of keys, got {type(data).__name__}")
    names = [f.name for f in dataclasses.fields(SolverSettings)]
    for key in data:
        if key not in names:
            raise ParameterError(f"settings: unknown key {key!r}{did_you_mean(key, names)}")
    try:
        return SolverSettings(**data)
    except TypeError as exc:
        raise ParameterError(f"settings: {exc}") from None


def _settings_dict(settings) -> dict[str, Any]:
    return dataclasses.asdict(settings)


def _design_digest(df) -> str:
    """SHA-256 of the design's content (ids and values), independent of the file's bytes."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(df["case_id"].to_numpy(np.int64)).tobytes())
    h.update(np.ascontiguousarray(df[list(INPUT_NAMES)].to_numpy(np.float64)).tobytes())
    return h.hexdigest()


# ========================================================================= the run ==
#: Dask settings of the local clusters :func:`open_client` starts (an existing cluster
#: keeps its own).  An idle local cluster of 2 workers with Dask's defaults used 18–21 %
#: of a core (driver 7–9 %, each worker 5–6 %; 2026-12-21, docs/performance.md), taken
#: from the solver when the workers hold every core; with these 3 %.  The profiler and
#: tick values are those distributed's own cluster tests use
#: (``distributed.utils_test.config_for_cluster_tests``).
LOCAL_CLUSTER_CONFIG = {
    # the statistical profiler samples every worker thread every 10 ms for the dashboard's
    # profile page; a case is one numba call that holds the GIL, nothing to profile
    "distributed.worker.profile.enabled": False,
    # the event-loop health check (default every 20 ms in the scheduler, each nanny and
    # worker) only warns of a blocked loop; a worker's loop is blocked for every passage
    "distributed.admin.tick.interval": "500ms",
    # psutil CPU/memory/network samples for the dashboard (default 500 ms)
    "distributed.admin.system-monitor.interval": "2s",
    # spill/pause/terminate checks of worker memory (default 100 ms); a case's memory is
    # a few MB and grows over seconds, not milliseconds
    "distributed.worker.memory.monitor-interval": "500ms",
}


def _default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def open_client(scheduler: str | None, workers: int | None):
    """(client, n_workers, description); a LocalCluster is started and always closed."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise ParameterError("workers: give --workers only without --scheduler "
                                 "(an existing cluster has its own workers)")
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"scheduler: cannot connect to {scheduler!r} ({type(exc).__name__})") from None
        try:
            n = len(client.scheduler_info().get("workers", {}))
            yield client, n, scheduler
        finally:
            client.close()
        return
    k = _default_workers() if workers is None else int(check_number("workers", workers, 1, 4096, integer=True))
    import dask

    # The scheduler always serves HTTP (health, metrics; the dashboard when bokeh is
    # installed); a fixed port (8787) would collide with any other cluster on this host.
    # LOCAL_CLUSTER_CONFIG: the scheduler and the nannies (in this process) read it when
    # they are built, so it is set for that only (the rest of this process keeps its own
    # Dask configuration); each nanny also hands it (``config=``, dotted keys: applied
    # over the defaults) to every worker process it starts, a restarted one included.
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        cluster = LocalCluster(n_workers=k, threads_per_worker=1, processes=True,
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
                               config=dict(LOCAL_CLUSTER_CONFIG))
    with cluster, Client(cluster) as client:
        from .worker_lifetime import DieWithDriver  # imports distributed: only here

        client.register_plugin(DieWithDriver(os.getpid()))
        yield client, k, f"local cluster of {k} processes"


def _run_info(design_path: Path, df, meta, turnout, settings, cycle_floor_mpa: float) -> dict[str, Any]:
    from .. import __version__, solver_source_digest

    return {
        "format": RUN_FORMAT, "design_file": str(design_path), "design_digest": _design_digest(df),
        "vehicle": meta["vehicle"], "vehicle_sha256": meta["vehicle_sha256"],
        "n_design": int(len(df)), "solver_version": __version__,
        "solver_source_sha256": solver_source_digest(),
        "turnout": turnout.to_dict(), "settings": _settings_dict(settings),
        "cycle_floor_mpa": cycle_floor_mpa,
    }


def _check_run_file(out: Path, info: dict[str, Any]) -> dict[str, Any]:
    """Create ``run.json`` or check that the one there is for the same design and solver."""
    path = out / RUN_FILE
    if path.is_file():
        try:
            old = json.loads(path.read_text())
        except ValueError:
            raise ParameterError(f"{path}: not valid JSON (damaged); use a new --out") from None
        from ..lineage import records_agree

        for key in ("format", "design_digest", "vehicle", "vehicle_sha256", "solver_version",
                    "solver_source_sha256", "turnout", "settings", "cycle_floor_mpa"):
            if not records_agree(key, old.get(key), info[key]):
                raise ParameterError(
                    f"out {out}: holds a run with a different {key} than this one; "
                    "rerun with the original design and settings, or use a new --out")
        info = dict(info, sessions=old.get("sessions", []))
    else:
        if any(out.glob(f"{PARTS_DIR}/case-*")):
            raise ParameterError(f"out {out}: holds parts but no {RUN_FILE}; use a new --out")
        info = dict(info, sessions=[])
    return info


def _dataset_is_current(out: Path, run_info: dict[str, Any], ids: set[int],
                        ok: dict[int, Path], failed: dict[int, Path]) -> bool:
    if not (out / MANIFEST_FILE).is_file():
        return False
    try:
        ds = load_dataset(out)
    except ParameterError as exc:
        log.info("existing dataset in %s is not usable (%s); it will be rewritten", out, exc)
        return False
    run = ds.manifest.get("run", {})
    if run.get("design_digest") != run_info["design_digest"]:
        return False
    ds_ok = set(int(i) for i in ds.case_ids)
    ds_failed = set(int(f["case_id"]) for f in ds.failures)
    # every case is in the dataset, and no part is newer than what the dataset holds
    return ds_ok | ds_failed == ids and set(ok) <= ds_ok and set(failed) <= ds_failed


def _timing(values: list[float]) -> dict[str, Any]:
    if not values:
        return {"n": 0, "mean_s": None, "median_s": None, "min_s": None, "max_s": None, "total_s": 0.0}
    a = np.asarray(values, dtype=float)
    return {"n": int(a.size), "mean_s": round(float(a.mean()), 4), "median_s": round(float(np.median(a)), 4),
            "min_s": round(float(a.min()), 4), "max_s": round(float(a.max()), 4),
            "total_s": round(float(a.sum()), 3)}


def _consolidate(out: Path, design_path: Path, df, meta, run_info, ok, failed, turnout,
                 command: str, vehicle) -> Path:
    from .design import design_coverage, design_law

    rows, sections, dt_s = [], None, None
    for cid in sorted(ok):
        part = _read_ok_part(ok[cid])
        s = np.asarray(part["sections_m"], dtype=float)
        if sections is None:
            sections, dt_s = s, part["dt_s"]
        elif s.shape != sections.shape or not np.allclose(s, sections, rtol=0, atol=1e-9):
            raise ParameterError(f"part {ok[cid]}: output sections differ from the other parts "
                                 "(parts from another solver?); delete it and rerun")
        rows.append(part)
    failures = []
    for cid in sorted(failed):
        rec = json.loads(failed[cid].read_text())
        failures.append({"case_id": int(rec["case_id"]), **{n: float(rec[n]) for n in INPUT_NAMES},
                         "reason": str(rec["reason"])})
    if sections is None:
        # every case failed: the sections come from the track model (no time loop needed)
        from ..solver.runner import Solver, SolverSettings

        solver = Solver(vehicle, turnout, SolverSettings(**run_info["settings"]))
        sections = solver.section_x_m[:solver.n_hist]
        dt_s = solver.dt_s
    design_meta = {k: v for k, v in meta.items() if k != "coverage"}
    manifest = {
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": command,
        "solver_version": run_info["solver_version"],
        "solver_source_sha256": run_info["solver_source_sha256"],
        "design": {**design_meta, "file": design_path.name, "sha256": sha256_file(design_path),
                   "digest": run_info["design_digest"], "n_design": int(len(df)),
                   "coverage": design_coverage(df, design_law(meta))},
        "seeds": {"design": meta.get("seed")},
        "vehicle": vehicle.to_dict(),
        "vehicle_sha256": meta["vehicle_sha256"],
        "input_law": meta["input_law"],
        "turnout": run_info["turnout"],
        "solver_settings": run_info["settings"],
        "dt_s": dt_s,
        "sections_rail": "point",
        "cycle_floor_mpa": run_info["cycle_floor_mpa"],
        "sections_m": [round(float(x), 9) for x in sections],
        "columns": {
            "peak_stress_mpa": "max over the passage of the rail-bottom stress per section, MPa",
            "min_stress_mpa": "min over the passage of the rail-bottom stress per section, MPa",
            "cycles_ranges_mpa": "rainflow (ASTM E1049-85) cycle ranges per section, MPa",
            "cycles_means_mpa": "rainflow cycle means per section, MPa",
            "cycles_counts": "rainflow cycle counts per section (1 full, 0.5 half cycle)",
            "max_wheel_flight_ms": "longest time any wheel was off every rail, ms",
            "peak_wheel_load_factor": "largest vertical load on a frog-side rail / static wheel load",
            "peak_wheel_load_20hz_factor": "largest frog-side wheel load Q (sum over the rails it "
                                           "touches) low-passed at 20 Hz (EN 14363; zero-phase "
                                           "4th order) / static wheel load",
            "transfer_start_x_m": "x where the point rail first carries 5 % of the leading "
                                  "frog-side wheel's static load (null: never)",
            "wall_s": "solver wall time of the case, s",
        },
        "timing": {"wall_s": _timing([r["wall_s"] for r in rows]),
                   "task_s": _timing([r["task_s"] for r in rows])},
        "run": {k: run_info[k] for k in ("design_digest", "n_design")},
        "sessions": run_info.get("sessions", []),
    }
    data_rows = [{k: r[k] for k in ("case_id", *INPUT_NAMES, "peak_stress_mpa", "min_stress_mpa",
                                    "cycles_ranges_mpa", "cycles_means_mpa", "cycles_counts",
                                    *DIAGNOSTIC_COLUMNS, "wall_s")}
                 for r in rows]
    path = write_dataset(out, data_rows, failures, manifest)
    load_dataset(out)  # what was written must load
    return path


def run_design(design_path: str | Path, out_dir: str | Path, *, scheduler: str | None = None,
               workers: int | None = None, settings=None, turnout=None, progress: bool = True,
               retry_failed: bool = False, cycle_floor_mpa: float = 0.0,
               command: str | None = None) -> dict[str, Any]:
    # Long: the resume logic (scan parts, check run.json, compute, consolidate) in one place, so every crash point is visibly handled.
    """Run every case of a design that has no result yet, then write the dataset.

    Parameters
    ----------
    design_path : a design file (:func:`highfidelity.runs.design.save_design`)
    out_dir : run directory: ``parts/``, ``run.json`` and, when complete, the dataset
    scheduler : address of an existing Dask scheduler (``tcp://host:port``); ``None`` →
        a local cluster of ``workers`` processes (default: one per available core)
    workers : local worker processes (only without ``scheduler``)
    settings : :class:`~highfidelity.solver.runner.SolverSettings` (default: production)
    turnout : :class:`~highfidelity.geometry.turnout.Turnout` (default: ``Turnout.default()``)
    progress : draw a tqdm progress bar (done / failed / remaining, ETA) on stderr
    retry_failed : also resubmit cases recorded as failed
    cycle_floor_mpa : drop rainflow cycles with a smaller range (0: keep all; see
        :func:`run_case`); part of the run's identity, recorded in the manifest
    command : the command line recorded in the manifest (default: ``sys.argv``)

    Returns
    -------
    dict
        ``complete`` (every case has a result and the dataset was written), counts
        ``n_design``, ``n_ok``, ``n_failed``, ``n_skipped`` (already done before this
        call), ``n_computed`` (this call), ``errors`` (cases left without result:
        ``case_id``, ``reason``), ``dataset`` (its path or None), ``wall_s``,
        ``cases_per_minute`` (this call), ``workers``, ``cluster``, ``timing``.

    Notes
    -----
    Dask starts local workers with the ``spawn`` method, so a *script* calling this
    function must do so under ``if __name__ == "__main__":`` (``frog generate`` does).
    """
    from ..geometry.turnout import Turnout
    from ..solver.runner import SolverSettings
    from .design import design_vehicle, load_design

    t_start = time.perf_counter()
    # argument checks first: a bad value must not leave a run directory behind
    if workers is not None:
        workers = int(check_number("workers", workers, 1, 4096, integer=True))
    cycle_floor_mpa = check_number("cycle_floor_mpa", cycle_floor_mpa, 0.0, 10.0)
    design_path = Path(design_path)
    out = Path(out_dir)
    df, meta = load_design(design_path)
    vehicle_def = design_vehicle(meta, f"design {design_path}")
    vehicle = vehicle_def.name
    settings = SolverSettings() if settings is None else settings
    turnout = Turnout.default() if turnout is None else turnout
    command = command if command is not None else shlex.join(sys.argv)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"out {out}: exists and is not a directory")
    parts = out / PARTS_DIR
    parts.mkdir(parents=True, exist_ok=True)
    run_info = _check_run_file(out, _run_info(design_path, df, meta, turnout, settings, cycle_floor_mpa))

    ids = set(int(i) for i in df["case_id"])
    ok, failed = _scan_parts(parts)
    stray = (set(ok) | set(failed)) - ids
    for cid in stray:  # cannot happen with an intact run.json; never consolidate them
        log.warning("part for case %d is not in the design; ignored", cid)
        ok.pop(cid, None)
        failed.pop(cid, None)
    summary: dict[str, Any] = {"design": str(design_path), "out": str(out), "vehicle": vehicle,
                               "vehicle_sha256": meta["vehicle_sha256"],
                               "n_design": len(ids), "errors": [], "n_computed": 0}
    if _dataset_is_current(out, run_info, ids, ok, failed):
        ds = load_dataset(out)
        if not (retry_failed and ds.failures):
            log.info("dataset in %s is already complete", out)
            return {**summary, "complete": True, "dataset": str(out), "n_ok": len(ds),
                    "n_failed": len(ds.failures), "n_skipped": len(ids), "n_missing": 0,
                    "wall_s": round(time.perf_counter() - t_start, 3), "cases_per_minute": None,
                    "workers": 0, "cluster": None, "timing": {}}
        if not (set(ok) | set(failed)):
            raise ParameterError(f"out {out}: its {PARTS_DIR}/ was removed; failed cases of a consolidated "
                                 "dataset cannot be retried in place, use a new --out")

    done = set(ok) | (set() if retry_failed else set(failed))
    # Longest passages first, so the run does not end on one worker finishing a long case
    # while the others idle (longest-processing-time-first order).  Assumption: a case's
    # cost is its number of time steps, the fixed passage length over speed · dt (exactly
    # ∝ 1 / speed_kmh for one design's settings; solver wall time correlates 0.96 with it,
    # 2026-12-21).  Dask runs the tasks in submission order; the order changes no result.
    todo = df[~df["case_id"].isin(done)].sort_values(["speed_kmh", "case_id"], kind="stable")
    summary["n_skipped"] = len(done)
    n_workers, cluster_desc, wall_rows = 0, None, []
    t_loop = time.perf_counter()
    if len(todo):
        run_info["sessions"].append({"started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                                     "command": command, "n_todo": int(len(todo))})
        atomic_write_text(out / RUN_FILE, json.dumps(run_info, indent=2, allow_nan=False))
        log.info("design %s: %d cases, %d already done, %d to run", design_path, len(ids),
                 len(done), len(todo))
        turnout_json = json.dumps(run_info["turnout"], sort_keys=True)
        settings_json = json.dumps(run_info["settings"], sort_keys=True)
        vehicle_json = json.dumps(vehicle_def.to_dict(), sort_keys=True)
        with open_client(scheduler, workers) as (client, n_workers, cluster_desc):
            wall_rows = _compute(client, todo, (vehicle_json, turnout_json, settings_json, cycle_floor_mpa),
                                 parts, ok, failed, summary, progress, n_total=len(ids), label=vehicle)
    else:
        atomic_write_text(out / RUN_FILE, json.dumps(run_info, indent=2, allow_nan=False))
    loop_s = time.perf_counter() - t_loop

    ok, failed = _scan_parts(parts)
    missing = ids - set(ok) - set(failed)
    summary.update(n_ok=len(ok), n_failed=len(failed), workers=n_workers, cluster=cluster_desc,
                   timing=_timing(wall_rows))
    summary["cases_per_minute"] = (round(60.0 * summary["n_computed"] / loop_s, 3)
                                   if summary["n_computed"] and loop_s > 0 else None)
    if missing:
        summary.update(complete=False, dataset=None, n_missing=len(missing))
        log.warning("%d case(s) still without a result; rerun the same command to compute them",
                    len(missing))
    else:
        _consolidate(out, design_path, df, meta, run_info, ok, failed, turnout, command, vehicle_def)
        summary.update(complete=True, dataset=str(out), n_missing=0)
        log.info("dataset written to %s: %d cases, %d failed", out, len(ok), len(failed))
    summary["wall_s"] = round(time.perf_counter() - t_start, 3)
    return summary


def _compute(client, todo, task_args: tuple, parts: Path, ok: dict, failed: dict, summary: dict,
             progress: bool, n_total: int, label: str = "") -> list[float]:
    """Submit ``todo``, write every result as it completes; returns the solver wall times."""
    from distributed import as_completed
    from tqdm import tqdm

    n_ok = len(ok)
    n_failed = len(failed) - sum(1 for c in todo["case_id"] if int(c) in failed)  # retried ones
    futures = {}  # Future → case id; a future is dropped as soon as its part is written
    for row in todo.to_dict("records"):
        case = {"case_id": int(row["case_id"]), **{n: float(row[n]) for n in INPUT_NAMES}}
        fut = client.submit(run_case, case, *task_args,
                            key=f"frog-case-{case['case_id']:08d}-{os.urandom(4).hex()}",
                            retries=TASK_RETRIES, pure=False)
        futures[fut] = case["case_id"]
    walls: list[float] = []
    n_todo = len(futures)
    bar = tqdm(total=n_total, initial=n_total - n_todo, unit="case", desc=f"generate {label}",
               file=sys.stderr, disable=not progress, dynamic_ncols=True, smoothing=0.05)
    next_log = 0.1
    try:
        for fut in as_completed(list(futures)):
            cid = futures.pop(fut)
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, a bug ...: no part, rerun retries
                reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
                summary["errors"].append({"case_id": cid, "reason": reason})
                log.error("case %d: no result (%s); a rerun will try it again", cid, reason)
            else:
                if res["status"] == "ok":
                    _write_ok_part(parts, res)
                    if cid in failed:  # a retried failure succeeded
                        failed.pop(cid).unlink(missing_ok=True)
                    n_ok += 1
                    walls.append(res["wall_s"])
                else:
                    failed[cid] = _write_failed_part(parts, res)
                    n_failed += 1
                    log.info("case %d failed: %s", cid, res["reason"])
                summary["n_computed"] += 1
            fut.release()
            bar.update(1)
            left = n_total - n_ok - n_failed
            bar.set_postfix_str(f"done {n_ok}, failed {n_failed}, remaining {left}", refresh=False)
            if (n_total - left) / n_total >= next_log:
                log.info("%d / %d cases done, %d failed", n_ok + n_failed, n_total, n_failed)
                next_log += 0.1
    finally:
        bar.close()
    return walls
