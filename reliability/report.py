# Size: over 500 lines: report.json's builder (build_report's stages) and its figures; the page itself is a jinja2 template.
"""The engineer's report: one self-contained HTML page, the JSON behind it, and the figures.

``frog report`` answers the three questions of DESIGN §1 for both vehicles on one page
that can be read without the tool:

1. *what stress does the point-rail bottom see* — one solver passage per vehicle at its
   nominal inputs (stress–time at the critical section, peak stress along the rail), and
   the distribution of the peak stress along the rail under random operating conditions
   (box plots of surrogate samples);
2. *how long will it last, where is it weakest* — the life along the rail at every
   survival level, the life histograms at the critical section, the mix of the traffic,
   and the variance-based (Sobol') sensitivity of the critical-section life to the seven
   inputs;
3. *can I trust it* — the spot checks of ``frog validate`` (parity plots, errors, verdict
   against the tolerances), the surrogate's own held-out test metrics, and every setting,
   seed and checksum that produced the page.

Single source of truth: :func:`build_report` builds the data (``report.json``) and
:func:`render_html` renders the page from the jinja2 template
``reliability/templates/report.html.j2`` (package data), fed with that data only: every
number on the page is read from ``report.json`` by its JSON pointer when the HTML is written, and carries it in a
``data-key`` attribute (``<span class="num" data-key="/vehicles/freight/...">``), so a
reader (or a test) can check any number against the file.  Percentages are shown ×100
(``data-scale="100"``).  Figures are embedded as base64 PNG and written as files.

Seeds: the life queries use ``seed`` itself, so the report's life numbers are those of
``frog life --vehicle V --samples N --seed S``; the box-plot samples and the Sobol'
matrices use child seeds spawned from it.
"""
from __future__ import annotations

import dataclasses
import json
import logging
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from highfidelity.params import check_number, output_directory

from .reporting.blocks import DEFAULT_VALIDATION, load_validation
from .reporting.page import render_html, resolve_pointer
from .reporting.sections import (SOBOL_LEVEL, VEHICLE_TITLES, comparison_section, mix_section,
                                 validation_section, vehicle_section)
from .reporting.summary import summary_lines
from .sn import LifeSettings

log = logging.getLogger(__name__)

__all__ = ["REPORT_FORMAT", "build_report", "render_html", "resolve_pointer",
           "DEFAULT_SAMPLES", "BOX_SAMPLES", "SOBOL_BASE_SAMPLES", "DEFAULT_VALIDATION",
           "REPORT_TARGET_YEARS", "SOBOL_LEVEL", "VEHICLE_TITLES", "summary_lines"]

#: 2: histogram counts once, no rail quantiles; 3: a probability never observed is null
#: with its upper bound, distribution_version beside solver_version, the spot checks'
#: critical-location fields
REPORT_FORMAT = "frog-fatigue/report/3"
DEFAULT_OUT = Path("out") / "report"
#: The life table (as ``frog life --csv``; rows of each vehicle alone and of the mix),
#: written next to ``report.json``.
LIFE_TABLE_FILE = "life.csv"
#: The stress table of ``frog predict --csv`` for each vehicle at its nominal inputs.
STRESS_TABLE_FILE = "stress.csv"
#: Monte Carlo samples of each life query (``frog life``'s default)
DEFAULT_SAMPLES = 1_000_000
#: surrogate samples behind the box plots of the peak stress along the rail
BOX_SAMPLES = 20_000
#: Target of the report's table P(life < target) by method (years): between the lives of
#: the 99.99 % and the 99 % curve for the default traffic, so one level is rare (solver
#: 0.2.0's models: P ≈ 0.15 / 4e-3 / 2e-8 at 99.99 / 99.9 / 99 %; it was 5 years with
#: solver 0.1.0's shorter lives).
REPORT_TARGET_YEARS = 15.0
#: Sobol' base samples: n (d + 2) = 9 n surrogate evaluations per vehicle
SOBOL_BASE_SAMPLES = 4096


def build_report(out: str | Path = DEFAULT_OUT, *, model_dir=None,
                 validation: str | Path | Mapping[str, Any] | None = None,
                 samples: int = DEFAULT_SAMPLES, seed: int = 0,
                 simulate_root: str | Path | None = "out", traffic: str | None = None,
                 life_settings: LifeSettings | None = None,
                 box_samples: int = BOX_SAMPLES, sobol_samples: int = SOBOL_BASE_SAMPLES,
                 interval_samples: int | None = None, solver_settings=None,
                 command: str | None = None, progress=None,
                 target_years: float = REPORT_TARGET_YEARS,
                 pf_samples: int | None = None, vehicles=None, models=None, turnout=None,
                 study: Mapping[str, Any] | None = None,
                 comparison: Mapping[str, Any] | None = None) -> dict[str, Any]:
    # Long: the report's sections in order (each vehicle, the mix, validation, comparison), then settings, tables and the page.
    """Compute everything the report shows, write ``report.json``, the PNGs and ``report.html``.

    Parameters
    ----------
    out : output directory (``report.html``, ``report.json``, ``figures/``)
    model_dir : surrogate models, a directory with one model directory per vehicle
        (``passenger/`` and ``freight/`` serve crh2 and c70; default: the shipped models,
        package data ``surrogate/models``)
    validation : ``validation.json`` of ``frog validate`` (path or loaded dict); ``None``
        → ``out/validate/validation.json`` when it exists (else the page says so)
    samples : Monte Carlo samples of each life query
    seed : seed of everything random (see the module notes)
    simulate_root : where ``simulate-<vehicle>/passage.npz`` are reused from (``None``:
        always run the solver)
    traffic : vehicles per day of any number of vehicle types (``frog life --traffic``, or
        a :class:`reliability.sn.TrafficMix`; default the shipped estimate, passenger and
        freight); the report covers each vehicle of it and the mix
    life_settings : :class:`LifeSettings` (default: the source's)
    box_samples, sobol_samples : surrogate samples of the box plots; Sobol' base samples
    interval_samples : samples per ensemble member of the surrogate interval (default
        ``frog life``'s)
    solver_settings : settings of a fresh nominal passage (default production); a passage
        is reused from ``simulate_root`` only with the production settings
    command : the command line recorded on the page
    progress : optional callable ``progress(text)`` told what is being computed
    target_years : the target of the table P(life < target) by method (traffic mix)
    pf_samples : importance samples / subset samples per level of that table (default
        ``frog life``'s)
    vehicles : the vehicles of the report, labels of the traffic (default: all of them)
    models : per vehicle (label or name) its model directory or loaded model (as
        ``frog life --model VEHICLE=DIR``); the others from ``model_dir`` or the shipped
    turnout : the turnout of the nominal passages and the frog geometry (default
        ``Turnout.default()``); a passage is reused from ``simulate_root`` only without it
    study : name, description and directory of the study the report is of (``frog study``)
    comparison : :func:`reliability.study.compare.compare_studies`'s answer: a section
        comparing two studies

    Returns
    -------
    dict
        The report (what ``report.json`` holds) plus ``html`` (the page's path).
    """
    from highfidelity import __version__, distribution_version
    from highfidelity.runs.dataset import atomic_write_text

    from highfidelity.vehicle.presets import resolve_vehicle

    from .life import DEFAULT_TRAFFIC, INTERVAL_SAMPLES, _load_models
    from .sn import TrafficMix

    t0 = time.perf_counter()
    samples = int(check_number("--samples", samples, 1000, 1e9, integer=True))
    seed = int(check_number("--seed", seed, 0, 2 ** 63 - 1, integer=True))
    target_years = float(check_number("--target-years", target_years, 0, 1e4, lo_open=True))
    box_samples = int(check_number("box_samples", box_samples, 100, 1e7, integer=True))
    sobol_samples = int(check_number("sobol_samples", sobol_samples, 16, 1e6, integer=True))
    st = life_settings or LifeSettings()
    tm = traffic if isinstance(traffic, TrafficMix) else TrafficMix.parse(traffic or DEFAULT_TRAFFIC)
    vehicles = tuple(vehicles) if vehicles else tm.vehicles  # default: each vehicle of the traffic
    defs = {v: tm.definition(v) if v in tm.vehicles else resolve_vehicle(v) for v in vehicles}
    isamp = INTERVAL_SAMPLES if interval_samples is None else int(interval_samples)
    loaded = _load_models(vehicles, model_dir, models, defs)
    dirs = {v: d for v, (_, d) in loaded.items()}
    models_by = {v: m for v, (m, _) in loaded.items()}
    val = load_validation(validation)
    out = output_directory(out, "--out")
    figdir = output_directory(out / "figures", "--out")
    child = np.random.SeedSequence(seed).spawn(2 * len(vehicles))
    figures: dict[str, str] = {}
    life_results: dict[str, Any] = {}  # vehicle (or mix) → LifeResult, for the table
    report: dict[str, Any] = {
        "format": REPORT_FORMAT,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": command or "frog report",
        # the installed distribution's version and, apart, the solver's (highfidelity)
        "distribution_version": distribution_version(),
        "solver_version": __version__,
        "seed": seed,
        "samples": samples,
        "study": None if study is None else dict(study),
        "vehicles": {},
    }
    say = progress if progress is not None else (lambda text: log.info("report: %s", text))
    query = dict(samples=samples, traffic=tm, seed=seed, settings=st, interval_samples=isamp,
                 model_dir=model_dir, models=dirs)
    for vi, v in enumerate(vehicles):
        block, figs, lres = vehicle_section(
            v, defs[v], models_by[v], dirs[v], figdir, query=query,
            seeds=(child[2 * vi], child[2 * vi + 1]),
            box_samples=box_samples, sobol_samples=sobol_samples,
            simulate_root=None if simulate_root is None else Path(simulate_root),
            solver_settings=solver_settings, turnout=turnout, say=say)
        report["vehicles"][v] = block
        figures.update(figs)
        life_results[v] = lres
    # the traffic mix: what `frog life` answers by default
    mix_vehicle = "mix" if len(vehicles) > 1 else vehicles[0]
    report["mix"], figs, life_results["mix"] = mix_section(
        mix_vehicle, models_by[vehicles[0]].sections_m, figdir, query=query,
        target_years=target_years, pf_samples=pf_samples, say=say)
    figures.update(figs)
    # validation against the solver (read first, above: a wrong path fails before the work)
    report["validation"], figs = validation_section(val, report["vehicles"], figdir)
    figures.update(figs)
    report["comparison"], figs = comparison_section(comparison, figdir)
    figures.update(figs)

    report["settings"] = {
        "life": st.to_dict(),
        "traffic": ",".join(f"{k}={n:g}" for k, n in zip(tm.vehicles, tm.vehicles_per_day)),
        "seeds": {"life_queries": seed, "box_plots_and_sobol": f"children of SeedSequence({seed})"},
        "box_samples": box_samples,
        "sobol": {"base_samples": sobol_samples, "level": SOBOL_LEVEL,
                  "estimators": "Saltelli 2010 (first order), Jansen 1999 (total), bootstrap 95 %"},
        "interval_samples": isamp,
        "solver_settings": (dataclasses.asdict(solver_settings) if solver_settings is not None
                            else "production defaults (highfidelity.solver.runner.SolverSettings())"),
        "turnout": (turnout.to_dict() if turnout is not None
                    else "the default turnout (highfidelity.geometry.turnout.Turnout.default())"),
    }
    report["figures"] = {k: str(Path(p).relative_to(out)) for k, p in figures.items()}
    report["tables"] = _tables(out, life_results, models_by, defs)
    report["wall_s"] = round(time.perf_counter() - t0, 3)
    atomic_write_text(out / "report.json", json.dumps(report, indent=2, allow_nan=False))
    say("writing the page")
    page = render_html(report, out)
    path = atomic_write_text(out / "report.html", page)
    return dict(report, html=str(path))


def _tables(out: Path, life_results: Mapping[str, Any], models, definitions) -> dict[str, str]:
    """The spreadsheet tables next to report.json: ``frog life --csv``'s for each vehicle
    alone and the mix, ``frog predict --csv``'s for each vehicle at its nominal inputs."""
    import pandas as pd

    from highfidelity.tables import write_table
    from highfidelity.vehicle.case import Case
    from surrogate.prediction import predict_summary, stress_table

    from .tables import life_table

    table = pd.concat([life_table(r, vehicle=k, members=r.meta.get("member_results", ()))
                       for k, r in life_results.items()], ignore_index=True)
    stress = pd.concat([stress_table(predict_summary(models[v], Case.nominal(d))).assign(vehicle=v)
                        for v, d in definitions.items()], ignore_index=True)  # the report's labels
    return {"life": str(write_table(table, out / LIFE_TABLE_FILE).relative_to(out)),
            "stress": str(write_table(stress, out / STRESS_TABLE_FILE).relative_to(out))}
