"""``frog track``, ``frog static``, ``frog simulate`` and ``frog geometry``: the solver's
commands.  Parse, call the library, print; heavy modules are imported inside the handlers
so ``frog --help`` and the other subcommands start fast.

Command layer: imports the solver library and :mod:`.program`.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..geometry.turnout import load_turnout
from ..params import ParameterError, output_directory
from .program import (add_contact_model_arg, add_turnout_arg, add_vehicle_arg, add_vehicle_args,
                      announce_compilation, json_format, parse_sets, print_json)

__all__ = ["register"]


def _dir_name(given: str, vehicle) -> str:
    """The default output directory's suffix: the name given (``passenger``), or the
    vehicle's own name for a file (a path would nest directories)."""
    from ..vehicle.presets import given_label

    return given_label(given) or vehicle.name


# ---------------------------------------------------------------------- track --
def _cmd_track(args) -> int:
    from ..track.assembly import build_track
    from ..track.static import track_summary

    track = build_track(load_turnout(args.turnout))
    summary = {"format": json_format("track"), **track_summary(track)}
    if args.json:
        print_json(summary)
        return 0
    print(f"frog track model: {summary['dofs']} DOF")
    for r in summary["rails"]:
        print(f"  {r['name']:9s} x {r['x_start_m']:7.2f} .. {r['x_end_m']:6.2f} m, "
              f"{r['elements']:4d} elements, {r['output_sections']:4d} output sections")
    print("  (output sections: the mesh nodes, where frog static gives the stress; a passage, "
          "frog simulate, records the point rail every 0.05 m)")
    for key, value in summary.items():
        if key not in ("rails", "dofs", "format", "track_stiffness"):
            print(f"  {key}: {value}")
    stiff = summary["track_stiffness"]
    print("  vertical track stiffness, kN/mm (one load ÷ the rail's deflection under it):")
    print("    x (m)  " + "".join(f"{x:7.2f}" for x in stiff["x_m"]))
    for name in ("plain", "wing", "point"):
        cells = "".join("      -" if k is None else f"{k:7.1f}" for k in stiff[f"{name}_kn_per_mm"])
        print(f"    {name:7s}{cells}")
    return 0


# --------------------------------------------------------------------- static --
def _cmd_static(args) -> int:
    from ..track.assembly import build_track
    from ..track.static import static_check

    from ..geometry.turnout import RAIL_NAMES
    from ..params import check_number

    if args.load_kn is not None and args.vehicle is not None:
        raise ParameterError("static: give either --load-kn or --vehicle, not both")
    if args.vehicle is not None:
        from .program import cli_vehicle

        vehicle = cli_vehicle(args.vehicle)  # a bad name or file: one line, before the model
    # cheap checks first, before the track model is built (its extent bounds --position-m)
    check_number("--position-m", args.position_m)
    if args.rail not in RAIL_NAMES:
        from ..params import did_you_mean

        raise ParameterError(f"--rail: unknown rail {args.rail!r}{did_you_mean(args.rail, RAIL_NAMES)}; "
                             f"choose one of {', '.join(RAIL_NAMES)}")
    if args.load_kn is not None:
        # a wheel load presses down (> 0); 1 MN is far beyond any rail vehicle's wheel
        check_number("--load-kn", args.load_kn, 0.0, 1000.0, lo_open=True)
    track = build_track(load_turnout(args.turnout))
    x_rail = track.rail(args.rail).node_x_m  # the load must stand on the loaded rail
    check_number("--position-m", args.position_m, float(x_rail[0]), float(x_rail[-1]))
    kwargs = {}
    if args.vehicle is not None:
        v = vehicle
        offsets = v.axle_offsets_m() - v.axle_offsets_m()[0]  # leading axle at the position
        kwargs["axle_loads_n"] = [(args.position_m + float(o), v.static_wheel_load_n) for o in offsets]
    else:
        load_kn = 100.0 if args.load_kn is None else args.load_kn
        kwargs["load_n"] = load_kn * 1e3
    result = static_check(track, rail=args.rail, position_m=args.position_m, **kwargs)
    out = {"format": json_format("static"), **result.to_json()}
    # one key per number: the loaded rail's deflection is given at its sections_m
    out["deflection_along"][out["rail"]].pop("x_m", None)
    if args.out:
        from ..plots import plot_static

        out_dir = output_directory(args.out)
        from ..runs.dataset import atomic_write_text

        atomic_write_text(out_dir / "static.json", json.dumps(out, indent=2))
        out["figure"] = str(plot_static(result, out_dir / "static.png"))
    if args.json:
        print_json(out)
        return 0
    loads = out["loads"]
    what = "static load" if len(loads) == 1 else f"{len(loads)} static wheel loads"
    print(f"{what} (reported point: rail '{out['rail']}' at x = {out['position_m']:.3f} m):")
    for ld in loads:
        extra = (f": deflection {ld['deflection_mm']:.3f} mm, rail-bottom stress {ld['rail_bottom_stress_mpa']:.1f} MPa"
                 if "deflection_mm" in ld else "")
        print(f"  {ld['load_kn']:7.1f} kN on rail '{ld['rail']}' at x = {ld['x_m']:8.3f} m{extra}")
    print(f"  deflection at the reported point   {out['deflection_mm']:.3f} mm")
    print(f"  rail-bottom stress there           {out['rail_bottom_stress_mpa']:.1f} MPa")
    print(f"  track stiffness there              {out['track_stiffness_kn_per_mm']:.1f} kN/mm "
          f"(one load ÷ the rail's deflection under it)")
    print(f"  max rail-bottom stress             {out['max_stress_mpa']:.1f} MPa at x = {out['max_stress_x_m']:.3f} m "
          f"(output sections and load points of rail '{out['rail']}')")
    if "figure" in out:
        print(f"  figure: {out['figure']}")
    return 0


def _cmd_simulate(args) -> int:
    import time

    from ..solver.runner import SimulationError, SolverSettings, simulate
    from ..vehicle.case import Case
    from .program import cli_vehicle

    vehicle = cli_vehicle(args.vehicle)
    sets = parse_sets(args.set)
    if args.speed_kmh is not None:
        if "speed_kmh" in sets:
            raise ParameterError("--speed-kmh and --set speed_kmh given both")
        sets["speed_kmh"] = args.speed_kmh
    case = Case.checked(vehicle, **sets)  # the vehicle's own input ranges
    turnout = load_turnout(args.turnout)
    make = SolverSettings.reference if args.reference else SolverSettings
    settings = make(contact_model=args.contact_model)
    out_dir = Path(args.out) if args.out else Path("out") / f"simulate-{_dir_name(args.vehicle, vehicle)}"
    output_directory(out_dir, make=False)  # a bad --out is refused before the passage
    from .program import KERNEL_MODULES, uncached_kernel_modules

    compiles = bool(uncached_kernel_modules(KERNEL_MODULES["simulate"][0]))
    announce_compilation(args, "simulate")
    t0 = time.perf_counter()
    try:
        passage = simulate(case, turnout, settings, vehicle=vehicle)
    except SimulationError as exc:
        print(f"frog: simulation failed: {exc}", file=sys.stderr)
        return 1
    summary = {"format": json_format("simulate"), **passage.summary()}
    summary.pop("speed_kmh")  # one key per number: it is inputs.speed_kmh
    summary["total_s"] = round(time.perf_counter() - t0, 3)
    output_directory(out_dir)
    from ..plots import plot_passage

    summary["passage_file"] = str(passage.save(out_dir / "passage.npz"))
    summary["figures"] = plot_passage(passage, out_dir)
    from ..runs.dataset import atomic_write_text

    atomic_write_text(out_dir / "summary.json", json.dumps(summary, indent=2))
    if args.json:
        print_json(summary)
        return 0
    print(f"{case.vehicle} at {case.speed_kmh:g} km/h over the frog: "
          f"{summary['steps']} steps of {summary['dt_s']:.1e} s, {summary['dofs']} DOF, "
          f"time loop {summary['wall_s']:.2f} s"
          + (" (with the kernels' compilation: a first run)" if compiles else ""))
    print(f"  max peak rail-bottom stress {summary['max_peak_stress_mpa']:.1f} MPa at "
          f"x = {summary['critical_section_m']:.2f} m of the point rail")
    start = summary["transfer_start_x_m"]
    print(f"  peak wheel load {summary['peak_wheel_load_factor']:.2f} x static "
          f"({summary['peak_wheel_load_20hz_factor']:.2f} x at 20 Hz), longest wheel "
          f"flight {summary['max_wheel_flight_ms']:.1f} ms, point rail takes the leading wheel at "
          + (f"x = {start:.2f} m" if start is not None else "no x (never)"))
    print(f"  passage: {summary['passage_file']}")
    for path in summary["figures"].values():
        print(f"  figure:  {path}")
    return 0


def _cmd_geometry(args) -> int:
    from ..contact.frog_geometry import frog_geometry
    from .program import cli_vehicle

    vehicle = cli_vehicle(args.vehicle)
    turnout = load_turnout(args.turnout)
    out_dir = Path(args.out) if args.out else Path("out") / f"geometry-{_dir_name(args.vehicle, vehicle)}"
    output_directory(out_dir, make=False)  # refused before the tables are built
    from ..vehicle.presets import vehicle_identity

    from ..solver.runner import contact_tables

    # the tables from the disk cache (a solver's, the same build) where a run made them
    contact = contact_tables(turnout, vehicle)
    result = {"format": json_format("geometry"), **frog_geometry(vehicle, turnout, contact=contact),
              **vehicle_identity(vehicle)}
    output_directory(out_dir)
    from ..plots import plot_geometry

    result["figures"] = plot_geometry(result, out_dir)
    from ..params import atomic_write_text

    atomic_write_text(out_dir / "geometry.json", json.dumps(result, indent=2, allow_nan=False))
    if args.json:
        print_json(result)
        return 0

    def at(key):
        v = result[key]
        return "none" if v is None else f"{v:.3f} m"

    from ..plots import profile_title

    print(f"{vehicle.name}: {profile_title(result['wheel_profile'])} wheel over the frog "
          "(rigid, unloaded)")
    print(f"  transfer starts at x = {at('transfer_start_x_m')} (top width "
          f"{result['transfer_start_top_width_mm']} mm), ends at x = {at('transfer_end_x_m')} "
          f"(top width {result['transfer_end_top_width_mm']} mm)")
    print(f"  wheel path: lowest {min(result['wheel_path_mm']):.2f} mm, largest slope change "
          f"{result['largest_slope_change_mrad']:.2f} mrad at x = {result['largest_slope_change_x_m']:.2f} m")
    print(f"  plain track: equivalent conicity {result['equivalent_conicity']:.4f} at 3 mm amplitude")
    for path in result["figures"].values():
        print(f"  figure: {path}")
    return 0


def register(sub) -> None:
    """Add the solver's subcommands to ``frog``'s subparsers."""
    p = sub.add_parser("track", help="summarise the finite-element model of the frog")
    add_turnout_arg(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_track)

    p = sub.add_parser("static", help="static wheel loads on one rail: deflection and rail-bottom stress")
    p.add_argument("--rail", default="point", help="plain, wing, point or wing_far (default: point)")
    p.add_argument("--position-m", type=float, default=1.0,
                   help="load position x from the point-rail tip, m (default 1.0)")
    p.add_argument("--load-kn", type=float, default=None, help="one wheel load, kN (default 100)")
    add_vehicle_arg(p, default=None, extra="instead of --load-kn: a vehicle's static wheel "
                    "loads, leading axle at --position-m; ")
    p.add_argument("--out", metavar="DIR", default=None, help="write static.json and static.png here")
    add_turnout_arg(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_static)

    p = sub.add_parser("simulate", help="one vehicle passage over the frog (high-fidelity solver)")
    add_vehicle_args(p)
    p.add_argument("--speed-kmh", type=float, default=None, help="speed, km/h (default nominal)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write passage.npz, summary.json and PNG plots here "
                        "(default out/simulate-VEHICLE)")
    add_contact_model_arg(p)
    p.add_argument("--reference", action="store_true",
                   help="the reference configuration (solver 0.3.0's numerics: full track "
                        "model, Zhai's method, dt 1e-5 s; ~3x slower) instead of the fast default")
    add_turnout_arg(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_simulate)

    p = sub.add_parser("geometry", help="the frog's contact geometry: rigid wheel path, load "
                                        "transfer, conicity (real wheel and rail profiles)")
    add_vehicle_arg(p, extra="whose wheel profile (crh2: LMA; c70, c70-empty: LM); ")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write geometry.json, wheel_path.png and contact_points.png here "
                        "(default out/geometry-VEHICLE)")
    add_turnout_arg(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_geometry)


