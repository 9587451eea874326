"""Bad input on the command line and in config files: one line, exit code 2, no traceback.

Property-based (hypothesis) over ``reliability.cli.main`` — the ``frog`` program — and over
the config loaders.  Every invalid value a strategy draws (wrong type, negative, NaN, ±inf,
out of range, unknown name or key) must give exactly one stderr line that names the field
and, for numbers, the allowed range, and exit code 2.  The reference for "the allowed
range" is the range the field declares (``param(lo=, hi=)`` metadata, the option's help);
the strategies draw values just outside it as well as far away, so a check that is missing
or off by one bound fails.  Only options that are validated before any heavy work are
driven with many examples; the options that need the track model (``static
--position-m`` in range of floats) get a few fixed examples.
"""
from __future__ import annotations

import dataclasses
import math
import string
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from highfidelity.inputs import INPUT_NAMES, RANDOM_INPUTS
from highfidelity.params import ParameterError
from highfidelity.geometry.point_rail import PointRailGeometry
from highfidelity.geometry.turnout import RAIL_NAMES, Turnout
from highfidelity.vehicle.model import Vehicle
from reliability.cli import main
from reliability.sn import LifeSettings

NAN, INF = math.nan, math.inf
HYP = settings(max_examples=25, deadline=None, database=None,
               suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
LETTERS = string.ascii_letters + "_"


# ---------------------------------------------------------------------- helpers --
def run(argv: list[str], capsys) -> tuple[int, str]:
    capsys.readouterr()
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors (type, choices, missing option)
        rc = exc.code
    _, err = capsys.readouterr()
    return rc, err


def assert_one_line_error(rc, err: str, *fragments: str) -> None:
    text = err.strip()
    assert rc == 2, (rc, err)
    assert "Traceback" not in err, err
    assert text and "\n" not in text, err
    for f in fragments:
        assert f in text, (f, text)


def rng_text(lo, hi, lo_open=False, hi_open=False) -> str:
    """The range as the error messages write it (``(0, 1000]``)."""
    a = "-inf" if lo is None else f"{lo:g}"
    b = "inf" if hi is None else f"{hi:g}"
    return f"{'(' if lo_open else '['}{a}, {b}{')' if hi_open else ']'}"


def bad_floats(lo=None, hi=None, lo_open=False, hi_open=False):
    """Non-finite numbers and finite numbers just and far outside [lo, hi]."""
    opts = [st.sampled_from([NAN, INF, -INF])]
    fin = dict(allow_nan=False, allow_infinity=False)
    if lo is not None:
        opts.append(st.floats(max_value=lo, exclude_max=not lo_open, **fin))
    if hi is not None:
        opts.append(st.floats(min_value=hi, exclude_min=not hi_open, **fin))

    def inside(v):
        return (math.isfinite(v) and (lo is None or v > lo or (v == lo and not lo_open))
                and (hi is None or v < hi or (v == hi and not hi_open)))
    return st.one_of(opts).filter(lambda v: not inside(v))  # e.g. -0.0 against [0, …]


def bad_ints(lo=None, hi=None):
    opts = []
    if lo is not None:
        opts.append(st.integers(max_value=lo - 1))
    if hi is not None:
        opts.append(st.integers(min_value=int(hi) + 1))
    return st.one_of(opts)


def words():
    """Non-numeric text: letters only (the only ones float() parses, nan/inf, are invalid too)."""
    return st.text(LETTERS, min_size=1, max_size=12)


def num_arg(x) -> str:
    return repr(float(x)) if isinstance(x, float) else str(x)


# ----------------------------------------------------------------- frog static --
@HYP
@given(x=st.sampled_from([NAN, INF, -INF]))
def test_static_position_non_finite(x, capsys):
    rc, err = run(["static", f"--position-m={num_arg(x)}"], capsys)
    assert_one_line_error(rc, err, "--position-m", "finite")


@pytest.mark.parametrize("x", [-0.5, 1e6])
def test_static_position_off_the_rail(x, capsys):
    """Beyond the point rail's extent in the track model (0 … x_end_m = 32.4 m)."""
    rc, err = run(["static", f"--position-m={x!r}"], capsys)
    assert_one_line_error(rc, err, "--position-m", "[0, 32.4]")


@HYP
@given(v=bad_floats(0.0, 1000.0, lo_open=True))
def test_static_load_kn(v, capsys):
    rc, err = run(["static", f"--load-kn={num_arg(v)}"], capsys)
    assert_one_line_error(rc, err, "--load-kn", "(0, 1000]")


@HYP
@given(name=st.text(min_size=0, max_size=10).filter(lambda s: s not in RAIL_NAMES))
def test_static_rail(name, capsys):
    rc, err = run(["static", f"--rail={name}"], capsys)
    assert_one_line_error(rc, err, "--rail", "point")


# ----------------------------------------------- frog simulate / predict --set --
@HYP
@given(cmd=st.sampled_from(["simulate", "predict"]), r=st.sampled_from(RANDOM_INPUTS),
       veh=st.sampled_from(["passenger", "freight"]), data=st.data())
def test_set_out_of_range(cmd, r, veh, data, capsys):
    """``--set NAME=VALUE`` outside the input's admissible range — the vehicle's own
    (:func:`highfidelity.vehicle.case.vehicle_input_ranges`, inside the input's physical
    range), named with the vehicle in every message whatever the value: checked before
    the solver is built (simulate) or the model is loaded (predict)."""
    from highfidelity.vehicle.case import vehicle_input_ranges
    from highfidelity.vehicle.presets import canonical_name

    lo, hi = vehicle_input_ranges(veh)[r.name]
    v = data.draw(bad_floats(lo, hi))
    rc, err = run([cmd, "--vehicle", veh, f"--set={r.name}={num_arg(v)}"], capsys)
    assert_one_line_error(rc, err, r.name, rng_text(lo, hi), f"for {canonical_name(veh)}")


@HYP
@given(cmd=st.sampled_from(["simulate", "predict"]), name=st.sampled_from(INPUT_NAMES),
       value=words().filter(lambda s: s.lower() not in ("nan", "inf", "infinity")))
def test_set_not_a_number(cmd, name, value, capsys):
    rc, err = run([cmd, f"--set={name}={value}"], capsys)
    assert_one_line_error(rc, err, name, "expected a number")


@HYP
@given(cmd=st.sampled_from(["simulate", "predict"]),
       name=st.text(LETTERS, min_size=1, max_size=30).filter(lambda s: s not in INPUT_NAMES))
def test_set_unknown_name(cmd, name, capsys):
    rc, err = run([cmd, f"--set={name}=1.0"], capsys)
    assert_one_line_error(rc, err, repr(name), "speed_kmh")  # the known names are listed


def test_set_malformed_and_argparse_errors(capsys):
    for argv, frag in [(["simulate", "--set", "speed_kmh"], "NAME=VALUE"),
                       (["simulate", "--speed-kmh", "fast"], "--speed-kmh: expected a number, got 'fast'"),
                       (["simulate", "--vehicle", "tram"], "--vehicle: unknown vehicle 'tram'"),
                       (["life", "--samples", "2.5"], "--samples: expected an integer"),
                       (["life", "--cycles", "miner"], "--cycles: unknown value 'miner'"),
                       (["static", "--no-such-option"], "--no-such-option: unknown option"),
                       (["nosuchcommand"], "COMMAND: unknown command 'nosuchcommand'")]:
        rc, err = run(argv, capsys)
        assert_one_line_error(rc, err, frag)


# ------------------------------------------------------------------- frog life --
@HYP
@given(n=bad_ints(1000, 1e9))
def test_life_samples(n, capsys):
    rc, err = run(["life", f"--samples={n}"], capsys)
    assert_one_line_error(rc, err, "--samples", "[1000, 1e+09]")


@HYP
@given(seed=st.integers(max_value=-1))
def test_life_seed(seed, capsys):
    rc, err = run(["life", f"--seed={seed}"], capsys)
    assert_one_line_error(rc, err, "--seed", "[0, ")


@HYP
@given(veh=st.sampled_from(["passenger", "freight"]),
       v=st.one_of(bad_floats(0.0, None), words().filter(lambda s: s.lower() not in ("nan", "inf", "infinity"))))
def test_life_traffic(veh, v, capsys):
    rc, err = run(["life", f"--traffic={veh}={num_arg(v)},other=1"], capsys)
    assert_one_line_error(rc, err, f"traffic.{veh}", "[0, inf]")


@HYP
@given(text=st.text(LETTERS + ",", min_size=1, max_size=20).filter(lambda s: "=" not in s and s.strip(",")))
def test_life_traffic_malformed(text, capsys):
    rc, err = run(["life", f"--traffic={text}"], capsys)
    assert_one_line_error(rc, err, "traffic")


@HYP
@given(level=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-1000, 1000))
       .filter(lambda v: not any(math.isclose(float(v), a, rel_tol=1e-9) for a in (99.0, 99.9, 99.99))))
def test_life_survival(level, capsys):
    """A survival level must be one of the P–S–N table's (99, 99.9, 99.99 %); refused
    before any surrogate model is loaded."""
    rc, err = run(["life", f"--survival={num_arg(level)}"], capsys)
    assert_one_line_error(rc, err, "survival level", "allowed: 99, 99.9, 99.99")


@HYP
@given(t=bad_floats(0.0, 1e4, lo_open=True))
def test_life_target_years(t, capsys):
    rc, err = run(["life", f"--target-years={num_arg(t)}"], capsys)
    assert_one_line_error(rc, err, "--target-years", "(0, 10000]")


@pytest.mark.parametrize("n", [0, 99, 10 ** 8 + 1])
def test_report_pf_samples(n, capsys, tmp_path):
    """frog report --pf-samples out of [100, 1e8]: one line before any work (no output
    directory is made)."""
    rc, err = run(["report", "--pf-samples", str(n), "--out", str(tmp_path / "rep")], capsys)
    assert_one_line_error(rc, err, "--pf-samples", "out of range [100, 1e+08]")
    assert not (tmp_path / "rep").exists()


@HYP
@given(veh=st.text(LETTERS, min_size=1, max_size=10).filter(
    lambda s: s not in ("passenger", "freight", "mix", "crh2", "c70", "c70-empty")))
def test_life_vehicle(veh, capsys):
    rc, err = run(["life", f"--vehicle={veh}"], capsys)
    assert_one_line_error(rc, err, "--vehicle", "mix or one vehicle of the traffic (passenger, freight)")


# ----------------------------------------------------------------- frog design --
DESIGN_OPTIONS = {
    "--n": (bad_ints(1, 1_000_000), "design.n", "[1, 1e+06]"),
    "--seed": (st.integers(max_value=-1), "seed", "non-negative"),
    "--sigma": (bad_floats(0.0, 4.0, lo_open=True), "design.sigma", "(0, 4]"),
    "--spread": (bad_floats(1.0, 4.0), "design.spread", "[1, 4]"),
    "--method": (st.text(LETTERS, min_size=1, max_size=8).filter(lambda s: s not in ("sobol", "lhs")),
                 "design.method", "sobol, lhs"),
    "--vehicle": (st.text(LETTERS, min_size=1, max_size=8).filter(
        lambda s: s not in ("passenger", "freight", "crh2", "c70", "c70-empty")),
        "vehicle", "a preset (crh2, c70, c70-empty), an alias (passenger = crh2, freight = c70)"),
}


@HYP
@given(data=st.data(), option=st.sampled_from(sorted(DESIGN_OPTIONS)))
def test_design_options(data, option, capsys, tmp_path):
    strategy, field, allowed = DESIGN_OPTIONS[option]
    value = data.draw(strategy)
    out = tmp_path / "d.parquet"
    argv = {"--vehicle": "freight", "--seed": "1", "--n": "4", "--out": str(out)}
    argv[option] = num_arg(value)
    rc, err = run(["design", *[f"{k}={v}" for k, v in argv.items()]], capsys)
    assert_one_line_error(rc, err, field, allowed)
    assert not out.exists()  # nothing written


# --------------------------------------------------------------- frog generate --
@HYP
@given(data=st.data(), option=st.sampled_from(["--workers", "--cycle-floor-mpa"]))
def test_generate_options(data, option, capsys, tmp_path):
    """Refused before the design is read or the run directory is created."""
    value = data.draw(bad_ints(1, 4096) if option == "--workers" else bad_floats(0.0, 10.0))
    out = tmp_path / "run"
    rc, err = run(["generate", "--design", str(tmp_path / "none.parquet"), "--out", str(out),
                   f"{option}={num_arg(value)}"], capsys)
    field, allowed = ("workers", "[1, 4096]") if option == "--workers" else ("cycle_floor_mpa", "[0, 10]")
    assert_one_line_error(rc, err, field, allowed)
    assert not out.exists()


# --------------------------------------------------------- frog train-surrogate --
TRAIN_OPTIONS = {
    "--trials": (bad_ints(0, 10_000), "--trials", "[0, 10000]"),
    "--ensemble": (bad_ints(1, 64), "--ensemble", "[1, 64]"),
    "--seed": (st.integers(max_value=-1), "--seed", "[0, "),
    "--max-epochs": (st.integers(max_value=0), "train.max_epochs", "[1, inf]"),
    "--sn-b-mpa": (bad_floats(0.0, None, lo_open=True), "targets.sn_b_mpa", "(0, inf]"),
    "--goodman-factor": (bad_floats(0.0, None, lo_open=True), "targets.goodman_factor", "(0, inf]"),
    "--omission-level-mpa": (bad_floats(0.0, None), "targets.omission_level_mpa", "[0, inf]"),
    "--calibration-fraction": (bad_floats(0.0, 0.5), "--calibration-fraction", "[0, 0.5]"),
    "--interval-level": (bad_floats(0.5, 0.999), "--interval-level", "[0.5, 0.999]"),
    "--distill-samples": (bad_ints(0, 10_000_000), "--distill-samples", "[0, 1e+07]"),
}


@HYP
@given(data=st.data(), option=st.sampled_from(sorted(TRAIN_OPTIONS)))
def test_train_surrogate_options(data, option, capsys, tmp_path):
    """Refused before the dataset is read (``--data`` does not even exist here)."""
    strategy, field, allowed = TRAIN_OPTIONS[option]
    value = data.draw(strategy)
    rc, err = run(["train-surrogate", "--data", str(tmp_path / "nodata"), "--out", str(tmp_path / "m"),
                   f"{option}={num_arg(value)}"], capsys)
    assert_one_line_error(rc, err, field, allowed)
    assert not (tmp_path / "m").exists()


def test_train_surrogate_program_same_errors(capsys, tmp_path):
    """The stand-alone ``train-surrogate`` program prints the same one-line errors."""
    from surrogate.cli import main as train_main

    capsys.readouterr()
    rc = train_main(["--data", str(tmp_path / "x"), "--out", str(tmp_path / "m"), "--ensemble=0"])
    err = capsys.readouterr().err
    assert_one_line_error(rc, err, "train-surrogate: error: --ensemble", "[1, 64]")


# ============================================================== config loaders ==
def _range_fields(cls):
    return [f for f in dataclasses.fields(cls) if "range" in f.metadata]


def _bad_value_for(field):
    lo, hi, lo_open, hi_open = field.metadata["range"]
    opts = [bad_floats(lo, hi, lo_open, hi_open),
            words(),
            st.sampled_from([None, True, False, [], [1.0], {"a": 1}])]
    if field.metadata["integer"]:
        inside = st.floats(min_value=-1e6 if lo is None else lo, max_value=1e6 if hi is None else hi,
                           allow_nan=False).filter(lambda v: not v.is_integer())
        opts.append(inside)  # a fraction where an integer count is needed
    return st.one_of(opts)


PARAM_CLASSES = [Turnout, Vehicle, LifeSettings]
#: a Vehicle has no defaults (its presets are files): bad values are set on a preset
_BASES = {Vehicle: Vehicle.c70_loaded()}


@HYP
@given(data=st.data(), cls=st.sampled_from(PARAM_CLASSES))
def test_params_bad_number_names_field_and_range(data, cls):
    field = data.draw(st.sampled_from(_range_fields(cls)))
    value = data.draw(_bad_value_for(field))
    with pytest.raises(ParameterError) as exc:
        cls.from_dict({field.name: value}, base=_BASES.get(cls))
    msg = str(exc.value)
    lo, hi, lo_open, hi_open = field.metadata["range"]
    assert "\n" not in msg and f"{cls.section_name}.{field.name}" in msg
    assert rng_text(lo, hi, lo_open, hi_open) in msg, msg


@HYP
@given(cls=st.sampled_from(PARAM_CLASSES), key=st.text(min_size=1, max_size=20))
def test_params_unknown_key(cls, key):
    if key in cls.field_names():
        return
    with pytest.raises(ParameterError) as exc:
        cls.from_dict({key: 1.0})
    msg = str(exc.value)
    assert "\n" not in msg and f"{cls.section_name}: unknown key {key!r}" in msg


NON_RANGE_BAD = {
    (Turnout, "jacking_block_x_m"): [5.0, "abc", [NAN], [-1.0], [1e6], [[1.0]]],
    (Turnout, "heel_block_x_m"): [None, [INF], ["x"]],
    (Turnout, "point_geometry_path"): [5, ["a"]],
    (Vehicle, "name"): ["", 5, None],
    (LifeSettings, "survival_levels_pct"): ["123", 99.0, [99.0, 99.9, 100.0], [NAN, 99.9, 99.99], [99.0, 99.0, 99.9]],
    (LifeSettings, "sn_a_mpa"): [1.0, [1.0, 2.0], [-1.0, 2.0, 3.0]],
    (LifeSettings, "cycle_definition"): ["miner", 3, None],
    (LifeSettings, "amplitude"): ["rms", 1.5],
}


@pytest.mark.parametrize("cls_field", sorted(NON_RANGE_BAD, key=lambda k: (k[0].__name__, k[1])),
                         ids=lambda k: f"{k[0].__name__}.{k[1]}")
def test_params_bad_tables_and_names(cls_field):
    cls, name = cls_field
    for value in NON_RANGE_BAD[cls_field]:
        with pytest.raises(ParameterError) as exc:
            cls.from_dict({name: value}, base=_BASES.get(cls))
        msg = str(exc.value)
        assert "\n" not in msg and name in msg, (value, msg)


def _toml_value(v):
    return v if v is not None else "None"  # TOML has no null; the string is as invalid


@HYP
@given(data=st.data())
def test_turnout_toml_through_frog_track(data, capsys, tmp_path_factory):
    """``frog track --turnout FILE`` with one bad key: refused before the model is built."""
    field = data.draw(st.sampled_from(_range_fields(Turnout)))
    value = data.draw(_bad_value_for(field).filter(lambda v: v != {}))
    path = tmp_path_factory.mktemp("t") / "turnout.toml"
    path.write_text(tomli_w.dumps({"turnout": {field.name: _toml_value(value)}}))
    rc, err = run(["track", "--turnout", str(path)], capsys)
    lo, hi, lo_open, hi_open = field.metadata["range"]
    assert_one_line_error(rc, err, f"turnout.{field.name}", rng_text(lo, hi, lo_open, hi_open))


@HYP
@given(data=st.data())
def test_life_settings_toml_through_frog_life(data, capsys, tmp_path_factory):
    field = data.draw(st.sampled_from(_range_fields(LifeSettings)))
    value = data.draw(_bad_value_for(field).filter(lambda v: v != {}))
    path = tmp_path_factory.mktemp("l") / "life.toml"
    path.write_text(tomli_w.dumps({"life": {field.name: _toml_value(value)}}))
    rc, err = run(["life", "--life-settings", str(path)], capsys)
    lo, hi, lo_open, hi_open = field.metadata["range"]
    assert_one_line_error(rc, err, f"life.{field.name}", rng_text(lo, hi, lo_open, hi_open))


#: SolverSettings: the ranges its validation documents (simulate.SolverSettings)
SOLVER_RANGES = {
    "lead_start_m": (-500.0, 0.0, False, False, False),
    "trail_end_m": (0.0, 500.0, False, False, False),
    "dt_s": (1e-7, 1e-3, False, False, False),
    "max_dt_s": (1e-7, 1e-3, False, False, False),
    "dt_stability_fraction": (0.0, 1.0, True, False, False),
    "rotary_inertia_scale": (1.0, 100.0, False, False, False),
    "record_dt_s": (1e-6, 1e-2, False, False, False),
    "tangential_every": (1, 1000, False, False, True),
    "fastsim_nx": (1, 1000, False, False, True),
    "fastsim_ny": (1, 1000, False, False, True),
    "history_length_m": (0.0, 500.0, True, False, False),
    "max_lost_contact_s": (0.0, 10.0, False, False, False),
    "duration_s": (0.0, 10.0, True, False, False),
}


def test_solver_ranges_cover_every_setting():
    """Every numeric setting has its range here; the word-valued settings (contact_model,
    track_integrator) and the switches (tie_heel_bolts, all_peaks_every_step) are checked
    by name; contact_model is refused with the allowed names."""
    from highfidelity.params import ParameterError
    from highfidelity.solver.runner import CONTACT_MODELS, SolverSettings

    assert set(SOLVER_RANGES) == {f.name for f in dataclasses.fields(SolverSettings)} - {
        "contact_model", "track_integrator", "tie_heel_bolts", "all_peaks_every_step"}
    with pytest.raises(ParameterError, match="settings.contact_model: 'profil' is not one of") as exc:
        SolverSettings(contact_model="profil")
    assert all(m in str(exc.value) for m in CONTACT_MODELS) and "\n" not in str(exc.value)


@HYP
@given(data=st.data(), name=st.sampled_from(sorted(SOLVER_RANGES)))
def test_solver_settings_toml_through_frog_generate(data, name, capsys, tmp_path_factory):
    """``frog generate --settings FILE``: refused before the design is read."""
    lo, hi, lo_open, hi_open, integer = SOLVER_RANGES[name]
    value = data.draw(st.one_of(bad_floats(lo, hi, lo_open, hi_open), words(),
                                st.sampled_from([True, [1.0]])))
    d = tmp_path_factory.mktemp("s")
    (d / "s.toml").write_text(tomli_w.dumps({"settings": {name: value}}))
    rc, err = run(["generate", "--design", str(d / "none.parquet"), "--out", str(d / "out"),
                   "--settings", str(d / "s.toml")], capsys)
    assert_one_line_error(rc, err, f"settings.{name}", rng_text(lo, hi, lo_open, hi_open))
    assert not (d / "out").exists()


def test_unreadable_config_files(capsys, tmp_path):
    """A directory, a binary file, a non-table and a TOML syntax error."""
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00garbage")
    (tmp_path / "syntax.toml").write_text("[turnout\nx = ")
    (tmp_path / "scalar.toml").write_text("settings = 5\n")
    for argv, frag in [(["track", "--turnout", str(tmp_path)], "cannot be read"),
                       (["track", "--turnout", str(tmp_path / "bin.toml")], "cannot be read"),
                       (["track", "--turnout", str(tmp_path / "syntax.toml")], "not valid TOML"),
                       (["life", "--life-settings", str(tmp_path / "nope.toml")], "file not found"),
                       (["generate", "--design", "x", "--out", str(tmp_path / "o"),
                         "--settings", str(tmp_path / "scalar.toml")], "expected a table"),
                       (["generate", "--design", "x", "--out", str(tmp_path / "o"),
                         "--settings", str(tmp_path)], "cannot be read")]:
        rc, err = run(argv, capsys)
        assert_one_line_error(rc, err, frag)


def test_huge_integer_in_toml_is_a_range_error(tmp_path):
    """TOML integers have no size limit in Python; one beyond float range is out of range,
    not an OverflowError."""
    p = tmp_path / "t.toml"
    p.write_text("[turnout]\ndensity_kg_m3 = 1" + "0" * 400 + "\nelements_per_span = 1" + "0" * 400 + "\n")
    with pytest.raises(ParameterError, match=r"turnout\.density_kg_m3: .*\[1000, 20000\]"):
        Turnout.from_toml(p)
    p.write_text("[turnout]\nelements_per_span = 1" + "0" * 400 + "\n")
    with pytest.raises(ParameterError, match=r"turnout\.elements_per_span: ~1e400 is out of range \[1, 16\]"):
        Turnout.from_toml(p)


# ------------------------------------------------------------ point-rail files --
_GEOM = PointRailGeometry.from_file().to_dict()
_SCALARS = [k for k, v in _GEOM["point_rail"].items() if isinstance(v, float)]
_TABLES = sorted(_GEOM["point_rail"]["stations"])


def _write_geometry(path: Path, edit) -> Path:
    import copy

    d = copy.deepcopy(_GEOM)
    edit(d["point_rail"])
    path.write_text(tomli_w.dumps(d))
    return path


@HYP
@given(data=st.data())
def test_point_rail_file_bad_station_value(data, tmp_path_factory):
    """One station value made NaN, ±inf, a string, or negative where the table must be
    positive: refused naming the table and the station index."""
    table = data.draw(st.sampled_from(_TABLES))
    n = len(_GEOM["point_rail"]["stations"][table])
    i = data.draw(st.integers(0, n - 1))
    positive = table in ("top_width_m", "top_crown_radius_m", "head_width_m", "foot_width_m")
    value = data.draw(st.one_of(st.sampled_from([NAN, INF, -INF]),
                                st.floats(max_value=0.0 if positive else -1e-9, allow_nan=False,
                                          allow_infinity=False) if table != "x_m" else st.just(NAN),
                                words()))

    def edit(pr):
        pr["stations"][table][i] = value

    path = _write_geometry(tmp_path_factory.mktemp("g") / "g.toml", edit)
    with pytest.raises(ParameterError) as exc:
        PointRailGeometry.from_file(path)
    msg = str(exc.value)
    assert "\n" not in msg and str(path) in msg and f"point_rail.{table}" in msg, msg


@HYP
@given(data=st.data())
def test_point_rail_file_bad_scalar_or_key(data, tmp_path_factory):
    kind = data.draw(st.sampled_from(["scalar", "unknown", "missing", "lengths"]))
    if kind == "scalar":
        key = data.draw(st.sampled_from(_SCALARS))
        value = data.draw(st.one_of(st.sampled_from([NAN, INF, -INF, -1.0, 0.0]), words()))
        if key in ("tip_offset_m", "wing_top_inset_m") and value == 0.0:
            value = -1.0  # 0 is a valid offset (and a valid inset: the wing top on its face)

        def edit(pr):
            pr[key] = value
        frag = f"point_rail.{key}"
    elif kind == "unknown":
        key = data.draw(st.text(LETTERS, min_size=1, max_size=12).filter(
            lambda s: s not in _GEOM["point_rail"]))

        def edit(pr):
            pr[key] = 1.0
        frag = f"unknown key {key!r}"
    elif kind == "missing":
        key = data.draw(st.sampled_from(_TABLES))

        def edit(pr):
            del pr["stations"][key]
        frag = f"missing key {key!r}"
    else:
        key = data.draw(st.sampled_from(_TABLES[1:]))

        def edit(pr):
            pr["stations"][key] = pr["stations"][key][:-1]
        frag = f"point_rail."
    path = _write_geometry(tmp_path_factory.mktemp("g") / "g.toml", edit)
    with pytest.raises(ParameterError) as exc:
        PointRailGeometry.from_file(path)
    msg = str(exc.value)
    assert "\n" not in msg and frag in msg, msg


# ------------------------------------------------------------------ output paths --
@pytest.mark.parametrize("argv", [
    ["simulate", "--vehicle", "freight", "--out", "{file}"],
    ["simulate", "--vehicle", "freight", "--out", "{file}/below"],
    ["static", "--rail", "plain", "--position-m", "-8", "--out", "{file}"],
    ["geometry", "--vehicle", "freight", "--out", "{file}"],
    ["design", "--vehicle", "freight", "--n", "4", "--seed", "1", "--out", "{file}/d.parquet"],
    ["design", "--vehicle", "freight", "--n", "4", "--seed", "1", "--out", "{dir}"],
    ["design", "--vehicle", "freight", "--n", "4", "--seed", "1", "--out", "{dir}/d.csv"],
    ["validate", "--spot-checks", "1", "--out", "{file}"],
    ["report", "--samples", "1000", "--out", "{file}"],
    ["life", "--samples", "1000", "--csv", "{file}/life.csv"],
])
def test_an_output_path_that_cannot_be_used_is_one_line(argv, capsys, tmp_path):
    """An ``--out`` that is a file, lies below one or is a directory where a file is
    written: one line naming the option and the path, exit code 2, nothing written (the
    checks run before the work; the reference is the file system's own state)."""
    f = tmp_path / "afile"
    f.write_text("not a directory")
    argv = [a.format(file=f, dir=tmp_path) for a in argv]
    before = sorted(p.name for p in tmp_path.iterdir())
    rc, err = run(argv, capsys)
    assert_one_line_error(rc, err, argv[-2], str(tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == before and f.read_text() == "not a directory"


def test_a_file_system_error_is_one_line_exit_1(capsys, tmp_path, monkeypatch):
    """An OSError in a command (here: the report's writer refused by the system) gives
    one line naming the file, exit code 1 (not bad input), no traceback."""
    import reliability.report as report

    def refuse(*_a, **_k):
        raise PermissionError(13, "Permission denied", str(tmp_path / "report.html"))

    monkeypatch.setattr(report, "output_directory", refuse)
    rc, err = run(["report", "--samples", "1000", "--out", str(tmp_path)], capsys)
    assert rc == 1 and "Traceback" not in err and err.strip().count("\n") == 0, err
    assert "report.html: Permission denied" in err


def test_an_input_set_twice_is_refused(capsys):
    """``--set speed_kmh=130 --set speed_kmh=140`` would keep the last value silently."""
    for cmd in ("simulate", "predict"):
        rc, err = run([cmd, "--set", "speed_kmh=130", "--set", "speed_kmh=140"], capsys)
        assert_one_line_error(rc, err, "--set: speed_kmh given twice")


@pytest.mark.parametrize("argv, fragment", [
    (["--initial", "4"], "--initial: 4 is out of range [8, 100000]"),
    (["--check-initial", "2"], "--check-initial: 2 check runs cannot calibrate"),
    (["--batch", "64", "--candidates", "10"], "--candidates: 10 candidates cannot give"),
])
def test_adapt_names_its_options(argv, fragment, capsys, tmp_path):
    """``frog adapt``'s settings are refused under the options' names (the library's
    ``adaptive.KEY`` is for a Python caller), before anything is written."""
    out = tmp_path / "a"
    rc, err = run(["adapt", "--vehicle", "freight", "--out", str(out), *argv], capsys)
    assert_one_line_error(rc, err, fragment)
    assert not out.exists()
