"""What the life and report stages compute, from the study's models: the traffic mix's
life (also ``frog life --study``) and the report (also ``frog report --study``)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

__all__ = ["life_vehicle", "mix_life_query", "study_validation", "study_report"]


def life_vehicle(cfg) -> str:
    """What ``frog life --vehicle`` the study's traffic is: the mix, or its one vehicle."""
    return "mix" if len(cfg.vehicle_names) > 1 else cfg.vehicle_names[0]


def mix_life_query(cfg, model_dirs: Mapping[str, Path], *, progress=None):
    """``frog life`` for the study's traffic, models and life settings:
    (JSON answer, LifeResult, vehicle)."""
    from ..life import life_query

    lq = cfg.life
    vehicle = life_vehicle(cfg)
    result, lres = life_query(vehicle, models=dict(model_dirs), samples=lq.samples,
                              traffic=cfg.traffic_mix(), target_years=lq.target_years,
                              seed=lq.seed, settings=lq.settings, method=lq.method,
                              interval_samples=lq.interval_samples, interval_sections="all",
                              progress=progress)
    return result, lres, vehicle


def study_validation(ctx, outputs: Mapping[str, dict]) -> dict | None:
    """One validation document (``frog validate``'s layout) from the study's per-vehicle
    validations, for the report."""
    import json

    from ..validate import summarize

    docs = {}
    for v in ctx.cfg.vehicle_names:
        o = outputs.get(f"{v}/validate")
        if o is None:
            return None
        doc = json.loads((ctx.abs(o["path"]) / "validation.json").read_text())
        docs[v] = doc["vehicles"][next(iter(doc["vehicles"]))]
    c = ctx.cfg
    out = summarize(docs, tolerances=c.validate.tolerances, life_settings=c.life.settings,
                    seed=c.validate.seed, spot_checks_per_vehicle=c.validate.spot_checks,
                    settings=c.solver)
    out["source"] = f"study {ctx.dir}: validate stages"
    return out


def study_report(cfg, study_dir: Path, out: Path, *, outputs: Mapping[str, dict], bar,
                 command: str, comparison: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``frog report`` of the study (its turnout, vehicles, models, validations, traffic),
    with the comparison section when ``comparison`` is given."""
    from ..report import build_report
    from .context import Context

    ctx = Context(cfg, study_dir)
    dirs = {v: ctx.abs(outputs[f"{v}/train-surrogate"]["path"]) for v in cfg.vehicle_names}
    rs = cfg.report
    steps = 2 * len(cfg.vehicle_names) + 3
    b = bar("report", steps, "step")
    seen: list[str] = []

    def progress(text: str) -> None:
        if seen:
            b.update(1)
        seen.append(text)
        b.set_description(f"report: {text}")

    try:
        return build_report(out, models=dirs, vehicles=cfg.vehicle_names,
                            validation=study_validation(ctx, outputs), samples=rs.samples,
                            seed=rs.seed, simulate_root=None, traffic=cfg.traffic_mix(),
                            life_settings=cfg.life.settings, box_samples=rs.box_samples,
                            sobol_samples=rs.sobol_samples, interval_samples=rs.interval_samples,
                            solver_settings=cfg.solver, turnout=cfg.turnout, command=command,
                            progress=progress, target_years=rs.target_years,
                            pf_samples=rs.pf_samples,
                            study={"name": cfg.name, "description": cfg.description,
                                   "dir": str(study_dir), "study_file": str(cfg.path)},
                            comparison=comparison)
    finally:
        b.close()
