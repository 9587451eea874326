"""``frog study run`` / ``frog study status`` and ``frog compare``
(:mod:`reliability.study` does the work; this module parses and prints).

Command layer: imports the library and :mod:`highfidelity.cli`.
"""
from __future__ import annotations

import sys
from pathlib import Path

from highfidelity.cli import (Parser, add_common_options, command_line, integer, print_json, progress_bar,
                              show_progress)

__all__ = ["register"]


def _fmt(v, spec=".3g") -> str:
    return "inf" if v is None else format(v, spec)


def _cmd_run(args) -> int:
    import logging

    from highfidelity.cli import quiet_dask

    from ..study.context import StageIncomplete
    from ..study.runner import run_study

    quiet_dask()
    if not logging.getLogger().isEnabledFor(logging.INFO):
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
    command = command_line(f"frog study run {args.study}")
    try:
        res = run_study(args.study, args.out, scheduler=args.scheduler, workers=args.workers,
                        progress=show_progress(args),
                        bar=lambda desc, total, unit: progress_bar(args, total=total, desc=desc, unit=unit),
                        command=command)
    except StageIncomplete as exc:
        print(f"frog: error: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print_json(res)
        return 0 if res["passed"] else 1
    print(f"study {res['study']} ({res['dir']}): {len(res['ran'])} stage(s) run, "
          f"{len(res['stages']) - len(res['ran'])} up to date, {res['wall_s']:.1f} s")
    for sid, s in res["stages"].items():
        if s["action"] != "skipped":
            extra = f", {s['wall_s']:.1f} s" if s["action"] == "ran" else " (an existing artifact)"
            print(f"  {sid:32s} {s['action']}{extra}")
    for v, ok in res["validation_passed"].items():
        print(f"  validation {v}: {'passed' if ok else 'FAILED'}")
    for lv, d in res["life"].items():
        iv = d["median_life_interval_years"]
        civ = f" [{_fmt(iv[0])}, {_fmt(iv[1])}]" if iv else ""
        print(f"  survival {lv} %: critical section x = {d['critical_section_m']:.2f} m, median life "
              f"{_fmt(d['median_life_years'])}{civ} years, 1 % {_fmt(d['p1_life_years'])} years")
    print(f"report: {res['report']}")
    return 0 if res["passed"] else 1


def _cell(d: dict) -> str:
    s = d["state"]
    if d.get("rounds") is not None and s != "done" and d["rounds"]:
        s += (f" ({d['rounds']} round{'s' if d['rounds'] != 1 else ''}, "
              f"{d['cases_done']}/{d['cases_total']} runs)")
    elif d.get("cases_total") is not None and s != "done":
        s += f" ({d['cases_done']}/{d['cases_total']} cases)"
    elif d.get("stopped_by"):
        s += f" (stopped by {d['stopped_by']})"
    elif d.get("reused"):
        s += " (reused)"
    return s


def _cmd_status(args) -> int:
    from ..study.stages import MIX_STAGES
    from ..study.status import study_status

    st = study_status(args.dir)
    if args.json:
        print_json(st)
        return 0
    print(f"study {st['study']} ({st['study_file']})")
    width = max(10, *(len(v) for v in st["vehicles"]))
    kinds = st["vehicle_stages"]
    print("  " + f"{'vehicle':{width}s}  " + "  ".join(f"{s:22s}" for s in kinds))
    for v, stages in st["vehicles"].items():
        print("  " + f"{v:{width}s}  " + "  ".join(f"{_cell(stages[s]):22s}" for s in kinds))
    print("  " + f"{'mix':{width}s}  " + "  ".join(f"{s} {_cell(st['mix'][s])}" for s in MIX_STAGES))
    n = st["stages"]
    if st["done"]:
        print(f"  all {n['done']} stages done")
    else:
        print(f"  {n['done']} done, {n['stale']} stale, {n['missing']} missing: "
              f"frog study run {st['study_file']}")
    return 0


def _cmd_compare(args) -> int:
    from ..reporting.figures import plot_comparison
    from ..study.compare import compare_studies, comparison_table

    table_path = None
    if args.csv is not None:
        from highfidelity.tables import check_table_path

        table_path = check_table_path("--csv", args.csv)
    cmp = compare_studies(args.dir_a, args.dir_b)
    cmp["figures"] = plot_comparison(cmp, args.out)
    if table_path is not None:
        from highfidelity.tables import write_table

        write_table(comparison_table(cmp), table_path)
    if args.json:
        print_json(cmp)
        return 0
    na, nb = cmp["names"]["a"], cmp["names"]["b"]
    print(f"compare {na} (a: {cmp['a']}) with {nb} (b: {cmp['b']})")
    for lv, d in cmp["levels"].items():
        r, iv = d["median_life_ratio"], d["median_life_ratio_interval"]
        civ = f" [{_fmt(iv[0])}, {_fmt(iv[1])}]" if iv else ""
        print(f"  survival {lv} %: critical section a {d['critical_section_m_a']:.2f} m, "
              f"b {d['critical_section_m_b']:.2f} m; median life a {_fmt(d['median_life_years_a'])}, "
              f"b {_fmt(d['median_life_years_b'])} years, b/a {_fmt(r)}{civ}; 1 % life b/a "
              f"{_fmt(d['p1_life_ratio'])}")
    for v, d in cmp["vehicles"].items():
        parts = []
        for side in ("a", "b"):
            if d[f"in_{side}"]:
                parts.append(f"{side}: peak {d[f'max_peak_stress_mpa_{side}']:.1f} MPa at "
                             f"{d[f'critical_section_m_{side}']:.2f} m, wheel load x"
                             f"{d[f'peak_wheel_load_factor_{side}']:.2f}, flight "
                             f"{d[f'max_wheel_flight_ms_{side}']:.1f} ms")
        print(f"  {v} nominal passage: " + "; ".join(parts))
    for path in cmp["figures"].values():
        print(f"  figure: {path}")
    if table_path is not None:
        print(f"  table: {table_path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("study", help="a study (turnout, fleet, traffic) end to end: run, status",
                       description="design -> generate -> train-surrogate -> validate per vehicle, "
                                   "then life -> report for the traffic; every stage keyed by "
                                   "the digests of its inputs (unchanged stages are skipped).")
    ss = p.add_subparsers(dest="study_command", metavar="{run,status}", parser_class=Parser)
    ss.required = True
    r = ss.add_parser("run", help="run every stage whose output is missing or stale")
    r.add_argument("study", metavar="STUDY.toml", help="the study file (or its directory)")
    r.add_argument("--out", metavar="DIR", default=None,
                   help="the study directory (default: the study file's directory)")
    r.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="existing Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)")
    r.add_argument("--workers", type=integer, default=None, metavar="K",
                   help="local worker processes (default: one per core)")
    r.add_argument("--json", action="store_true", help="machine-readable output")
    r.set_defaults(handler=_cmd_run)
    s = ss.add_parser("status", help="per vehicle and stage: done, stale or missing")
    s.add_argument("dir", metavar="DIR", help="the study directory (or its study file)")
    s.add_argument("--json", action="store_true", help="machine-readable output")
    s.set_defaults(handler=_cmd_status)
    for q in (r, s):
        add_common_options(q, on_subcommand=True)
    c = sub.add_parser("compare", help="two studies side by side: life ratio, stresses, passages")
    c.add_argument("dir_a", metavar="DIR_A", help="study a (the reference)")
    c.add_argument("dir_b", metavar="DIR_B", help="study b (ratios are b / a)")
    c.add_argument("--out", metavar="DIR", default=str(Path("out") / "compare"),
                   help="the figures (default out/compare)")
    c.add_argument("--csv", metavar="FILE", default=None,
                   help="also write the table (one row per survival level and section) as CSV, "
                        "or Parquet when FILE ends in .parquet")
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.set_defaults(handler=_cmd_compare)

