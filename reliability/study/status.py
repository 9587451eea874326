"""Where a study stands: per vehicle and stage ``done``, ``stale`` or ``missing``.

* ``done`` — an output exists for the stage's current key (its inputs as the study file
  and the upstream outputs now define them): the study's own, or an existing artifact
  recognised by its provenance (``reused``);
* ``stale`` — the stage has an output or a record, but for other inputs (the study file,
  the solver, a vehicle, or an upstream output changed), or an upstream stage is not done
  while this one was done before;
* ``missing`` — never run, or (generate) under way: the counts say how far.

:func:`evaluate` is the one walk over the stage graph that the status, the runner's plan
and the commands answering from a study (``frog life --study``) share: nothing is run and
nothing is written.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from highfidelity.params import ParameterError

from . import MANIFEST_FILE, STUDY_FILE
from .artifacts import read_stage_file
from .context import Context
from .stages import MIX_STAGES, SPLITS, build_stages, train_data_id, vehicle_stages

__all__ = ["STATUS_FORMAT", "evaluate", "study_status", "study_config", "finished_output",
           "study_models"]

STATUS_FORMAT = "frog-fatigue/study-status/1"


def study_config(directory: str | Path):
    """The study of a directory: the study file its manifest names, else ``DIR/study.toml``
    (a file given instead of a directory is that study file)."""
    from .config import load_study
    from .manifest import load_manifest

    d = Path(directory)
    if d.is_file():
        return load_study(d), d.parent, None
    if not d.is_dir():
        raise ParameterError(f"study {d}: no such study directory")
    m = load_manifest(d)
    if m is not None:
        f = Path(m["study_file"])
        f = f if f.is_absolute() else d / f
        if not f.is_file():
            raise ParameterError(f"study {d}: its study file {f} is gone ({MANIFEST_FILE} names it)")
        return load_study(f), d, m
    if not (d / STUDY_FILE).is_file():
        raise ParameterError(f"study {d}: neither {MANIFEST_FILE} nor {STUDY_FILE} here; "
                             "not a study directory")
    return load_study(d / STUDY_FILE), d, None


def evaluate(cfg, directory: Path, manifest: dict | None, *, upto: str | None = None) -> tuple[Context, list[dict]]:
    """Walk the stages in order (up to and including ``upto``): per stage its state, key,
    output and counts; ``ctx.outputs`` holds the outputs found."""
    ctx = Context(cfg, Path(directory), compared_life=lambda: _compared_life(cfg))
    recorded = (manifest or {}).get("stages", {})
    rows = []
    for st in build_stages(cfg):
        inputs = st.inputs(ctx)
        key = None if inputs is None else st.key(inputs)
        out = None if key is None else st.find(ctx, key)
        if out is not None:
            ctx.outputs[st.id] = out
            state = "done"
        else:
            own = read_stage_file(st.own_dir(ctx)) if st.own_dir(ctx).is_dir() else None
            keys_seen = {r.get("key") for r in (recorded.get(st.id), own) if r}
            state = "stale" if keys_seen and (key is None or keys_seen != {key}) else "missing"
        rows.append({"id": st.id, "stage": st.kind, "vehicle": st.vehicle, "split": st.split,
                     "state": state, "key": key, "output": out, **st.counts(ctx)})
        if st.id == upto:
            break
    return ctx, rows


def _compared_life(cfg) -> str | None:
    """The digest of the life output of the study the report compares with."""
    other = cfg.report.compare_with
    if other is None:
        return None
    return finished_output(other, "life", what="report.compare_with")["digest"]


def _merge(rows: list[dict]) -> dict[str, Any]:
    states = [r["state"] for r in rows]
    state = "done" if all(s == "done" for s in states) else "stale" if "stale" in states else "missing"
    out: dict[str, Any] = {"state": state}
    if len(rows) > 1 or rows[0]["split"]:
        out["splits"] = {r["split"]: {k: v for k, v in r.items() if k in
                                      ("state", "cases_done", "cases_failed", "cases_total")}
                         for r in rows}
    if "cases_done" in rows[0]:
        out["cases_done"] = sum(r["cases_done"] for r in rows)
        totals = [r["cases_total"] for r in rows]
        out["cases_total"] = None if None in totals else sum(totals)
    for k in ("rounds", "stopped_by"):  # the adaptive stage: rounds finished, why it stopped
        if len(rows) == 1 and k in rows[0]:
            out[k] = rows[0][k]
    if len(rows) == 1 and rows[0]["output"] is not None:
        o = rows[0]["output"]
        out["path"] = o.get("path")
        out["reused"] = o.get("reused", False)
        if "passed" in o:
            out["passed"] = o["passed"]
    elif all(r["output"] is not None for r in rows):
        out["reused"] = all(r["output"].get("reused") for r in rows)
        out["paths"] = {r["split"]: r["output"]["path"] for r in rows}
    return out


def study_status(directory: str | Path) -> dict[str, Any]:
    """``frog study status DIR --json``: per vehicle and stage its ``state``, with counts."""
    from highfidelity import solver_source_digest

    cfg, d, m = study_config(directory)
    ctx, rows = evaluate(cfg, d, m)
    by_id: dict[tuple, list[dict]] = {}
    for r in rows:
        by_id.setdefault((r["vehicle"], r["stage"]), []).append(r)
    kinds = vehicle_stages(cfg)
    vehicles = {v: {s: _merge(by_id[(v, s)]) for s in kinds} for v in cfg.vehicle_names}
    mix = {s: _merge(by_id[(None, s)]) for s in MIX_STAGES}
    n = {"done": 0, "stale": 0, "missing": 0}
    for r in rows:
        n[r["state"]] += 1
    return {"format": STATUS_FORMAT, "study": cfg.name, "dir": str(d), "study_file": str(cfg.path),
            "solver_source_sha256": solver_source_digest(),
            "vehicles": vehicles, "mix": mix, "stages": n, "done": n["done"] == len(rows),
            "splits": list(SPLITS), "vehicle_stages": list(kinds), "adaptive": cfg.adaptive}


def finished_output(directory: str | Path, stage_id: str, *, what: str) -> dict:
    """The output of a done stage of the study in ``directory``, else one line saying
    which state it is in (``what`` names the option or key that asked)."""
    cfg, d, m = study_config(directory)
    ctx, rows = evaluate(cfg, d, m, upto=stage_id)
    row = rows[-1]
    if row["id"] != stage_id:
        raise ParameterError(f"{what}: study {d} has no stage {stage_id!r}")
    if row["state"] != "done":
        raise ParameterError(f"{what}: study {d}: stage {stage_id} is {row['state']} "
                             f"({_why(row, rows)}); run `frog study run {cfg.path}` first")
    return {**row["output"], "dir": d, "cfg": cfg, "ctx": ctx}


def _why(row: dict, rows: list[dict]) -> str:
    not_done = [r["id"] for r in rows if r["state"] != "done"]
    if row["state"] == "missing":
        return "not run yet"
    first = not_done[0] if not_done else row["id"]
    return (f"its inputs changed since it ran; the first stage not done is {first}"
            if first != row["id"] else "its inputs changed since it ran")


def study_models(directory: str | Path, *, what: str = "--study") -> tuple[Any, dict[str, Path]]:
    """(StudyConfig, vehicle → model directory) of a study whose surrogates are current
    for its vehicle definitions and this solver; otherwise one line naming the vehicle
    and why (trained for another vehicle definition, another solver, other data)."""
    cfg, d, m = study_config(directory)
    ctx, rows = evaluate(cfg, d, m, upto=f"{cfg.vehicle_names[-1]}/train-surrogate")
    by = {r["id"]: r for r in rows}
    out = {}
    for v in cfg.vehicle_names:
        r = by[f"{v}/train-surrogate"]
        if r["state"] != "done":
            raise ParameterError(f"{what}: study {d}: the {v} surrogate is {r['state']}: "
                                 f"{_model_mismatch(ctx, v, m) or _why(r, rows)}; run "
                                 f"`frog study run {cfg.path}`")
        out[v] = ctx.abs(r["output"]["path"])
    return cfg, out


def _model_mismatch(ctx, vehicle: str, manifest: dict | None) -> str | None:
    """Why the recorded model of ``vehicle`` no longer fits: its data's solver or vehicle."""
    from highfidelity import solver_source_digest
    from highfidelity.lineage import same_numbers

    stages = (manifest or {}).get("stages") or {}
    if not stages.get(f"{vehicle}/train-surrogate"):
        return None
    inp = (stages.get(train_data_id(ctx.cfg, vehicle)) or {}).get("inputs") or {}
    if inp.get("solver_source_sha256") is not None and not same_numbers(
            inp["solver_source_sha256"], solver_source_digest()):
        return (f"it was trained on data of another solver (source digest "
                f"{inp['solver_source_sha256'][:12]}…, this solver's {solver_source_digest()[:12]}…)")
    if inp.get("vehicle_sha256") not in (None, ctx.vehicle_sha256[vehicle]):
        return (f"it was trained for another definition of vehicle {vehicle!r} (vehicle_sha256 "
                f"{inp['vehicle_sha256'][:12]}…, the study's {ctx.vehicle_sha256[vehicle][:12]}…)")
    return None
