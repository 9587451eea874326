"""The machinery every command of the toolkit shares: the parser class, the way a
program runs a parsed command (logging, one-line errors, exit codes), progress bars, JSON
output and the options several commands take.

Command layer: it may import any library module; no library module imports it.
"""
from __future__ import annotations

import argparse
import difflib
import json
import re
import sys

from ..params import ParameterError, did_you_mean

__all__ = ["Parser", "PACKAGES", "DISTRIBUTION", "foreign_package", "QUIET_LOGGERS",
           "quiet_libraries", "quiet_dask", "show_progress", "progress_bar", "run_program",
           "add_common_options", "json_format", "print_json", "parse_sets", "add_vehicle_args",
           "add_vehicle_arg", "VEHICLE_HELP", "parse_model_args", "cli_vehicle",
           "add_turnout_arg", "add_contact_model_arg", "integer", "version_text",
           "add_version_option", "add_model_dir_arg", "KERNEL_MODULES", "command_line",
           "uncached_kernel_modules", "announce_compilation"]


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line with exit code 2 (argparse's
    own convention), in the toolkit's one format ``PROG: error: <field>: <what>``:

    * an unknown choice (``--vehicle frieght``, ``frog lfie``) names the field, the value,
      the closest allowed one (``did you mean``) and the allowed values;
    * an unknown option (``--sampels``) is matched against the options of the command
      it was given to (``did you mean '--samples'?``);
    * a value of the wrong type (``--speed-kmh fast``, ``--samples 2.5``) names the
      field and what it expects.

    The program's name (``frog``, ``train-surrogate``) leads every message, also one of a
    subcommand's parser (whose ``prog`` is ``frog life``)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog.split()[0]}: error: {_field_first(message)}\n")

    def _check_value(self, action, value):
        if action.choices is not None and value not in action.choices:
            choices = [str(c) for c in action.choices]
            what = "command" if isinstance(action, argparse._SubParsersAction) else "value"
            raise argparse.ArgumentError(
                action, f"unknown {what} {value!r}{did_you_mean(str(value), choices)}; "
                        f"choose from {', '.join(choices)}")

    def _get_value(self, action, arg_string):
        type_func = self._registry_get("type", action.type, action.type)
        if type_func in (int, float):  # argparse's "invalid float value: 'x'"
            try:
                return type_func(arg_string)
            except (TypeError, ValueError):
                kind = "an integer" if type_func is int else "a number"
                raise argparse.ArgumentError(action, f"expected {kind}, got {arg_string!r}") from None
        return super()._get_value(action, arg_string)

    def parse_args(self, args=None, namespace=None):
        ns, extra = self.parse_known_args(args, namespace)
        if extra:
            self.error(self._unrecognized(ns, extra))
        return ns

    def _unrecognized(self, ns, extra: list[str]) -> str:
        """The one line for arguments no parser took: the first unknown option with the
        closest option of the command it was given to."""
        parser = self
        for action in self._actions:  # the subcommand that was chosen, if any
            if isinstance(action, argparse._SubParsersAction):
                chosen = getattr(ns, action.dest, None)
                if chosen in action.choices:
                    parser = action.choices[chosen]
        where = parser.prog
        # each option once, by its first long name (not its aliases: --model for --model-dir)
        options = [next(o for o in a.option_strings if o.startswith("--")) for a in parser._actions
                   if any(o.startswith("--") for o in a.option_strings)]
        more = f" (and {len(extra) - 1} more argument{'s' if len(extra) > 2 else ''})" \
            if len(extra) > 1 else ""
        for token in extra:
            if token.startswith("-") and len(token) > 1 and not _is_number_text(token):
                name = token.split("=", 1)[0]
                best = difflib.get_close_matches(name, options, n=2, cutoff=0.7)
                hint = (" (did you mean " + " or ".join(repr(b) for b in best) + "?)") if best else ""
                return f"{name}: unknown option{hint}; see {where} --help"
        return f"{extra[0]}: unexpected argument{more}; see {where} --help"


def _is_number_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _field_first(message: str) -> str:
    """argparse's messages in the toolkit's ``<field>: <what>`` order."""
    m = re.match(r"argument (\S+?): (.*)$", message, re.S)
    if m:
        names = m.group(1).split("/")
        name = next((n for n in names if n.startswith("--")), names[0])
        return f"{name}: {m.group(2)}"
    m = re.match(r"the following arguments are required: (.*)$", message, re.S)
    if m:
        return f"{m.group(1)}: required, not given"
    m = re.match(r"ambiguous option: (\S+?) could match (.*)$", message, re.S)
    if m:
        return f"{m.group(1)}: ambiguous option, could be {m.group(2)}"
    return message


def integer(text: str) -> int:
    """The one parser of every integer option (``--samples``, ``--pf-samples``, ``--n``,
    ``--spot-checks``, ``--trials``, ``--ensemble``, ``--workers``, ``--seed``, …):
    a plain integer or an integer-valued decimal or scientific notation (``1e5``,
    ``2E6``, ``1.5e3``); ``2.5``, ``1.5e3.2``, ``nan`` or ``inf`` are refused.  Ranges
    are the library's to check (its message names the field and its allowed range)."""
    from decimal import Decimal, InvalidOperation

    s = str(text).strip()
    try:
        d = Decimal(s)
    except InvalidOperation:
        d = None
    if d is None or not d.is_finite() or d != d.to_integral_value():
        raise argparse.ArgumentTypeError(
            f"expected an integer (e.g. 200000 or 2e5), got {text!r}")
    if d.adjusted() > 4000:  # int() of it would build a number of more digits than Python prints
        raise argparse.ArgumentTypeError(f"{text!r} is far out of range")
    return int(d)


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


def quiet_dask(*, import_first: bool = True) -> None:
    """Dask's INFO lines (cluster start/stop, clients) would drown a command's own progress,
    also under ``-v``: importing distributed configures its loggers, so import it first,
    then raise them to WARNING (``frog validate``).  ``import_first=False`` raises only the
    loggers that exist now (``frog generate``, whose cheap checks come before the import)."""
    import logging

    if import_first:
        import distributed  # noqa: F401

    for name in ["distributed", *logging.root.manager.loggerDict]:
        if name == "distributed" or name.startswith("distributed."):
            lg = logging.getLogger(name)
            lg.setLevel(max(logging.WARNING, lg.getEffectiveLevel()))
    # the nanny's WARNING at shutdown ("Worker process still alive after 4.0 seconds,
    # killing": a worker slow to exit on a loaded machine) and on a restart are not the
    # user's business: what happened to a case is in the command's answer (-v shows them)
    if not logging.getLogger().isEnabledFor(logging.INFO):
        logging.getLogger("distributed.nanny").setLevel(logging.ERROR)


def show_progress(args) -> bool:
    """Progress bars (tqdm, on stderr): on unless ``--quiet`` or stderr is not a terminal."""
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def progress_bar(args, *, total: float | None, desc: str, unit: str, scale: bool = False):
    """A tqdm bar on stderr for a long command (disabled as :func:`show_progress` says).

    ``scale`` writes counts and rates in SI units (``1.20M/10.0M``, ``824k samples/s``)
    instead of raw counts (``824687.59sample/s``): for counts in the millions."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=f" {unit}" if scale else unit, unit_scale=scale,
                file=sys.stderr, disable=not show_progress(args), dynamic_ncols=True, leave=False)


def run_program(prog: str, args) -> int:
    """Run a parsed command's handler the way every program of the toolkit does: logging
    at WARNING (INFO with ``-v``; third-party libraries too, :func:`quiet_libraries`), a
    ParameterError as one line ``PROG: error: …`` with exit code 2, a file-system error
    (``OSError``) as one line naming the file with exit code 1, Ctrl-C as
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
    except OSError as exc:
        # a file the system refused (disk full, permissions, a path that is not what it
        # should be): one line naming it, exit 1; the traceback with -v, for a report
        logging.getLogger(prog).info("the file system's error in full", exc_info=True)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{prog}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


class _VersionAction(argparse.Action):
    """``--version`` / ``-V``: :func:`version_text` on stdout, exit 0 (computed on call,
    so building the parser stays cheap)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit(0)


def version_text() -> str:
    """What ``frog --version`` prints: the installed distribution's version (the one
    ``pip`` shows) and, named as such, the solver's (``highfidelity.__version__``, the one
    recorded in every dataset, model and report) with its source digest."""
    from .. import __version__, distribution_version, solver_source_digest

    dist = distribution_version()
    dist_text = (f"{DISTRIBUTION} {dist}" if dist is not None else
                 f"{DISTRIBUTION} (not installed: run from a source tree)")
    return (f"{dist_text} (distribution); solver {__version__} "
            f"(highfidelity, source digest {solver_source_digest()[:12]})")


def add_version_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-V", "--version", action=_VersionAction,
                        help="print the distribution's and the solver's version and exit")


def add_model_dir_arg(p: argparse.ArgumentParser, *, help: str, per_vehicle: bool = False) -> None:
    """``--model-dir DIR`` (alias ``--model``): the option's name is the API's keyword
    (``model_dir=``) and the README's.  ``per_vehicle``: repeatable, each value one
    directory of per-vehicle models or ``VEHICLE=DIR`` (``args.model_dir``, a list, read by
    :func:`parse_model_args`); else one directory (``args.model_dir``, a string)."""
    if per_vehicle:
        p.add_argument("--model-dir", "--model", dest="model_dir", metavar="[VEHICLE=]DIR",
                       action="append", default=None, help=help)
    else:
        p.add_argument("--model-dir", "--model", dest="model_dir", metavar="DIR", default=None,
                       help=help)


_LIFE_KERNELS = ("reliability.engine", "reliability.distributions")
_SOLVER_KERNELS = ("highfidelity.solver.integrator", "highfidelity.contact.fastsim",
                   "highfidelity.contact.hertz", "highfidelity.track.stress",
                   "highfidelity.track.rainflow", "highfidelity.track.beam")
#: ``frog`` commands whose first run in a fresh install compiles numba kernels, the
#: modules holding them and about how long the compilation takes on the project's 2-core
#: machine when it is quiet (``frog life`` ≈ 20 s, issue 23; the solver's kernels took
#: twice as long as the life engine's with an empty NUMBA_CACHE_DIR, docs/notes.md
#: "Issue 23").  ``frog static`` compiles two small kernels (≈ 2 s: not announced),
#: ``track`` and ``geometry`` none; ``validate`` compiles the solver's in its workers.
KERNEL_MODULES = {
    "life": (_LIFE_KERNELS, 20),
    "simulate": (_SOLVER_KERNELS, 40),
    "validate": (_SOLVER_KERNELS, 40),
    "report": (_LIFE_KERNELS + _SOLVER_KERNELS, 60),
}


def uncached_kernel_modules(modules) -> list[str]:
    """The modules of ``modules`` whose numba kernels have no usable cache entry on this
    machine (``__pycache__`` or ``NUMBA_CACHE_DIR``: missing, of another numba, made from
    another version of the source file or for another CPU), so that their first call
    compiles.  A module counts as cached when one of its kernels (``cache=True``, not
    inlined into its callers) has an entry for this code and CPU: numba's index is per
    source file and goes stale for all of a file's kernels at once.  Reads numba's cache
    index (private API): a numba whose layout differs answers ``[]`` (say nothing)."""
    import importlib

    out = []
    try:
        from numba.core.registry import CPUDispatcher
    except Exception:  # noqa: BLE001 - no numba: nothing compiles
        return out
    for name in modules:
        mod = importlib.import_module(name)
        seen = cached = False
        for obj in vars(mod).values():
            if (not isinstance(obj, CPUDispatcher) or getattr(obj, "__module__", None) != name
                    or obj.targetoptions.get("inline", "never") != "never"):
                continue
            try:
                cache = obj._cache
                index = cache._cache_file._load_index()
                key = cache._index_key(None, obj.targetctx.codegen())
            except Exception:  # noqa: BLE001 - another numba's internals
                return []
            seen = True
            if any(isinstance(k, tuple) and k[1:] == key[1:] for k in index):
                cached = True
                break
        if seen and not cached:
            out.append(name)
    return out


def announce_compilation(args, command: str, *, prog: str = "frog") -> bool:
    """Say once on stderr, before the work, that this run compiles ``command``'s numba
    kernels (:data:`KERNEL_MODULES`; the cache is empty or stale, as after an install),
    so that the first answer's wait is explained.  Silent with ``--quiet``; returns
    whether it spoke."""
    spec = KERNEL_MODULES.get(command)
    if spec is None or getattr(args, "quiet", False):
        return False
    modules, seconds = spec
    if not uncached_kernel_modules(modules):
        return False
    print(f"{prog}: compiling kernels once, ≈ {seconds:g} s (numba; cached for later runs)",
          file=sys.stderr, flush=True)
    return True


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


def command_line(fallback: str | None = None) -> str:
    """The command line an artifact records: ``frog …`` as typed, also where the program
    was started as ``python -m reliability.cli …`` (whose ``sys.argv[0]`` is the module's
    file, a path of the machine that ran it); else (``main([...])`` called from Python,
    ``sys.argv`` not the command's) ``fallback``, or ``sys.argv`` as it is."""
    import shlex

    argv = sys.argv
    if argv:
        head = argv[0].replace("\\", "/")
        if head.endswith("frog") or head.endswith("reliability/cli/__main__.py"):
            return "frog " + shlex.join(argv[1:])
    return fallback if fallback is not None else shlex.join(argv)


def json_format(command: str) -> str:
    """The ``format`` key of a command's JSON output (layouts in docs/output_formats.md,
    "JSON layouts"; the number changes whenever a key is renamed or removed)."""
    return f"frog-fatigue/{command}/1"


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def add_turnout_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--turnout", metavar="FILE", default=None,
                   help="turnout parameters (TOML); keys not given keep the defaults")


def add_solver_run_args(p: argparse.ArgumentParser) -> None:
    """The options of a command that runs the solver on Dask (``frog generate``, ``frog
    adapt``): ``--scheduler``, ``--workers``, ``--settings``, ``--turnout``."""
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="existing Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)")
    p.add_argument("--workers", type=integer, default=None, metavar="K",
                   help="local worker processes (default: one per core)")
    p.add_argument("--settings", default=None, metavar="FILE",
                   help="solver settings (TOML, keys of SolverSettings; default: production values)")
    add_turnout_arg(p)


def parse_sets(items: list[str] | None, *, option: str = "--set") -> dict[str, float]:
    """``--set NAME=VALUE`` pairs → {name: float}; an unknown name is refused here (with
    the closest input's name), the values by ``Case`` (for ``--cov``, by the input law)."""
    from ..inputs import INPUT_NAMES

    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ParameterError(f"{option}: expected NAME=VALUE, got {item!r}")
        if name.strip() not in INPUT_NAMES:
            raise ParameterError(f"{option}: unknown input {name.strip()!r}"
                                 f"{did_you_mean(name.strip(), INPUT_NAMES)}; known inputs: "
                                 + ", ".join(INPUT_NAMES))
        if name.strip() in out:  # the last would win silently: refused instead
            raise ParameterError(f"{option}: {name.strip()} given twice")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(f"{option} {name}: expected a number, got {value!r}") from None
    return out


#: ``--vehicle``'s help: what a vehicle may be given as.
VEHICLE_HELP = ("a preset: crh2 (CRH2 motor car), c70 (C70 wagon, loaded), c70-empty (C70 "
                "wagon, empty); an alias: passenger = crh2, freight = c70; or a vehicle TOML file")


def add_vehicle_arg(p: argparse.ArgumentParser, *, default: str | None = "passenger",
                    extra: str = "", required: bool = False) -> None:
    """``--vehicle NAME|FILE`` (resolved by :func:`highfidelity.vehicle.presets.resolve_vehicle`,
    which refuses an unknown name with a hint)."""
    shown = f" (default {default})" if default is not None else ""
    p.add_argument("--vehicle", metavar="NAME|FILE", default=default, required=required,
                   help=f"{extra}{VEHICLE_HELP}{shown}")


def cli_vehicle(spec):
    """:func:`highfidelity.vehicle.presets.resolve_vehicle` for a ``--vehicle`` value: the
    library's one-line refusal (field ``vehicle``, the API's keyword) names the option."""
    from ..vehicle.presets import resolve_vehicle

    try:
        return resolve_vehicle(spec)
    except ParameterError as exc:
        text = str(exc)
        if text.startswith("vehicle: "):
            raise ParameterError("--" + text) from None
        raise


def add_vehicle_args(p: argparse.ArgumentParser) -> None:
    """``--vehicle`` and ``--set NAME=VALUE`` as ``simulate`` and ``predict`` share them."""
    from ..inputs import INPUT_NAMES

    add_vehicle_arg(p)
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="set one of the 7 random inputs within the vehicle's range (unset ones "
                        "at nominal): " + ", ".join(INPUT_NAMES))


def parse_model_args(items) -> tuple[str | None, dict[str, str]]:
    """``--model`` values → (one directory of per-vehicle models or None, {vehicle: DIR}).

    ``VEHICLE=DIR`` where the part before ``=`` is no path (holds no ``/``); at most one
    plain ``DIR``; a vehicle given twice is refused."""
    root, per = None, {}
    for item in items or []:
        name, sep, path = item.partition("=")
        if sep and name and "/" not in name and path:
            if name in per:
                raise ParameterError(f"--model-dir: {name} given twice")
            per[name] = path
        elif root is None:
            root = item
        else:
            raise ParameterError(f"--model-dir: give one DIR of models, or VEHICLE=DIR per vehicle "
                                 f"(got {root!r} and {item!r})")
    return root, per


def add_contact_model_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--contact-model", choices=("profile", "cone"), default="profile",
                   help="profile (default): the vehicle's real wheel profile (LMA / LM) on the "
                        "real rail heads; cone: conical treads, the simplification to compare")
