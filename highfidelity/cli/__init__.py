"""The command layer of the solver: ``frog track``, ``static``, ``simulate``, ``geometry``
(:mod:`.solver`), ``design`` (:mod:`.design`) and ``generate`` (:mod:`.generate`), and the
machinery every command of the toolkit shares (:mod:`.program`: the parser, running a
command, progress bars, JSON output).

Only a program imports this package (``frog``: :mod:`reliability.cli`; ``train-surrogate``:
:mod:`surrogate.cli`); it may import any library module, no library module imports it.
"""
from __future__ import annotations

from .program import (DISTRIBUTION, KERNEL_MODULES, PACKAGES, QUIET_LOGGERS, Parser,
                      add_common_options, add_contact_model_arg, add_model_dir_arg,
                      add_solver_run_args, add_turnout_arg, add_vehicle_arg, add_vehicle_args, add_version_option, cli_vehicle,
                      command_line,
                      announce_compilation, foreign_package, integer, json_format,
                      parse_model_args, parse_sets, print_json, progress_bar, quiet_dask,
                      quiet_libraries, run_program, show_progress, uncached_kernel_modules,
                      version_text)

__all__ = ["register", "Parser", "PACKAGES", "DISTRIBUTION", "foreign_package",
           "QUIET_LOGGERS", "quiet_libraries", "quiet_dask", "show_progress", "progress_bar", "run_program",
           "add_common_options", "json_format", "print_json", "parse_sets", "add_vehicle_args",
           "add_vehicle_arg", "parse_model_args", "cli_vehicle", "add_solver_run_args", "add_turnout_arg", "add_contact_model_arg",
           "integer", "version_text", "add_version_option", "add_model_dir_arg", "KERNEL_MODULES",
           "uncached_kernel_modules", "announce_compilation", "command_line"]


def register(sub) -> None:
    """Add the solver's subcommands to ``frog``'s subparsers."""
    from . import design, generate, solver

    solver.register(sub)
    design.register(sub)
    generate.register(sub)
