"""Subcommands of ``frog`` that belong to the high-fidelity solver.

Thin wrappers: parse, validate, call the library, print.  Heavy modules are imported
inside the handlers so ``frog --help`` and the other subcommands start fast.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .params import ParameterError

__all__ = ["register", "load_turnout", "print_json", "run_program", "add_vehicle_args", "parse_sets",
           "foreign_package", "quiet_libraries", "show_progress", "progress_bar", "add_common_options"]


#: The top-level packages of this distribution (``surrogate`` and ``reliability`` are also
#: the names of unrelated projects on the package index).
PACKAGES = ("highfidelity", "surrogate", "reliability")
DISTRIBUTION = "frog-fatigue"


def foreign_package(names=PACKAGES) -> str | None:
    """``None`` when every imported package of ``names`` is this project's, else the one
    line that says which one is not (its ``__distribution__`` marker is missing)."""
    import importlib

    for name in names:
        try:
            mod = importlib.import_module(name)
        except Exception as exc:  # a foreign package's __init__ may fail in any way
            return (f"package {name!r} cannot be imported ({type(exc).__name__}: {exc}); "
                    f"reinstall {DISTRIBUTION}").replace("\n", " ")
        if getattr(mod, "__distribution__", None) != DISTRIBUTION:
            where = getattr(mod, "__file__", None) or ", ".join(getattr(mod, "__path__", []))
            return (f"the imported package {name!r} ({where}) is not {DISTRIBUTION}'s: an unrelated "
                    f"project of the same name shadows it; uninstall that project or install "
                    f"{DISTRIBUTION} in its own virtual environment")
    return None


#: Libraries whose INFO logging (Dask's ~30 lines of scheduler/nanny/worker start-up per
#: cluster, optuna's line per trial, numba's compiler notes) stays at WARNING unless ``-v``.
QUIET_LOGGERS = ("distributed", "dask", "numba", "optuna", "tornado", "bokeh")


def quiet_libraries(verbose: bool) -> None:
    """Set the third-party loggers to WARNING (INFO with ``verbose``).

    ``distributed`` configures its own loggers when it is imported — also in every worker
    process a local cluster spawns — from the Dask config, so its level is set through the
    environment (``DASK_LOGGING__DISTRIBUTED``, inherited by the workers) before the import;
    a value the user set is kept."""
    import logging
    import os

    level = logging.INFO if verbose else logging.WARNING
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "info" if verbose else "warning")
    for name in QUIET_LOGGERS:
        logging.getLogger(name).setLevel(level)
    if "optuna" in sys.modules:  # optuna has its own handler; set again on its import
        sys.modules["optuna"].logging.set_verbosity(level)


def show_progress(args) -> bool:
    """Progress bars (tqdm, on stderr): on unless ``--quiet`` or stderr is not a terminal."""
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def progress_bar(args, *, total: float | None, desc: str, unit: str):
    """A tqdm bar on stderr for a long command (disabled as :func:`show_progress` says)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, disable=not show_progress(args),
                dynamic_ncols=True, leave=False)


def run_program(prog: str, args) -> int:
    """Run a parsed command's handler the way every program of the toolkit does: logging
    at WARNING (INFO with ``-v``; third-party libraries too, :func:`quiet_libraries`), a
    ParameterError as one line ``PROG: error: …`` with exit code 2, Ctrl-C as
    ``PROG: interrupted`` with 130, a closed pipe (``frog life --json | head``) quietly."""
    import logging

    verbose = bool(getattr(args, "verbose", False))
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    quiet_libraries(verbose)
    try:
        return int(args.handler(args) or 0)
    except BrokenPipeError:
        import os

        # the reader went away: nothing more can be printed; silence the flush at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except ParameterError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


def add_common_options(parser: argparse.ArgumentParser, *, on_subcommand: bool = False) -> None:
    """``-v/--verbose`` and ``-q/--quiet`` on a program and on each of its subcommands
    (``frog -v life`` and ``frog life -v`` both work; on a subcommand the defaults are
    suppressed so they do not overwrite the program's)."""
    default = argparse.SUPPRESS if on_subcommand else False
    have = parser._option_string_actions
    if "--verbose" not in have:
        parser.add_argument("-v", "--verbose", action="store_true", default=default,
                            help="log progress (INFO) to stderr, also of Dask, numba and optuna")
    if "--quiet" not in have:
        parser.add_argument("-q", "--quiet", action="store_true", default=default,
                            help="no progress bars or progress lines on stderr")


def json_format(command: str) -> str:
    """The ``format`` key of a command's JSON output (layouts in the README's "JSON
    layouts"; the number changes whenever a key is renamed or removed)."""
    return f"frog-fatigue/{command}/1"


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def load_turnout(path: str | None):
    from .turnout import Turnout

    return Turnout.default() if path is None else Turnout.from_toml(path, base=Turnout.default())


def _add_turnout_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--turnout", metavar="FILE", default=None,
                   help="turnout parameters (TOML); keys not given keep the defaults")


# ---------------------------------------------------------------------- track --
def _cmd_track(args) -> int:
    from .static import track_summary
    from .track import build_track

    track = build_track(load_turnout(args.turnout))
    summary = {"format": json_format("track"), **track_summary(track)}
    if args.json:
        print_json(summary)
        return 0
    print(f"frog track model: {summary['dofs']} DOF")
    for r in summary["rails"]:
        print(f"  {r['name']:9s} x {r['x_start_m']:7.2f} .. {r['x_end_m']:6.2f} m, "
              f"{r['elements']:4d} elements, {r['output_sections']:4d} output sections")
    for key, value in summary.items():
        if key not in ("rails", "dofs", "format"):
            print(f"  {key}: {value}")
    return 0


# --------------------------------------------------------------------- static --
def _cmd_static(args) -> int:
    from .static import static_check
    from .track import build_track

    from .params import check_number
    from .turnout import RAIL_NAMES

    if args.load_kn is not None and args.vehicle is not None:
        raise ParameterError("static: give either --load-kn or --vehicle, not both")
    # cheap checks first, before the track model is built (its extent bounds --position-m)
    check_number("--position-m", args.position_m)
    if args.rail not in RAIL_NAMES:
        from .params import did_you_mean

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
        from .vehicle import vehicle_by_name

        v = vehicle_by_name(args.vehicle)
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
        from .plots import plot_static

        out_dir = Path(args.out)
        out_dir.mkdir(parents=True, exist_ok=True)
        from .dataset import atomic_write_text

        atomic_write_text(out_dir / "static.json", json.dumps(out, indent=2))
        out["figure"] = str(plot_static(result, out_dir / "static.png"))
    if args.json:
        print_json(out)
        return 0
    print(f"static load on rail '{out['rail']}' at x = {out['position_m']:.3f} m, "
          f"{out['load_kn']:.1f} kN")
    print(f"  deflection at the load      {out['deflection_mm']:.3f} mm")
    print(f"  rail-bottom stress there    {out['rail_bottom_stress_mpa']:.1f} MPa")
    i = max(range(len(out['stress_mpa'])), key=lambda k: out['stress_mpa'][k])
    print(f"  max rail-bottom stress      {out['stress_mpa'][i]:.1f} MPa at x = {out['sections_m'][i]:.3f} m")
    if "figure" in out:
        print(f"  figure: {out['figure']}")
    return 0


# ------------------------------------------------------------------- simulate --
def parse_sets(items: list[str] | None) -> dict[str, float]:
    """``--set NAME=VALUE`` pairs → {name: float}; names are checked by ``Case``."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ParameterError(f"--set: expected NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(f"--set {name}: expected a number, got {value!r}") from None
    return out


def _cmd_simulate(args) -> int:
    import time

    from .case import Case
    from .simulate import SimulationError, SolverSettings, simulate

    sets = parse_sets(args.set)
    if args.speed_kmh is not None:
        if "speed_kmh" in sets:
            raise ParameterError("--speed-kmh and --set speed_kmh given both")
        sets["speed_kmh"] = args.speed_kmh
    case = Case.nominal(args.vehicle, **sets)
    t0 = time.perf_counter()
    try:
        passage = simulate(case, load_turnout(args.turnout),
                           SolverSettings(contact_model=args.contact_model))
    except SimulationError as exc:
        print(f"frog: simulation failed: {exc}", file=sys.stderr)
        return 1
    summary = {"format": json_format("simulate"), **passage.summary()}
    summary.pop("speed_kmh")  # one key per number: it is inputs.speed_kmh
    summary["total_s"] = round(time.perf_counter() - t0, 3)
    out_dir = Path(args.out) if args.out else Path("out") / f"simulate-{args.vehicle}"
    out_dir.mkdir(parents=True, exist_ok=True)
    from .plots import plot_passage

    summary["passage_file"] = str(passage.save(out_dir / "passage.npz"))
    summary["figures"] = plot_passage(passage, out_dir)
    from .dataset import atomic_write_text

    atomic_write_text(out_dir / "summary.json", json.dumps(summary, indent=2))
    if args.json:
        print_json(summary)
        return 0
    print(f"{case.vehicle} at {case.speed_kmh:g} km/h over the frog: "
          f"{summary['steps']} steps of {summary['dt_s']:.1e} s, {summary['dofs']} DOF, "
          f"{summary['wall_s']:.2f} s")
    print(f"  max peak rail-bottom stress {summary['max_peak_stress_mpa']:.1f} MPa at "
          f"x = {summary['critical_section_m']:.2f} m of the point rail")
    start = summary["transfer_start_x_m"]
    print(f"  peak wheel load {summary['peak_wheel_load_factor']:.2f} x static, longest wheel "
          f"flight {summary['max_wheel_flight_ms']:.1f} ms, point rail takes the leading wheel at "
          + (f"x = {start:.2f} m" if start is not None else "no x (never)"))
    print(f"  passage: {summary['passage_file']}")
    for path in summary["figures"].values():
        print(f"  figure:  {path}")
    return 0


def _add_contact_model_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--contact-model", choices=("profile", "cone"), default="profile",
                   help="profile (default): the vehicle's real wheel profile (LMA / LM) on the "
                        "real rail heads; cone: conical treads, the simplification to compare")


def _cmd_geometry(args) -> int:
    from .frog_geometry import frog_geometry

    turnout = load_turnout(args.turnout)
    out_dir = Path(args.out) if args.out else Path("out") / f"geometry-{args.vehicle}"
    result = {"format": json_format("geometry"), **frog_geometry(args.vehicle, turnout)}
    out_dir.mkdir(parents=True, exist_ok=True)
    from .plots import plot_geometry

    result["figures"] = plot_geometry(result, out_dir)
    from .params import atomic_write_text

    atomic_write_text(out_dir / "geometry.json", json.dumps(result, indent=2, allow_nan=False))
    if args.json:
        print_json(result)
        return 0

    def at(key):
        v = result[key]
        return "none" if v is None else f"{v:.3f} m"

    print(f"{args.vehicle}: {result['wheel_profile']} wheel over the frog (rigid, unloaded)")
    print(f"  transfer starts at x = {at('transfer_start_x_m')} (top width "
          f"{result['transfer_start_top_width_mm']} mm), ends at x = {at('transfer_end_x_m')} "
          f"(top width {result['transfer_end_top_width_mm']} mm)")
    print(f"  wheel path: lowest {min(result['wheel_path_mm']):.2f} mm, largest slope change "
          f"{result['largest_slope_change_mrad']:.2f} mrad at x = {result['largest_slope_change_x_m']:.2f} m")
    print(f"  plain track: equivalent conicity {result['equivalent_conicity']:.4f} at 3 mm amplitude")
    for path in result["figures"].values():
        print(f"  figure: {path}")
    return 0


def add_vehicle_args(p: argparse.ArgumentParser) -> None:
    """``--vehicle`` and ``--set NAME=VALUE`` as ``simulate`` and ``predict`` share them."""
    from .inputs import INPUT_NAMES

    p.add_argument("--vehicle", choices=("passenger", "freight"), default="passenger",
                   help="passenger = CRH2 motor car, freight = loaded C70 (default passenger)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="set one of the 7 random inputs (unset ones at nominal): "
                        + ", ".join(INPUT_NAMES))


def register(sub) -> None:
    """Add the solver's subcommands to ``frog``'s subparsers."""
    p = sub.add_parser("track", help="summarise the finite-element model of the frog")
    _add_turnout_arg(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_track)

    p = sub.add_parser("static", help="static wheel loads on one rail: deflection and rail-bottom stress")
    p.add_argument("--rail", default="point", help="plain, wing, point or wing_far (default: point)")
    p.add_argument("--position-m", type=float, default=1.0,
                   help="load position x from the point-rail tip, m (default 1.0)")
    p.add_argument("--load-kn", type=float, default=None, help="one wheel load, kN (default 100)")
    p.add_argument("--vehicle", default=None,
                   help="instead of --load-kn: a vehicle's static wheel loads (passenger|freight), "
                        "leading axle at --position-m")
    p.add_argument("--out", metavar="DIR", default=None, help="write static.json and static.png here")
    _add_turnout_arg(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_static)

    p = sub.add_parser("simulate", help="one vehicle passage over the frog (high-fidelity solver)")
    add_vehicle_args(p)
    p.add_argument("--speed-kmh", type=float, default=None, help="speed, km/h (default nominal)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write passage.npz, summary.json and PNG plots here "
                        "(default out/simulate-VEHICLE)")
    _add_contact_model_arg(p)
    _add_turnout_arg(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_simulate)

    p = sub.add_parser("geometry", help="the frog's contact geometry: rigid wheel path, load "
                                        "transfer, conicity (real wheel and rail profiles)")
    p.add_argument("--vehicle", choices=("passenger", "freight"), default="passenger",
                   help="whose wheel profile (default passenger: LMA; freight: LM)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write geometry.json, wheel_path.png and contact_points.png here "
                        "(default out/geometry-VEHICLE)")
    _add_turnout_arg(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(handler=_cmd_geometry)

    from .design import add_design_command

    add_design_command(sub)
    try:
        from .generate import add_generate_command
    except ImportError:  # generate.py not complete yet
        add_generate_command = None
    if add_generate_command is not None:
        add_generate_command(sub)
