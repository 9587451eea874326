"""``frog study run``: every stage of a study whose output is not already there.

The run: read and check the study file (a bad one writes nothing), check the compared
study, walk the stage graph once without running anything (:func:`.status.evaluate`) to
see whether the solver is needed, connect to the scheduler (or start one local cluster
for the whole run) before the first write, then per stage in order
(:func:`.stages.build_stages`): its inputs → its key → a finished output for that key
(skipped, or reused from the search directories) or run it.  The manifest is rewritten
after every stage once the run records something new (a stage run, or found for another
key, another output, other study inputs); a run with nothing to do writes nothing, not even
its command.  Interrupted anywhere (Ctrl-C, ``kill -9``), the same command
continues: finished stages are found again by their keys, generate resumes from its
parts, the validation from its finished spot checks, and an atomic stage that had not
finished starts again.
"""
from __future__ import annotations

import contextlib
import logging
import shlex
import sys
import time
from pathlib import Path
from typing import Any, Callable

from highfidelity.params import ParameterError, check_number

from .context import Context, NoBar
from .stages import build_stages

log = logging.getLogger(__name__)

__all__ = ["run_study", "RUN_FORMAT"]

RUN_FORMAT = "frog-fatigue/study-run/1"
_SOLVER_STAGES = ("generate", "adaptive", "validate")
#: What the manifest records of the run that made the stages: the solver, the packages.
_RUN_RECORD = ("solver_version", "solver_source_sha256", "versions")


@contextlib.contextmanager
def _cluster(scheduler: str | None, workers: int | None, needed: bool):
    """The scheduler address the solver stages run on (a local cluster started once), or
    None when no solver stage has to run."""
    if not needed:
        yield None
        return
    from highfidelity.runs.generate import open_client

    with open_client(scheduler, workers) as (client, _n, _desc):
        yield client.scheduler.address


def _check_out(cfg, directory: Path, manifest: dict | None) -> None:
    if directory.exists() and not directory.is_dir():
        raise ParameterError(f"--out {directory}: exists and is not a directory")
    if manifest is None:
        return
    f = Path(manifest.get("study_file", ""))
    f = f if f.is_absolute() else directory / f
    if f.resolve() != cfg.path:
        raise ParameterError(f"--out {directory}: holds the study of {f}, not of {cfg.path}; "
                             "use another --out")


def run_study(study: str | Path, out: str | Path | None = None, *, scheduler: str | None = None,
              workers: int | None = None, progress: bool = False,
              bar: Callable[..., Any] | None = None, command: str | None = None) -> dict[str, Any]:
    # Long: the checks before any write, the plan, the one cluster, then every stage with its manifest record.
    """Run every stage of the study in ``study`` (a study file, or a directory holding
    ``study.toml``) that is not done; returns the run's summary (``--json``).

    Parameters
    ----------
    study : the study file
    out : the study directory (default: the study file's directory)
    scheduler : an existing Dask scheduler (``tcp://host:port``); default a local cluster
    workers : local worker processes (only without ``scheduler``)
    progress : draw generate's and validate's progress bars
    bar : ``bar(desc, total, unit)`` → a progress bar for the other stages (tqdm-like)
    command : recorded in the manifest (default ``sys.argv``)
    """
    from .config import load_study
    from .manifest import load_manifest, new_manifest, utc_now, write_manifest
    from .status import evaluate, finished_output

    t0 = time.perf_counter()
    cfg = load_study(study)
    if workers is not None:
        workers = int(check_number("--workers", workers, 1, 4096, integer=True))
        if scheduler is not None:
            raise ParameterError("--workers: give it only without --scheduler (an existing "
                                 "cluster has its own workers)")
    directory = Path(out).resolve() if out is not None else cfg.root
    old = load_manifest(directory) if directory.is_dir() else None
    _check_out(cfg, directory, old)
    if cfg.report.compare_with is not None:
        finished_output(cfg.report.compare_with, "life", what="report.compare_with")
    _ctx, plan = evaluate(cfg, directory, old)
    before = {r["id"]: r["state"] for r in plan}
    needed = any(r["stage"] in _SOLVER_STAGES and r["state"] != "done" for r in plan)
    command = command or shlex.join(sys.argv)
    stages: dict[str, Any] = {}
    with _cluster(scheduler, workers, needed) as address:
        from .artifacts import sweep

        directory.mkdir(parents=True, exist_ok=True)
        sweep(directory)
        ctx = Context(cfg, directory, scheduler=address, show_progress=progress,
                      bar=bar or (lambda desc, total, unit: NoBar()), command=command,
                      compared_life=_ctx.compared_life)
        if cfg.report.compare_with is not None:
            from .compare import compare_studies

            ctx.comparison = lambda: compare_studies(cfg.report.compare_with, directory,
                                                     outputs_b=ctx.outputs)
        manifest = new_manifest(cfg, ctx, old)
        now = {k: manifest[k] for k in _RUN_RECORD}  # this process's solver and packages
        manifest.update(_made_by(old, now))
        written = False
        for st in build_stages(cfg):
            inputs = st.inputs(ctx)
            if inputs is None:  # pragma: no cover - every upstream stage ran before
                raise RuntimeError(f"study: {st.id} has no inputs after its upstream stages")
            key = st.key(inputs)
            t1 = time.perf_counter()
            found = st.find(ctx, key)
            if found is not None:
                action = "reused" if found.get("reused") else "skipped"
                output = found
            else:
                log.info("study %s: running %s", cfg.name, st.id)
                action, output = "ran", st.run(ctx, key, inputs)
            wall = round(time.perf_counter() - t1, 3)
            ctx.outputs[st.id] = output
            if action == "ran":  # this process's packages (and solver) made an output
                manifest["versions"] = now["versions"]
                if st.kind in _SOLVER_STAGES:
                    manifest.update(now)
            manifest["stages"][st.id] = _record(manifest["stages"].get(st.id) or {}, key, action,
                                                output, inputs, wall)
            if written or _differs(manifest, old):
                if not written:
                    manifest["commands"].append({"utc": utc_now(), "command": command})
                    written = True
                write_manifest(directory, manifest)
            stages[st.id] = {"state_before": before.get(st.id), "action": action, "wall_s": wall}
    return _summary(ctx, stages, time.perf_counter() - t0)


def _made_by(old: dict | None, now: dict[str, Any]) -> dict[str, Any]:
    """The solver and packages the manifest records before a stage runs: those of the
    earlier run that made the stages (``old``'s), where its solver gives this one's numbers
    (the lineage: its stages are done, and it is the solver that computed them), else
    this process's."""
    from highfidelity.lineage import same_numbers

    if (old is None or old.get("solver_version") != now["solver_version"]
            or not same_numbers(old.get("solver_source_sha256"), now["solver_source_sha256"])):
        return now
    return {k: old.get(k, now[k]) for k in _RUN_RECORD}


def _record(prev: dict, key: str, action: str, output: dict, inputs: dict, wall: float) -> dict:
    """A stage's manifest record: how its output was made (``ran``: by the study, when and
    in how long; ``reused``: an existing artifact recognised).  An output found again for
    the key it is recorded with keeps its record — a run that only finds it changes
    nothing — and an own output whose record says it ran stays ``ran`` (``skipped``: an
    own output found without such a record, e.g. after a lost manifest)."""
    from .manifest import utc_now

    if action == "ran":
        return {"key": key, "action": action, "output": output, "inputs": inputs,
                "completed_utc": utc_now(), "wall_s": wall}
    if prev.get("key") != key:
        return {"key": key, "action": action, "output": output, "inputs": inputs,
                "completed_utc": utc_now(), "wall_s": None}
    if _canonical(prev.get("output")) == _canonical(output):
        return prev
    if action == "skipped" and prev.get("action") == "ran":
        action = "ran"
    return {"key": key, "action": action, "output": output, "inputs": inputs,
            "completed_utc": prev.get("completed_utc"), "wall_s": prev.get("wall_s")}


def _canonical(obj: Any) -> str:
    import json

    return json.dumps(obj, sort_keys=True, allow_nan=False)


def _differs(manifest: dict, old: dict | None) -> bool:
    """Whether ``manifest`` records anything ``old`` (the manifest on disk) does not: its
    command history and write time aside."""
    if old is None:
        return True
    skip = ("commands", "updated_utc")
    return (_canonical({k: v for k, v in manifest.items() if k not in skip})
            != _canonical({k: v for k, v in old.items() if k not in skip}))


def _summary(ctx: Context, stages: dict[str, Any], wall_s: float) -> dict[str, Any]:
    import json

    from .stages import LIFE_FILE

    life = json.loads((ctx.abs(ctx.outputs["life"]["path"]) / LIFE_FILE).read_text())
    levels = {lv: {"critical_section_m": d["critical_section_m"],
                   "median_life_years": (d.get("life_years_quantiles") or {}).get("p50"),
                   "p1_life_years": (d.get("life_years_quantiles") or {}).get("p1"),
                   "median_life_interval_years": ((d.get("predictive_interval_life_years") or {})
                                                  .get("p50"))}
              for lv, d in life["levels"].items()}
    vals = {v: ctx.outputs[f"{v}/validate"]["passed"] for v in ctx.cfg.vehicle_names}
    return {"format": RUN_FORMAT, "study": ctx.cfg.name, "dir": str(ctx.dir),
            "stages": stages, "ran": sorted(k for k, s in stages.items() if s["action"] == "ran"),
            "validation_passed": vals, "passed": all(vals.values()), "life": levels,
            "report": str(ctx.abs(ctx.outputs["report"]["path"]) / "report.html"),
            "wall_s": round(wall_s, 3)}
