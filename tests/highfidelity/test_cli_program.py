"""The command line's shared machinery (:mod:`highfidelity.cli.program`), issue 23: one
integer parser for every count, one error format with its "did you mean" hint, one name for
the model option, ``--version``, human progress units, and the note that a first run
compiles the numba kernels.

The references: Python's own integer arithmetic for the accepted notations; argparse's
option table of each subcommand (the hint must name an option the command has); the
installed distribution's metadata (``importlib.metadata``) for ``--version``; numba's own
cache (an empty ``NUMBA_CACHE_DIR`` must be seen as empty, a compiled kernel as cached).
"""
from __future__ import annotations

import argparse
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from highfidelity.cli.program import integer
from reliability.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
#: ``frog: error: <field>: <what>`` — the field an option (with the value it names, as
#: ``--model-dir DIR``), an input, or COMMAND
ONE_LINE = re.compile(r"^frog: error: (--[a-z][a-z0-9-]*(, --[a-z][a-z0-9-]*)*( \S+)?|COMMAND|[a-z_]+): \S")


def run(argv, capsys):
    capsys.readouterr()
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def assert_one_line(rc, err, *fragments):
    text = err.strip()
    assert rc == 2, (rc, err)
    assert "\n" not in text and "Traceback" not in text, err
    assert ONE_LINE.match(text), text
    for f in fragments:
        assert f in text, (f, text)


def _subparsers(parser):
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            return a.choices
    raise AssertionError("frog has no subcommands")


# ------------------------------------------------------------- 1. integer counts --
@pytest.mark.parametrize("text, value", [
    ("200000", 200_000), ("1e5", 100_000), ("2E6", 2_000_000), ("1.5e3", 1500),
    ("1e9", 10 ** 9), ("+3", 3), ("-5", -5), (" 7 ", 7), ("10000000.0", 10_000_000),
    ("123456789012345678901", 123456789012345678901),  # beyond float precision: exact
])
def test_integer_accepts_integer_valued_notation(text, value):
    got = integer(text)
    assert got == value and type(got) is int


@pytest.mark.parametrize("text", ["2.5", "1.5e3.2", "1e-3", "nan", "inf", "-inf", "", "1e",
                                  "0x10", "five", "1e5000"])
def test_integer_refuses_what_is_not_an_integer(text):
    with pytest.raises(argparse.ArgumentTypeError):
        integer(text)


def test_every_integer_option_uses_the_one_parser():
    """No option of any subcommand parses with a bare ``int`` (which refuses ``1e5``)."""
    parser = build_parser()
    bare = [(name, a.option_strings) for name, p in _subparsers(parser).items()
            for a in p._actions if a.type is int]
    assert not bare, bare
    counted = {(name, o) for name, p in _subparsers(parser).items() for a in p._actions
               if a.type is integer for o in a.option_strings}
    for want in [("life", "--samples"), ("life", "--pf-samples"), ("life", "--seed"),
                 ("report", "--samples"), ("design", "--n"), ("validate", "--spot-checks"),
                 ("validate", "--workers"), ("generate", "--workers"),
                 ("train-surrogate", "--trials"), ("train-surrogate", "--ensemble"),
                 ("train-surrogate", "--distill-samples"), ("train-surrogate", "--max-epochs")]:
        assert want in counted, want


@pytest.mark.parametrize("argv, dest, value", [
    (["life", "--samples", "1e5"], "samples", 100_000),
    (["life", "--target-years", "15", "--pf-samples", "2E4"], "pf_samples", 20_000),
    (["report", "--samples", "1e6"], "samples", 1_000_000),
    (["design", "--vehicle", "freight", "--seed", "1", "--n", "5.12e2", "--out", "d"], "n", 512),
    (["validate", "--spot-checks", "8e0"], "spot_checks", 8),
    (["train-surrogate", "--data", "d", "--out", "o", "--ensemble", "5e0"], "ensemble", 5),
])
def test_scientific_notation_reaches_the_command(argv, dest, value):
    args = build_parser().parse_args(argv)
    assert getattr(args, dest) == value and type(getattr(args, dest)) is int


@pytest.mark.parametrize("argv", [["life", "--samples", "2.5"], ["life", "--samples", "1.5e3.2"],
                                  ["report", "--samples", "1e5.5"], ["validate", "--spot-checks", "x"]])
def test_a_fraction_where_a_count_is_needed_is_one_line(argv, capsys):
    rc, _, err = run(argv, capsys)
    assert_one_line(rc, err, f"{argv[1]}: expected an integer", repr(argv[2]))


def test_a_count_out_of_range_is_still_the_librarys_range(capsys):
    rc, _, err = run(["life", "--samples", "1e10"], capsys)
    assert_one_line(rc, err, "--samples: 1e+10 is out of range [1000, 1e+09]")


# ------------------------------------------------------ 2. one error format --
@pytest.mark.parametrize("argv, fragments", [
    (["simulate", "--vehicle", "frieght"], ("--vehicle: unknown vehicle 'frieght'", "did you mean 'freight'?")),
    (["geometry", "--vehicle", "frieght"], ("--vehicle: unknown vehicle 'frieght'", "did you mean 'freight'?")),
    (["life", "--vehicle", "frieght"], ("--vehicle: unknown vehicle 'frieght'", "did you mean 'freight'?")),
    (["life", "--cycles", "peek"], ("--cycles: unknown value 'peek'", "did you mean 'peak'?")),
    (["simulate", "--contact-model", "profil"], ("--contact-model:", "did you mean 'profile'?")),
    (["life", "--sampels", "10"], ("--sampels: unknown option", "did you mean '--samples'", "frog life --help")),
    (["report", "--sampels=10"], ("--sampels: unknown option", "did you mean '--samples'")),
    (["static", "--postion-m", "1"], ("--postion-m: unknown option", "did you mean '--position-m'?")),
    (["lfie"], ("COMMAND: unknown command 'lfie'", "did you mean 'life'")),
    (["predict", "--set", "speedkmh=3"], ("--set: unknown input 'speedkmh'", "did you mean 'speed_kmh'?")),
    (["simulate", "--speed-kmh", "fast"], ("--speed-kmh: expected a number, got 'fast'",)),
    (["design", "--vehicle", "freight"], ("--seed, --out: required",)),
    (["life", "stray"], ("stray: unexpected argument",)),
])
def test_every_usage_error_is_field_first_with_the_hint(argv, fragments, capsys):
    rc, out, err = run(argv, capsys)
    assert_one_line(rc, err, *fragments)
    assert out == ""


def test_the_hint_names_only_options_the_command_has():
    parser = _subparsers(build_parser())["life"]
    ns = argparse.Namespace(command="life")
    msg = build_parser()._unrecognized(ns, ["--pf-sample", "3"])
    hinted = re.findall(r"'(--[a-z-]+)'", msg)
    assert hinted and all(h in parser._option_string_actions for h in hinted), msg


@pytest.mark.parametrize("command", ["predict", "life", "validate", "report"])
def test_a_missing_model_directory_reads_the_same_everywhere(command, capsys, tmp_path):
    missing = tmp_path / "no-such-models"
    rc, _, err = run([command, "--model-dir", str(missing)], capsys)
    assert_one_line(rc, err, f"--model-dir {missing}: no such model directory")
    assert not (tmp_path / "out").exists()


# --------------------------------------------------- 3. one name: --model-dir --
@pytest.mark.parametrize("command", ["predict", "life", "validate", "report"])
def test_model_dir_option_with_its_alias(command):
    p = _subparsers(build_parser())[command]
    assert p._option_string_actions["--model-dir"] is p._option_string_actions["--model"]
    # predict takes one directory; life, validate and report one per vehicle
    # (repeatable, VEHICLE=DIR or one directory of per-vehicle models: issue 20)
    want = "M" if command == "predict" else ["M"]
    for flag in ("--model-dir", "--model"):
        assert build_parser().parse_args([command, flag, "M"]).model_dir == want
    assert ("--model-dir DIR" if command == "predict" else "--model-dir [VEHICLE=]DIR") \
        in p.format_help()


def test_the_api_keyword_is_the_options_name():
    import reliability
    import surrogate

    for fn in (surrogate.predict_stress, reliability.fatigue_life):
        assert "model_dir" in inspect.signature(fn).parameters


# ----------------------------------------------------------------- 4. version --
@pytest.mark.parametrize("flag", ["--version", "-V"])
def test_version_names_the_distribution_and_the_solver(flag, capsys):
    from highfidelity import __version__, distribution_version, solver_source_digest

    rc, out, err = run([flag], capsys)
    assert rc == 0 and err == ""
    dist = distribution_version()
    assert dist is not None  # the test environment has frog-fatigue installed
    assert out.strip() == (f"frog-fatigue {dist} (distribution); solver {__version__} "
                           f"(highfidelity, source digest {solver_source_digest()[:12]})")


def test_train_surrogate_has_the_same_version_option(capsys):
    from surrogate.cli import main as train_main

    with pytest.raises(SystemExit) as exc:
        train_main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.startswith("frog-fatigue ")


# ------------------------------------------------------ 12. progress in SI units --
def test_progress_bar_counts_samples_in_si_units(monkeypatch):
    import io

    from highfidelity.cli import program

    monkeypatch.setattr(program, "show_progress", lambda args: True)
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    bar = program.progress_bar(argparse.Namespace(), total=10_000_000, desc="life",
                               unit="samples", scale=True)
    meter = bar.format_meter(**{**bar.format_dict, "n": 1_200_000, "elapsed": 1.455,
                                "rate": 824687.59})
    bar.close()
    assert "825k samples/s" in meter and "1.20M/10.0M" in meter, meter
    assert "824687" not in meter


def test_life_help_documents_method_and_seed():
    text = _subparsers(build_parser())["life"].format_help()
    assert re.search(r"--method \{mc,lhs,sobol\}\s+how the samples are drawn", text), text
    assert re.search(r"--seed SEED\s+seed of the samples", text), text


# ------------------------------------------- 5. first run compiles the kernels --
def _python(code: str, cache_dir: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir), "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=600)


def test_an_empty_numba_cache_is_announced_once(tmp_path):
    """With an empty NUMBA_CACHE_DIR (a fresh install) ``frog life``'s kernels are seen as
    uncompiled and the note is one line on stderr; ``--quiet`` keeps it off."""
    code = ("import argparse, sys\n"
            "from highfidelity.cli.program import announce_compilation, uncached_kernel_modules\n"
            "print(uncached_kernel_modules(['reliability.engine', 'reliability.distributions']))\n"
            "print(announce_compilation(argparse.Namespace(quiet=False), 'life'))\n"
            "print(announce_compilation(argparse.Namespace(quiet=True), 'life'))\n")
    r = _python(code, tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["['reliability.engine', 'reliability.distributions']",
                                     "True", "False"]
    assert r.stderr.strip() == "frog: compiling kernels once, ≈ 20 s (numba; cached for later runs)"


def test_a_compiled_kernel_is_seen_as_cached(tmp_path):
    """The same cache directory after one kernel of a module was compiled (the Hermite
    shape functions, which compile in a second): seen as cached by a new process."""
    probe = ("from highfidelity.cli.program import uncached_kernel_modules as u\n"
             "print(u(['highfidelity.track.beam']))\n")
    assert _python(probe, tmp_path).stdout.strip() == "['highfidelity.track.beam']"
    compile_it = "from highfidelity.track.beam import hermite_shape\nhermite_shape(0.5, 0.15)\n"
    assert _python(compile_it, tmp_path).returncode == 0
    assert _python(probe, tmp_path).stdout.strip() == "[]"


def test_every_kernel_module_named_exists():
    """The modules :data:`KERNEL_MODULES` names hold numba kernels that cache."""
    import importlib

    from numba.core.registry import CPUDispatcher

    from highfidelity.cli.program import KERNEL_MODULES

    for command, (modules, seconds) in KERNEL_MODULES.items():
        assert command in _subparsers(build_parser()) and seconds > 0
        for name in modules:
            mod = importlib.import_module(name)
            kernels = [o for o in vars(mod).values() if isinstance(o, CPUDispatcher)]
            assert kernels and all(type(k._cache).__name__ == "FunctionCache" for k in kernels), name


@pytest.mark.slow
def test_frog_life_says_it_compiles_on_its_first_run_only(tmp_path):
    """End to end with an empty cache: the first ``frog life`` says so once, the second
    (same cache) says nothing."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-m", "reliability.cli", "life", "--samples", "1000", "--json"]
    first = subprocess.run(argv, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=900)
    second = subprocess.run(argv, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=900)
    assert first.returncode == 0 and second.returncode == 0, first.stderr[-2000:]
    assert first.stderr.count("compiling kernels once") == 1, first.stderr
    assert "compiling" not in second.stderr, second.stderr


@pytest.mark.parametrize("argv0", ["/home/u/.venv/bin/frog", "frog",
                                   "/work/x/reliability/cli/__main__.py"])
def test_command_line_records_frog_as_typed(monkeypatch, argv0):
    """An artifact records ``frog …`` whether the program ran as the installed script or as
    ``python -m reliability.cli`` (whose argv[0] is a machine's path); arguments are quoted
    as a shell reads them back (shlex)."""
    import shlex

    from highfidelity.cli.program import command_line

    monkeypatch.setattr(sys, "argv", [argv0, "generate", "--out", "a b"])
    assert command_line() == "frog generate --out 'a b'"
    assert shlex.split(command_line())[1:] == ["generate", "--out", "a b"]


def test_command_line_from_python_uses_the_fallback(monkeypatch):
    """Called as ``main([...])`` from Python (sys.argv is another program's), the caller's
    fallback is recorded, or sys.argv as it is."""
    from highfidelity.cli.program import command_line

    monkeypatch.setattr(sys, "argv", ["/usr/bin/pytest", "-q"])
    assert command_line("frog report") == "frog report"
    assert command_line() == "/usr/bin/pytest -q"
