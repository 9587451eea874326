"""The study manifest ``DIR/study.json``: one per study directory.

It records every input's digest (the study file, the turnout with its point-rail file,
every vehicle), the solver version and digest and the package versions of the run that
made the stages (the last that ran a solver stage, or any stage for the packages: a later
solver of the same numbers, :mod:`highfidelity.lineage`, finds them done and does not
replace the record), every command that recorded something, and per stage its key,
inputs and output (``path`` relative to the study directory where it lies inside,
``digest``, ``reused`` when an existing artifact was recognised instead of computed) with
how it was made (``action``: ``ran``, ``reused``, or ``skipped`` for an own output found
without a record), when it finished and how long it took.  A run that finds a stage's
output again keeps its record; a run with nothing to do leaves the file byte for byte as
it was.  It is rewritten atomically after every stage that changes it, so it never claims
a stage whose output is not complete;
the outputs themselves carry their own ``stage.json`` (:mod:`.artifacts`), so a lost
manifest loses nothing but the command history.
"""
from __future__ import annotations

import dataclasses
import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from highfidelity.params import ParameterError, atomic_write_text

from . import MANIFEST_FILE

__all__ = ["STUDY_FORMAT", "load_manifest", "write_manifest", "new_manifest", "utc_now"]

STUDY_FORMAT = "frog-fatigue/study/1"


def utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def load_manifest(directory: str | Path) -> dict | None:
    """The manifest of a study directory, None where there is none; a damaged or foreign
    one is refused (one line)."""
    p = Path(directory) / MANIFEST_FILE
    if not p.is_file():
        return None
    try:
        m = json.loads(p.read_text())
    except (ValueError, UnicodeDecodeError):
        raise ParameterError(f"study {directory}: {MANIFEST_FILE} is not valid JSON (damaged); "
                             "delete it and rerun frog study run") from None
    if not isinstance(m, dict) or m.get("format") != STUDY_FORMAT:
        raise ParameterError(f"study {directory}: {MANIFEST_FILE} is not a study manifest "
                             f"(format {m.get('format') if isinstance(m, dict) else None!r})")
    return m


def write_manifest(directory: str | Path, manifest: dict[str, Any]) -> Path:
    manifest["updated_utc"] = utc_now()
    return atomic_write_text(Path(directory) / MANIFEST_FILE,
                             json.dumps(manifest, indent=2, allow_nan=False))


def new_manifest(cfg, ctx, old: dict | None) -> dict[str, Any]:
    """The manifest for this run of ``cfg``: inputs and versions now; the stage records and
    the command history of ``old`` kept."""
    from highfidelity import __version__, solver_source_digest
    from surrogate.pipeline import package_versions

    from .keys import turnout_identity

    return {
        "format": STUDY_FORMAT,
        "name": cfg.name,
        "description": cfg.description,
        "study_file": ctx.rel(cfg.path),
        "created_utc": (old or {}).get("created_utc", utc_now()),
        "inputs": {
            "study_sha256": cfg.sha256,
            "turnout": {"base": cfg.turnout_base, "overrides": cfg.turnout_overrides,
                        "point_rail": None if cfg.point_rail is None else ctx.rel(cfg.point_rail),
                        "identity": turnout_identity(cfg.turnout)},
            "vehicles": {v: {"source": cfg.vehicle_sources[v], "name": veh.name,
                             "vehicle_sha256": ctx.vehicle_sha256[v]}
                         for v, veh in cfg.vehicles.items()},
            "traffic": cfg.traffic,
            "design": {"train": None if cfg.adaptive else cfg.train.to_dict(),
                       "test": cfg.test.to_dict(), "adaptive": cfg.adaptive,
                       "rounds": cfg.rounds.to_dict() if cfg.adaptive else None},
            "solver_settings": {**dataclasses.asdict(cfg.solver),
                                "cycle_floor_mpa": cfg.cycle_floor_mpa},
            "surrogate": cfg.surrogate.to_dict(),
            "validate": cfg.validate.to_dict(),
            "life": cfg.life.to_dict(),
            "report": {**cfg.report.to_dict(),
                       "compare_with": None if cfg.report.compare_with is None
                       else ctx.rel(cfg.report.compare_with)},
            "artifacts_search": [ctx.rel(p) for p in cfg.search],
        },
        "solver_version": __version__,
        "solver_source_sha256": solver_source_digest(),
        "versions": package_versions(),
        "commands": list((old or {}).get("commands", [])),
        "stages": dict((old or {}).get("stages", {})),
    }
