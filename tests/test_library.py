"""Issue 14: the toolkit as a library — the Python API, the README's first Python block,
the example, tables out, one key per number in every JSON output, quiet runs, and the
check that ``surrogate``/``reliability`` are this project's packages."""
from __future__ import annotations

import json
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from highfidelity.inputs import INPUT_NAMES
from highfidelity.params import ParameterError
from reliability.cli import main as frog
from tests.jsoncheck import assert_one_key_per_number, duplicated_values
from tests.passages import settings_toml

ROOT = Path(__file__).resolve().parents[1]


def _json(capsys, argv) -> dict:
    assert frog(argv) == 0
    return json.loads(capsys.readouterr().out)


def _subprocess_env(**extra) -> dict:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env.update(extra)
    return env


# ------------------------------------------------------------------ JSON layouts --
def test_duplicate_finder_finds_the_old_life_layout():
    old = {"life_years": {"p1": 14.0, "p50": 51.2}, "life_years_quantiles": {"p1": 14.0, "p50": 51.2},
           "x": [1.0, 2.0], "y": [None, None], "z": [None, None]}
    assert duplicated_values(old) == [["/life_years", "/life_years_quantiles"]]
    with pytest.raises(AssertionError, match="several keys"):
        assert_one_key_per_number(dict(old, format="f"), "f")


@pytest.mark.parametrize("argv, fmt", [
    (["track", "--json"], "frog-fatigue/track/1"),
    (["static", "--json"], "frog-fatigue/static/1"),
    (["predict", "--vehicle", "freight", "--set", "speed_kmh=110", "--json"], "frog-fatigue/predict/1"),
    (["life", "--samples", "5000", "--target-years", "50", "--json"], "frog-fatigue/life/2"),
])
def test_command_json_has_a_format_and_each_number_once(capsys, argv, fmt):
    out = _json(capsys, argv)
    assert_one_key_per_number(out, fmt)


def test_design_and_simulate_json(capsys, tmp_path):
    out = _json(capsys, ["design", "--vehicle", "freight", "--n", "4", "--seed", "1",
                         "--out", str(tmp_path / "d.parquet"), "--json"])
    assert_one_key_per_number(out, "frog-fatigue/design/1")
    out = _json(capsys, ["simulate", "--vehicle", "freight", "--out", str(tmp_path / "sim"), "--json"])
    assert_one_key_per_number(out, "frog-fatigue/simulate/1")
    assert "speed_kmh" not in out and out["inputs"]["speed_kmh"] == pytest.approx(120.0)
    assert json.loads((tmp_path / "sim" / "summary.json").read_text())["format"] == out["format"]


def test_life_json_has_no_repeated_quantiles(capsys):
    out = _json(capsys, ["life", "--vehicle", "freight", "--samples", "5000", "--json"])
    for d in out["levels"].values():
        assert "life_years" not in d and "life_passages_quantiles_per_section" not in d
        assert "rail_life_years_quantiles" not in d and "rail_life_passages_quantiles" not in d
        assert set(d["life_years_quantiles"]) == {"p0.1", "p1", "p5", "p50"}
    m = out["models"]["freight"]
    assert Path(m["path"]).parts[-3:] == ("surrogate", "models", "freight")
    assert re.fullmatch(r"[0-9a-f]{64}", m["train_dataset_sha256"]) and m["members"] == 5


# ------------------------------------------------------------------------ tables --
@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_life_table_opens_in_pandas_with_the_documented_columns(capsys, tmp_path, suffix):
    import pandas as pd

    from reliability.tables import LIFE_COLUMNS

    path = tmp_path / f"life{suffix}"
    out = _json(capsys, ["life", "--samples", "5000", "--target-years", "50", "--seed", "3",
                         "--csv", str(path), "--json"])
    t = pd.read_csv(path) if suffix == ".csv" else pd.read_parquet(path)
    assert list(t.columns) == list(LIFE_COLUMNS)
    n_sec = len(out["sections_m"])
    assert len(t) == 3 * n_sec and set(t.survival_pct) == {99.0, 99.9, 99.99}
    for lv, d in out["levels"].items():
        rows = t[t.survival_pct == float(lv)]
        np.testing.assert_allclose(rows.section_m, out["sections_m"])
        crit = rows[rows.is_critical_section]
        assert crit.section_m.item() == d["critical_section_m"]
        for q, v in d["life_years_quantiles"].items():
            assert crit[f"life_years_{q}"].item() == pytest.approx(v, rel=1e-12)
        for q, v in d["life_passages_quantiles"].items():
            assert crit[f"life_passages_{q}"].item() == pytest.approx(v, rel=1e-12)
        lo, hi = d["surrogate_interval_life_years"]["p50"]
        assert crit.life_years_p50_low.item() == pytest.approx(lo) and crit.life_years_p50_high.item() == pytest.approx(hi)
        if d["p_fail_critical_section"] is None:  # never observed there: its upper bound
            assert np.isnan(crit.p_fail_target.item())
            assert crit.p_fail_target_upper_bound.item() == pytest.approx(
                d["p_fail_critical_section_upper_bound"], rel=1e-12)
        else:
            assert crit.p_fail_target.item() == pytest.approx(d["p_fail_critical_section"])
        # per section: a probability with its interval, or (no failing sample) a bound
        seen = rows.p_fail_target.notna()
        assert (seen != rows.p_fail_target_upper_bound.notna()).all()
        assert (rows.p_fail_target_ci_low[seen] <= rows.p_fail_target[seen]).all()
        assert (rows.p_fail_target[seen] <= rows.p_fail_target_ci_high[seen]).all()
        bound = 1 - 0.05 ** (1 / out["samples"])  # Clopper–Pearson, no failure in n
        np.testing.assert_allclose(rows.p_fail_target_upper_bound[~seen], bound, rtol=1e-12)
        assert (rows.target_years == 50.0).all()
        finite = np.isfinite(rows.life_years_p50)
        assert (rows.life_years_p1[finite] <= rows.life_years_p50[finite]).all()
        # the critical section has the lowest median life along the rail
        assert crit.life_years_p50.item() == rows.life_years_p50.min()


def test_predict_table_is_the_json_per_section(capsys, tmp_path):
    import pandas as pd

    from surrogate.prediction import STRESS_COLUMNS

    path = tmp_path / "p.csv"
    out = _json(capsys, ["predict", "--vehicle", "passenger", "--set", "speed_kmh=180",
                         "--csv", str(path), "--json"])
    t = pd.read_csv(path)
    assert list(t.columns) == list(STRESS_COLUMNS)
    np.testing.assert_allclose(t.section_m, out["sections_m"])
    for col in STRESS_COLUMNS[2:-1]:
        np.testing.assert_allclose(t[col], out[col])
    assert t.section_m[t.is_critical_section].item() == out["critical_section_m"]


@pytest.mark.parametrize("name, why", [("life.xlsx", ".csv or .parquet"),
                                       ("nodir/life.csv", "does not exist")])
def test_table_path_refused_in_one_line_before_any_work(capsys, tmp_path, name, why):
    for cmd in (["life"], ["predict"]):
        assert frog([*cmd, "--csv", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("frog: error: --csv") and why in err
    assert not list(tmp_path.iterdir())


# --------------------------------------------------------------------------- API --
def test_predict_stress_sweeps_and_matches_frog_predict(capsys):
    import surrogate

    df = surrogate.predict_stress("freight", speed_kmh=[100, 130], friction_coefficient=0.35)
    n_sec = df.section_m.nunique()
    assert len(df) == 2 * n_sec and list(df.columns[:9]) == ["case", *INPUT_NAMES, "section_m"]
    out = _json(capsys, ["predict", "--vehicle", "freight", "--set", "speed_kmh=130",
                         "--set", "friction_coefficient=0.35", "--json"])
    one = df[df.case == 1]
    np.testing.assert_allclose(one.peak_stress_mpa, out["peak_stress_mpa"], atol=5e-4)
    np.testing.assert_allclose(one.peak_stress_low_mpa, out["peak_stress_low_mpa"], atol=5e-4)
    np.testing.assert_allclose(one.peak_stress_members_min_mpa, out["peak_stress_members_min_mpa"],
                               atol=5e-4)
    np.testing.assert_allclose(one.equivalent_stress_high_mpa, out["equivalent_stress_high_mpa"], atol=5e-4)
    assert (one.speed_kmh == 130).all() and not one.out_of_training_range.any()
    # the sections no cycle of which reaches the omission level, as frog predict marks them
    assert one.no_damaging_cycle.tolist() == out["no_damaging_cycle"] and one.no_damaging_cycle.any()
    with pytest.raises(ParameterError, match=r"speed_kmh.*range"):
        surrogate.predict_stress("freight", speed_kmh=[100, -5])
    with pytest.raises(ParameterError, match="same length"):
        surrogate.predict_stress("freight", speed_kmh=[100, 110], car_body_mass_kg=[6e4, 7e4, 8e4])
    with pytest.raises(ParameterError, match="speed_kmh"):
        surrogate.predict_stress("freight", sped_kmh=100)


def test_fatigue_life_is_the_frog_life_table_and_reproducible(capsys, tmp_path):
    import pandas as pd

    import reliability

    a = reliability.fatigue_life("passenger", samples=4000, seed=5, target_years=30)
    b = reliability.fatigue_life("passenger", samples=4000, seed=5, target_years=30)
    pd.testing.assert_frame_equal(a, b)
    assert frog(["life", "--vehicle", "passenger", "--samples", "4000", "--seed", "5",
                 "--target-years", "30", "--csv", str(tmp_path / "l.csv")]) == 0
    capsys.readouterr()
    pd.testing.assert_frame_equal(a, pd.read_csv(tmp_path / "l.csv"), check_exact=False, rtol=1e-12)
    assert a.attrs["summary"]["format"] == "frog-fatigue/life/2"
    c = reliability.fatigue_life("passenger", samples=4000, seed=6)
    assert not np.allclose(a.life_years_p50, c.life_years_p50, equal_nan=True)


def test_simulate_passage_is_frog_simulate(capsys, tmp_path):
    import highfidelity

    r = highfidelity.simulate_passage("passenger", speed_kmh=180)
    out = _json(capsys, ["simulate", "--speed-kmh", "180", "--out", str(tmp_path), "--json"])
    np.testing.assert_allclose(r.sections_m, out["sections_m"], atol=1e-4)
    np.testing.assert_allclose(r.peak_stress_mpa, out["peak_stress_mpa"], atol=1e-3)
    assert r.critical_section_m == out["critical_section_m"]
    assert r.max_peak_stress_mpa == pytest.approx(out["max_peak_stress_mpa"])
    assert r.stress_mpa.shape == (r.time_s.size, r.history_sections_m.size)
    j = int(np.flatnonzero(np.isclose(r.history_sections_m, r.critical_section_m))[0])
    assert r.stress_mpa[:, j].max() <= r.max_peak_stress_mpa + 1e-9  # peaks: every step
    peaks = r.peaks()
    assert list(peaks.columns) == ["section_m", "peak_stress_mpa", "min_stress_mpa"]
    assert np.all(np.diff(peaks.section_m) > 0)
    with pytest.raises(ParameterError, match="speed_kmh"):
        highfidelity.simulate_passage("passenger", speed_kmh=float("nan"))


def test_reference_configuration_from_the_api_and_the_command(capsys, tmp_path):
    """``simulate_passage(..., reference=True)`` and ``frog simulate --reference`` run the
    reference configuration (``SolverSettings.reference()``: Zhai's method at 1e-5 s), the
    same passage; the summary names the configuration and has both wheel-load factors."""
    import highfidelity

    r = highfidelity.simulate_passage("freight", reference=True)
    out = _json(capsys, ["simulate", "--vehicle", "freight", "--reference", "--out",
                         str(tmp_path), "--json"])
    assert out["dt_s"] == r.passage.meta["dt_s"] == 1e-5
    assert out["solver_configuration"] == "reference"
    assert r.passage.meta["settings"]["track_integrator"] == "zhai"
    np.testing.assert_allclose(r.peak_stress_mpa, out["peak_stress_mpa"], atol=1e-3)
    assert 1.0 < out["peak_wheel_load_20hz_factor"] <= out["peak_wheel_load_factor"]
    fast = highfidelity.simulate_passage("freight")
    assert fast.passage.meta["configuration"] == "fast"


def test_importing_the_packages_does_not_load_the_api_modules():
    code = ("import sys, highfidelity, surrogate, reliability; "
            "print([m for m in ('highfidelity.api', 'surrogate.api', 'reliability.api', 'pandas') "
            "if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       env=_subprocess_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def _first_python_block(text: str) -> str:
    m = re.search(r"^## Python API\n(.*?)^## ", text, flags=re.S | re.M)
    assert m, "README has no '## Python API' section"
    block = re.search(r"^```python\n(.*?)^```", m.group(1), flags=re.S | re.M)
    assert block, "the Python API section has no python code block"
    return block.group(1)


def test_readme_python_api_block_runs_as_written_from_another_directory(tmp_path):
    code = _first_python_block((ROOT / "README.md").read_text())
    assert "simulate_passage" in code and "predict_stress" in code and "fatigue_life" in code
    (tmp_path / "block.py").write_text(code)
    r = subprocess.run([sys.executable, "block.py"], capture_output=True, text=True, cwd=tmp_path,
                       env=_subprocess_env(MPLBACKEND="Agg"), timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert re.search(r"\d+\.\d MPa at x = \d\.\d\d m", r.stdout), r.stdout


def test_example_draws_the_life_along_the_rail(tmp_path, capsys):
    import importlib.util

    import reliability

    spec = importlib.util.spec_from_file_location("life_along_rail", ROOT / "examples" / "life_along_rail.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    png = tmp_path / "life.png"
    assert mod.main(["--out", str(png), "--samples", "4000", "--seed", "2"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("survival")]
    t = reliability.fatigue_life(samples=4000, seed=2)
    crit = t[t.is_critical_section]
    assert len(lines) == 3
    for line, (_, row) in zip(lines, crit.iterrows()):
        assert f"x = {row.section_m:.2f} m" in line and f"median life {row.life_years_p50:.3g} years" in line
    # issue 23: the legend hides no curve — it lies right of the axes, outside them
    from highfidelity.plots import pyplot

    fig = mod.plot_life(pyplot(), t, 4000)
    fig.canvas.draw()
    ax = fig.axes[0]
    leg, box = ax.get_legend().get_window_extent(), ax.get_window_extent()
    assert leg.x0 >= box.x1 and leg.x1 <= fig.bbox.x1, (leg, box)
    pyplot().close(fig)


# ----------------------------------------------------------------------- quiet --
def test_quiet_libraries_sets_warning_unless_verbose(monkeypatch):
    from highfidelity.cli import QUIET_LOGGERS, quiet_libraries

    monkeypatch.delenv("DASK_LOGGING__DISTRIBUTED", raising=False)
    saved = {n: logging.getLogger(n).level for n in QUIET_LOGGERS}
    try:
        quiet_libraries(False)
        assert os.environ["DASK_LOGGING__DISTRIBUTED"] == "warning"
        assert all(logging.getLogger(n).level == logging.WARNING for n in QUIET_LOGGERS)
        monkeypatch.delenv("DASK_LOGGING__DISTRIBUTED")
        quiet_libraries(True)
        assert os.environ["DASK_LOGGING__DISTRIBUTED"] == "info"
        assert all(logging.getLogger(n).level == logging.INFO for n in QUIET_LOGGERS)
        monkeypatch.setenv("DASK_LOGGING__DISTRIBUTED", "error")  # the user's choice is kept
        quiet_libraries(False)
        assert os.environ["DASK_LOGGING__DISTRIBUTED"] == "error"
    finally:
        for n, lv in saved.items():
            logging.getLogger(n).setLevel(lv)


def test_progress_off_with_quiet_and_without_a_terminal(monkeypatch):
    import argparse

    from highfidelity.cli import progress_bar, show_progress

    class Tty:
        def isatty(self):
            return True

        def write(self, s):
            return len(s)

        def flush(self):
            pass

    monkeypatch.setattr(sys, "stderr", Tty())
    assert show_progress(argparse.Namespace(quiet=False))
    assert not show_progress(argparse.Namespace(quiet=True))
    assert progress_bar(argparse.Namespace(quiet=True), total=10, desc="x", unit="s").disable
    assert not progress_bar(argparse.Namespace(quiet=False), total=10, desc="x", unit="s").disable
    class Pipe(Tty):
        def isatty(self):
            return False

    monkeypatch.setattr(sys, "stderr", Pipe())
    assert not show_progress(argparse.Namespace(quiet=False))
    assert progress_bar(argparse.Namespace(quiet=False), total=10, desc="x", unit="s").disable


def test_quiet_and_verbose_on_every_subcommand():
    from reliability.cli import build_parser

    p = build_parser()
    for cmd in ("track", "life", "predict", "generate", "validate", "report", "train-surrogate"):
        a = p.parse_args([cmd, "-q", *(["--design", "d", "--out", "o"] if cmd == "generate" else []),
                          *(["--data", "d", "--out", "o"] if cmd == "train-surrogate" else [])])
        assert a.quiet is True and a.verbose is False
    a = p.parse_args(["-v", "life"])
    assert a.verbose is True and a.quiet is False


def test_generate_prints_its_result_and_no_info_lines(tmp_path):
    from highfidelity.runs.design import make_design, save_design

    save_design(make_design("freight", 2, method="lhs", seed=4), tmp_path / "d.parquet")
    (tmp_path / "short.toml").write_text(settings_toml())
    env = _subprocess_env()
    env.pop("DASK_LOGGING__DISTRIBUTED", None)
    r = subprocess.run([sys.executable, "-m", "reliability.cli", "generate", "--design", "d.parquet",
                        "--out", "run", "--workers", "2", "--settings", "short.toml"],
                       capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.startswith("generate: 3 cases of c70") and "dataset: run" in r.stdout
    assert "INFO" not in r.stderr and r.stderr.strip() == "", r.stderr[-2000:]


# ------------------------------------------------------------- foreign packages --
@pytest.mark.parametrize("name", ["surrogate", "reliability"])
def test_frog_refuses_a_foreign_package_of_the_same_name(tmp_path, name):
    fake = tmp_path / "site" / name
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('"""An unrelated project that happens to use the name."""\n')
    code = ("import sys; from highfidelity.cli import foreign_package; "
            "p = foreign_package(); print(p if p else 'ok')")
    env = _subprocess_env(PYTHONPATH=str(tmp_path / "site"))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=tmp_path, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    line = r.stdout.strip()
    assert line.count("\n") == 0 and f"the imported package '{name}'" in line
    assert str(fake) in line and "not frog-fatigue's" in line


def test_frog_main_stops_with_one_line_on_a_foreign_surrogate(tmp_path):
    fake = tmp_path / "site" / "surrogate"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("VERSION = '9.9'\n")
    r = subprocess.run([sys.executable, "-c", "import sys; from reliability.cli import main; "
                        "sys.exit(main(['life']))"], capture_output=True, text=True, cwd=tmp_path,
                       env=_subprocess_env(PYTHONPATH=str(tmp_path / "site")), timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    err = r.stderr.strip()
    assert err.count("\n") == 0 and err.startswith("frog: error: the imported package 'surrogate'")


def test_own_packages_pass_the_check():
    from highfidelity.cli import foreign_package

    assert foreign_package() is None
