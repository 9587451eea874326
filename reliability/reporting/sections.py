"""The report's sections, each a block of ``report.json`` and its figures: a vehicle (its
nominal passage, stress under random conditions, life, sensitivity, surrogate, frog
geometry), the traffic mix, the validation, the comparison of two studies."""
from __future__ import annotations

import logging
import math
import shutil
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from highfidelity.inputs import INPUT_NAMES

from .blocks import box_stats, life_block, nominal_passage, pf_by_method
from .figures import (fig_boxplot, fig_histograms, fig_life_along_rail, fig_peak_along_rail,
                      fig_sobol, fig_stress_time, plot_comparison)

log = logging.getLogger(__name__)

__all__ = ["SOBOL_LEVEL", "VEHICLE_TITLES", "vehicle_section", "mix_section",
           "validation_section", "comparison_section"]

#: the level whose critical section the sensitivity analysis looks at (the result is the
#: same at every level: the P–S–N curves differ by a constant in lg N)
SOBOL_LEVEL = 99.0
VEHICLE_TITLES = {"passenger": "passenger car (CRH2 motor car)", "freight": "freight wagon (loaded C70)",
                  "crh2": "passenger car (CRH2 motor car)", "c70": "freight wagon (loaded C70)",
                  "c70-empty": "freight wagon (empty C70)"}


def _sobol(model, dist, st, lres, sobol_samples: int, seed) -> dict[str, Any]:
    """Sensitivity of lg life at the critical section of the 99 % level."""
    from ..engine import log10_life_model
    from ..sensitivity import sobol_indices

    li = lres.level_index(SOBOL_LEVEL) if SOBOL_LEVEL in lres.levels else 0
    cs = int(lres.critical_section[li])
    f = log10_life_model(lambda x, m=model: m.predict(x, warn=False), dist, st,
                         level=lres.levels[li], section=cs)
    # Centred on the nominal value: the indices are invariant to a constant shift, but
    # the first-order estimator mean(f(B)(f(A_B)−f(A))) has a variance that grows with
    # mean(f)² (lg life ≈ 8 ± 0.2 here), so uncentred its intervals are ±1.  A life
    # beyond the omission level is +inf: capped 30 decades above the nominal (never
    # reached at these stresses) so the variance decomposition stays finite.
    f0 = float(f(np.full((1, len(INPUT_NAMES)), 0.5))[0])
    f0 = f0 if math.isfinite(f0) else 0.0
    sob = sobol_indices(lambda u: np.minimum(f(u) - f0, 30.0), INPUT_NAMES, sobol_samples,
                        seed=np.random.default_rng(seed))
    sd = sob.to_dict()
    return {"level": lres.levels[li], "section": cs, "centred_on_lg_life": f0,
            "section_m": float(model.sections_m[cs]),
            "n_base": sd.pop("n_base"), "n_evaluations": sd.pop("n_evaluations"),
            "variance": sd.pop("variance"), "confidence": sd.pop("confidence"),
            "indices": sd}


def _model_block(model, directory) -> dict[str, Any]:
    from ..validate import model_info

    info = model_info(model, directory)
    meta = model.metadata
    info.update(metrics={k: meta.get("metrics", {}).get(k) for k in (
        "r2_mean", "r2_min", "rmse_mpa", "max_abs_error_mpa", "critical_section_m",
        "critical_rel_error_p95", "critical_rel_error_max", "n_train", "n_test")
        if k in meta.get("metrics", {})},
        network=meta.get("network"), targets=meta.get("targets"),
        training_range={"lo": dict(zip(INPUT_NAMES, meta["training_range"]["lo"])),
                        "hi": dict(zip(INPUT_NAMES, meta["training_range"]["hi"]))},
        versions=meta.get("versions"), seed=meta.get("seed"),
        datasets={k: {kk: vv for kk, vv in d.items() if kk in ("path", "sha256", "n_cases",
                                                                 "n_failed", "solver_version", "design")}
                  for k, d in (meta.get("datasets") or {}).items() if isinstance(d, dict)})
    return info


def _interval_info(life_json: Mapping[str, Any]) -> dict[str, Any]:
    """What the life query says of its calibrated interval of the median (``available``,
    ``level``, ``method`` or ``note``; its samples are ``interval_samples`` already)."""
    piv = life_json.get("predictive_interval") or {}
    return {k: v for k, v in piv.items() if k != "samples"}


def _passage_block(passage, source: str) -> dict[str, Any]:
    psum = passage.summary()
    return {"source": source, "inputs": psum["inputs"],
            "critical_section_m": psum["critical_section_m"],
            "max_peak_stress_mpa": round(psum["max_peak_stress_mpa"], 3),
            "steps": psum["steps"], "dt_s": psum["dt_s"], "dofs": psum["dofs"],
            "wall_s": psum["wall_s"],
            "max_wheel_flight_ms": psum["max_wheel_flight_ms"],
            "peak_wheel_load_factor": psum["peak_wheel_load_factor"],
            "peak_wheel_load_20hz_factor": psum["peak_wheel_load_20hz_factor"],
            "transfer_start_x_m": psum["transfer_start_x_m"],
            "solver_version": psum["solver_version"],
            "settings": passage.meta.get("settings")}


def _geometry(v: str, definition, turnout, figdir: Path,
              contact=None) -> tuple[dict[str, Any], dict[str, str]]:
    """The frog as this vehicle's wheel sees it (frog geometry): rigid path, transfer."""
    from highfidelity.contact.frog_geometry import frog_geometry
    from highfidelity.plots import plot_geometry

    geo = {**frog_geometry(definition, turnout, contact=contact), "vehicle": v}
    block = {k: geo[k] for k in ("wheel_profile", "transfer_start_x_m", "transfer_end_x_m",
                                 "transfer_start_top_width_mm", "transfer_end_top_width_mm",
                                 "largest_slope_change_mrad", "largest_slope_change_x_m",
                                 "equivalent_conicity")}
    block["lowest_wheel_path_mm"] = float(min(geo["wheel_path_mm"]))
    g = plot_geometry(geo, figdir, prefix=f"{v}-")
    return block, {f"{v}-wheel_path": g["wheel_path"], f"{v}-contact_points": g["contact_points"]}


def vehicle_section(v: str, definition, model, model_dir: Path, figdir: Path, *,
                    query: Mapping[str, Any], seeds, box_samples: int, sobol_samples: int,
                    simulate_root: Path | None, solver_settings, turnout,
                    say) -> tuple[dict[str, Any], dict[str, str], Any]:
    """One vehicle's block (``v`` its label, ``definition`` its Vehicle), its figures and
    its life result (``frog life --vehicle v``)."""
    from ..distributions import InputDistribution
    from ..life import life_query

    title = v
    say(f"{v}: nominal passage")
    passage, source, solver = nominal_passage(definition, simulate_root, figdir.parent,
                                              solver_settings, turnout, label=v)
    # the inputs as the model was trained for them (its input law)
    dist = (InputDistribution.from_law(model.input_law) if model.input_law is not None
            else InputDistribution.for_vehicle(definition))
    # peak stress under random conditions (surrogate)
    xs = dist.sample(box_samples, method="mc", seed=np.random.default_rng(seeds[0]))
    peak = np.asarray(model.predict(xs, warn=False)["peak_stress_mpa"], dtype=np.float64)
    box = box_stats(peak)
    # life (what `frog life --vehicle v` answers)
    say(f"{v}: life query ({query['samples']:,} samples) and sensitivity")
    lj, lres = life_query(v, interval_sections="all", **query)
    life, hist_counts = life_block(lj, lres)
    sobol = _sobol(model, dist, query["settings"], lres, sobol_samples, seeds[1])
    block = {
        "title": VEHICLE_TITLES.get(v, v),
        "vehicle": definition.name, "vehicle_sha256": model.vehicle_sha256,
        "passage": _passage_block(passage, source),
        "stress_distribution": {"samples": box_samples, "sections_m": model.sections_m.round(6).tolist(),
                                "whiskers": "1st and 99th percentiles", **box,
                                "max_p99_mpa": float(np.max(box["p99"])),
                                "max_p99_section_m": float(model.sections_m[int(np.argmax(box["p99"]))])},
        "life": life,
        "life_histogram_counts": hist_counts,
        "life_query": {"samples": lj["samples"], "method": lj["method"], "wall_s": lj["wall_s"],
                       "out_of_training_range_samples": lj["out_of_training_range_samples"],
                       "ensemble_members_interval": lj["ensemble_members_interval"],
                       "interval_samples": lj["interval_samples"], "traffic": lj.get("traffic"),
                       "predictive_interval": _interval_info(lj)},
        "sobol": sobol,
        "model": _model_block(model, model_dir),
        "distribution": dist.to_dict(),
    }
    # the frog geometry from the same contact tables as the passage where it has them
    contact = (solver.contact if solver is not None and solver.settings.contact_model == "profile"
               else None)
    block["geometry"], figures = _geometry(v, definition, turnout, figdir, contact)
    figures[f"{v}-stress_time"] = fig_stress_time(passage, figdir / f"{v}-stress_time.png", title)
    figures[f"{v}-peak_along_rail"] = fig_peak_along_rail(passage, model,
                                                          figdir / f"{v}-peak_along_rail.png", title)
    figures[f"{v}-stress_boxplot"] = fig_boxplot(model.sections_m, box,
                                                 figdir / f"{v}-stress_boxplot.png", title, box_samples)
    figures[f"{v}-life_along_rail"] = fig_life_along_rail(model.sections_m, life,
                                                          figdir / f"{v}-life_along_rail.png", title)
    figures[f"{v}-life_histograms"] = fig_histograms(life, hist_counts,
                                                     figdir / f"{v}-life_histograms.png", title)
    figures[f"{v}-sobol"] = fig_sobol(sobol, figdir / f"{v}-sobol.png", title)
    trained = Path(model_dir) / "parity.png"
    if trained.is_file():
        dst = figdir / f"{v}-training_parity.png"
        shutil.copyfile(trained, dst)
        figures[f"{v}-training_parity"] = str(dst)
    return block, figures, lres


def mix_section(vehicle: str, sections_m, figdir: Path, *, query: Mapping[str, Any],
                target_years: float, pf_samples, say) -> tuple[dict[str, Any], dict[str, str], Any]:
    """The traffic mix's block (what ``frog life`` answers), P(life < target) by method."""
    from ..life import life_query

    say("traffic mix: life query")
    mj, mres = life_query(vehicle, target_years=target_years, pf_method="mc",
                          interval_sections="all", **query)
    mix_life, mix_counts = life_block(mj, mres)
    block = {"traffic": mj.get("traffic"), "life": mix_life,
             "life_histogram_counts": mix_counts, "samples": mj["samples"],
             "wall_s": mj["wall_s"],
             "out_of_training_range_samples": mj["out_of_training_range_samples"],
             "predictive_interval": _interval_info(mj)}
    say("traffic mix: P(life < target) by method")
    block["p_fail_by_method"] = pf_by_method(
        life_query, mj, vehicle=vehicle, model_dir=query["model_dir"], models=query["models"],
        traffic=query["traffic"], seed=query["seed"], settings=query["settings"],
        target_years=target_years, pf_samples=pf_samples)
    figures = {
        "mix-life_along_rail": fig_life_along_rail(sections_m, mix_life, figdir / "mix-life_along_rail.png",
                                                   "traffic mix"),
        "mix-life_histograms": fig_histograms(mix_life, mix_counts, figdir / "mix-life_histograms.png",
                                              "traffic mix")}
    return block, figures, mres


def validation_section(val: Mapping[str, Any] | None, vehicles: Mapping[str, Any],
                       figdir: Path) -> tuple[dict[str, Any] | None, dict[str, str]]:
    """The validation's block (``frog validate``'s answer, read back) and figures."""
    from ..validation.figures import plot_errors_along_rail, plot_parity

    if val is None:
        return None, {}
    figures: dict[str, str] = {}
    vblock: dict[str, Any] = {k: val.get(k) for k in (
        "source", "created_utc", "spot_checks", "spot_checks_per_vehicle", "stress_rel_error_p95",
        "stress_rel_error_max", "life_log10_error_max", "coverage", "interval_level",
        "interval_coverage", "passed", "tolerances", "seed", "scheme", "definitions")}
    vblock["vehicles"] = {}
    for v, r in (val.get("vehicles") or {}).items():
        same = (r.get("model", {}).get("weights_sha256") is not None and v in vehicles and
                r["model"]["weights_sha256"] == vehicles[v]["model"]["weights_sha256"])
        vblock["vehicles"][v] = {
            **{k: r.get(k) for k in ("spot_checks", "passed", "stress_rel_error_p95",
                                      "stress_rel_error_max", "stress_rel_error_p50",
                                      "critical_stress_rel_error_max", "life_log10_error_max",
                                      "critical_location_failures",
                                      "coverage", "coverage_all_sections",
                                      "interval_level", "interval_coverage", "checks",
                                      "solver_failures", "runs_dir", "dataset_sha256")},
            "same_model_as_report": bool(same),
            "cases": [{k: c[k] for k in ("case_id", "label", "solver_max_peak_mpa",
                                         "surrogate_max_peak_mpa", "solver_critical_section_m",
                                         "surrogate_critical_section_m",
                                         "error_at_solver_critical_rel", "critical_section_moved",
                                         "critical_location_failed", "critical_stress_rel_error",
                                         "stress_rel_error_max", "life_log10_error",
                                         "member_interval_mpa", "inside_member_interval")}
                      for c in r.get("cases", [])],
        }
        if r.get("cases"):
            figures[f"{v}-validation_parity"] = str(plot_parity(
                r, figdir / f"{v}-validation_parity.png", f"{v}: {r['spot_checks']} spot checks"))
            figures[f"{v}-validation_errors"] = str(plot_errors_along_rail(
                r, figdir / f"{v}-validation_errors.png", f"{v}: spot-check error along the rail"))
    return vblock, figures


def comparison_section(cmp: Mapping[str, Any] | None, figdir: Path) -> tuple[dict[str, Any] | None, dict[str, str]]:
    """Two studies side by side (:func:`reliability.study.compare.compare_studies`): the
    answer as it is, its figures."""
    if cmp is None:
        return None, {}
    figs = plot_comparison(cmp, figdir, prefix="compare-")
    return dict(cmp), {f"compare-{k}": v for k, v in figs.items()}
