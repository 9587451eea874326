"""`frog validate`: spot checks of the surrogate against the full solver.

The solver results are computed once per module (3 freight spot checks at the production
settings, on an in-process Dask cluster of one worker thread, through the same run
machinery as ``frog generate``).  The references:

* a *perfect predictor* (the solver's own answers, looked up) must give zero error, full
  coverage and pass;
* the same predictor with every stress shifted by +5 % must fail, with errors that follow
  from the definitions exactly: the relative error at the critical section is 5 %, and
  the life error is ``(k/b) · 0.05 · S_max`` decades (semi-log S–N curve with the Goodman
  factor k = σ_b/(σ_b − σ_t), DESIGN §5);
* the shipped surrogate (when built) must pass on the command line and a copy of it with
  its outputs scaled by 1.05 must fail with exit code 1.
"""
import json
import math
import re

import numpy as np
import pytest

from highfidelity.vehicle.case import nominal_inputs
from highfidelity.inputs import INPUT_NAMES, RANDOM_INPUTS
from highfidelity.params import ParameterError
from reliability.life import default_model_dir
from reliability.sn import LifeSettings
from reliability.validate import (
    TAIL_SIGMA, Tolerances, compare, run_spot_checks, spot_check_cases, summarize, validate,
)

N_SPOT, SEED = 3, 1


class Lookup:
    """The solver's own answers for the cases it ran: a perfect predictor.  Members are the
    answer ×(1 ∓ 1 %), so the interval holds the truth."""

    def __init__(self, ds, factor: float = 1.0):
        self.x = np.asarray(ds.inputs)
        self.y = np.asarray(ds.peak_stress_mpa) * factor
        self.sections_m = np.asarray(ds.sections_m)
        self.metadata = {}
        self.n_members = 2

    def _rows(self, x):
        idx = [int(np.flatnonzero(np.all(self.x == xi, axis=1))[0]) for xi in np.asarray(x)]
        return self.y[idx]

    def predict(self, x, *, warn=True):
        return {"peak_stress_mpa": self._rows(x)}

    def predict_members(self, x, *, warn=True):
        y = self._rows(x)
        return {"peak_stress_mpa": np.stack([0.99 * y, 1.01 * y])}


@pytest.fixture(scope="module")
def runs(tmp_path_factory, inprocess_scheduler):
    """The spot checks' solver runs, on this process's solver (an in-process cluster)."""
    out = tmp_path_factory.mktemp("validate")
    cases = spot_check_cases("freight", N_SPOT, seed=SEED)
    ds, summary = run_spot_checks("freight", cases, out / "runs", scheduler=inprocess_scheduler)
    assert summary is not None and summary["n_ok"] == N_SPOT
    return out, cases, ds


def _cli(argv, capsys):
    """``frog validate`` as the user runs it."""
    from reliability.cli import main

    rc = main(["validate", *argv])
    return rc, capsys.readouterr()


def test_spot_check_scheme_nominal_tails_random():
    """Case 0 is the nominal case, the tail cases have exactly one input at ±3 sd (signs
    alternating), the rest lie inside the ±4 sd support; the same seed gives the same cases."""
    df = spot_check_cases("passenger", 8, seed=3)
    labels = df.attrs["labels"]
    assert labels[0] == "nominal" and labels[4:] == ["random"] * 4
    nom = nominal_inputs("passenger")
    mean = np.array([nom[n] for n in INPUT_NAMES])
    sd = np.array([r.cov for r in RANDOM_INPUTS]) * mean
    z = (df[list(INPUT_NAMES)].to_numpy() - mean) / sd
    np.testing.assert_allclose(z[0], 0.0, atol=1e-12)
    for k, lab in enumerate(labels[1:4], start=1):
        name, tail = lab.split(" ")
        j = INPUT_NAMES.index(name)
        expect = TAIL_SIGMA if k % 2 == 1 else -TAIL_SIGMA
        assert z[k, j] == pytest.approx(expect, abs=1e-9)
        assert tail.startswith("+" if expect > 0 else "−")
    assert len({lab.split(" ")[0] for lab in labels[1:4]}) == 3  # three different inputs
    assert np.all(np.abs(z) <= 4.0 + 1e-9)
    again = spot_check_cases("passenger", 8, seed=3)
    np.testing.assert_array_equal(again[list(INPUT_NAMES)].to_numpy(), df[list(INPUT_NAMES)].to_numpy())
    other = spot_check_cases("passenger", 8, seed=4)
    assert not np.allclose(other[list(INPUT_NAMES)].to_numpy()[1:], df[list(INPUT_NAMES)].to_numpy()[1:])
    assert spot_check_cases("freight", 1, seed=0).attrs["labels"] == ["nominal"]
    with pytest.raises(ParameterError, match="spot-checks"):
        spot_check_cases("freight", 0)


def test_perfect_predictor_passes(runs):
    _, cases, ds = runs
    res = compare(Lookup(ds), ds, labels=cases.attrs["labels"])
    assert res["passed"] and res["spot_checks"] == N_SPOT
    assert res["stress_rel_error_max"] == 0.0 and res["life_log10_error_max"] == 0.0
    assert res["coverage"] == 1.0 and res["coverage_all_sections"] == 1.0
    assert [c["label"] for c in res["cases"]] == cases.attrs["labels"]
    # the nominal freight passage peaks near the frog's load-transfer zone (README: 78 MPa
    # at x = 0.45 m); a loose physical sanity bound, not a golden number
    nominal = res["cases"][0]
    assert 40.0 < nominal["solver_max_peak_mpa"] < 150.0


def test_a_misplaced_critical_section_fails_only_when_it_is_off_there(runs):
    """Issue 23: case 0's surrogate puts its critical section elsewhere.  Raised at the
    solver's second-highest section to 0.5 % above the solver's peak, it is off by 0 at
    the solver's critical section: reported, not failed.  Lowered by 5 % at the solver's
    critical section instead, so that a neighbour becomes its highest, it is off there by
    5 % > the 3 % stress tolerance: one critical-location failure, the verdict fails."""
    _, cases, ds = runs
    s = np.asarray(ds.peak_stress_mpa, dtype=np.float64)
    j = int(s[0].argmax())
    second = int(np.argsort(s[0])[-2])

    moved = Lookup(ds)
    moved.y = moved.y.copy()
    moved.y[0, second] = 1.005 * s[0, j]
    res = compare(moved, ds, labels=cases.attrs["labels"])
    c = res["cases"][0]
    assert c["critical_section_moved"] and not c["critical_location_failed"]
    assert c["surrogate_critical_section_m"] == pytest.approx(float(ds.sections_m[second]))
    assert c["solver_critical_section_m"] == pytest.approx(float(ds.sections_m[j]))
    assert c["error_at_solver_critical_rel"] == 0.0
    assert res["critical_location_failures"] == 0 and res["checks"]["critical_location_failures"]["passed"]

    lowered = Lookup(ds)
    lowered.y = lowered.y.copy()
    lowered.y[0, j] = 0.95 * s[0, j]
    assert lowered.y[0].argmax() != j  # a neighbour is within 5 % of the peak
    res = compare(lowered, ds, labels=cases.attrs["labels"])
    c = res["cases"][0]
    assert c["critical_section_moved"] and c["critical_location_failed"]
    assert c["error_at_solver_critical_rel"] == pytest.approx(-0.05, rel=1e-9)
    assert c["surrogate_at_solver_critical_mpa"] == pytest.approx(0.95 * s[0, j])
    assert res["critical_location_failures"] == 1
    assert not res["checks"]["critical_location_failures"]["passed"] and not res["passed"]
    assert res["stress_rel_error_max"] <= Tolerances().stress_rel_error_max  # only this check fails


def test_shifted_surrogate_fails_with_the_predicted_errors(runs):
    """+5 % everywhere: 5 % at every case's critical section, so the maximum is exactly
    0.05; life error (k/b) 0.05 S_max from the S–N curve; ensemble no longer covers."""
    _, cases, ds = runs
    res = compare(Lookup(ds, factor=1.05), ds, labels=cases.attrs["labels"])
    assert not res["passed"]
    assert res["stress_rel_error_max"] == pytest.approx(0.05, rel=1e-12)
    assert res["stress_rel_error_p95"] > Tolerances().stress_rel_error_p95
    assert not res["checks"]["stress_rel_error_p95"]["passed"]
    st = LifeSettings()
    k_over_b = 1180.0 / (1180.0 - 210e3 * 11.5e-6 * 30.0) / 48.08
    s_max = ds.peak_stress_mpa.max(axis=1)
    for c, s in zip(res["cases"], s_max):
        assert c["life_log10_error"] == pytest.approx(-k_over_b * 0.05 * s, rel=1e-9)
    assert res["life_log10_error_max"] == pytest.approx(k_over_b * 0.05 * s_max.max(), rel=1e-9)
    for lv in st.survival_levels_pct:  # the same at every survival level (common slope b)
        assert res["levels"][f"{lv:g}"]["life_log10_error_max"] == pytest.approx(
            res["life_log10_error_max"], rel=1e-12)
    assert res["coverage"] == 0.0
    # with tolerances loose enough the same errors pass: the verdict follows the tolerances
    loose = Tolerances(stress_rel_error_p95=0.06, stress_rel_error_max=0.06, life_log10_error_max=1.0)
    assert compare(Lookup(ds, factor=1.05), ds, tolerances=loose)["passed"]
    assert not compare(Lookup(ds, factor=1.05), ds,
                       tolerances=loose.replace(coverage_min=0.5))["passed"]


def test_validate_writes_validation_json_and_reuses_the_runs(runs):
    """The library call reuses the module's solver runs (same cases → same run directory,
    no cluster started) and writes validation.json with the keys of the --json answer."""
    out, _, ds = runs
    res = validate("freight", models={"freight": Lookup(ds, factor=1.05)}, spot_checks=N_SPOT,
                   seed=SEED, out=out)
    doc = json.loads((out / "validation.json").read_text())
    for key in ("spot_checks", "stress_rel_error_p95", "stress_rel_error_max",
                "life_log10_error_max", "coverage", "passed"):
        assert key in doc and doc[key] == res[key]
    assert doc["passed"] is False and doc["spot_checks"] == N_SPOT
    assert doc["vehicles"]["freight"]["dataset_sha256"] == ds.checksum
    assert (out / "parity-freight.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    good = summarize({"freight": compare(Lookup(ds), ds)})
    assert good["passed"] and good["coverage"] == 1.0


def test_validation_json_names_its_files_relative_to_its_directory(runs, tmp_path):
    """The figures and the runs directory in validation.json are relative to the file's own
    directory, so they still resolve after the directory is moved (a study writes it in
    ``validate.partial/`` and renames it to ``validate/``)."""
    import shutil

    out, _, ds = runs
    validate("freight", models={"freight": Lookup(ds)}, spot_checks=N_SPOT, seed=SEED, out=out)
    moved = tmp_path / "moved"
    shutil.copytree(out, moved)
    doc = json.loads((moved / "validation.json").read_text())
    assert set(doc["figures"]) == {"parity-freight", "errors-freight"}
    for rel in doc["figures"].values():
        assert not rel.startswith("/") and (moved / rel).read_bytes()[:4] == b"\x89PNG"
    runs_dir = doc["vehicles"]["freight"]["runs_dir"]
    assert not runs_dir.startswith("/") and (moved / runs_dir / "manifest.json").is_file()


def test_invalid_options_are_one_line_errors(runs, capsys):
    out, _, _ = runs
    rc, cap = _cli(["--vehicle", "tram", "--out", str(out)], capsys)
    assert rc == 2 and "tram" in (cap.out + cap.err) and len((cap.out + cap.err).strip().splitlines()) == 1
    with pytest.raises(ParameterError, match="stress_rel_error_max"):
        Tolerances(stress_rel_error_max=-0.1)
    with pytest.raises(ParameterError, match="workers"):
        validate("freight", models={"freight": None}, scheduler="tcp://127.0.0.1:1", workers=2,
                 spot_checks=N_SPOT, seed=SEED, out=out / "other")


SHIPPED = default_model_dir("freight")


@pytest.mark.skipif(not (SHIPPED / "model.json").is_file(),
                    reason="the shipped freight surrogate (surrogate/models/freight) is not built yet")
def test_cli_shipped_surrogate_passes_and_a_shifted_copy_fails(runs, capsys, tmp_path):
    from surrogate.model import SurrogateModel
    from surrogate.model_io import load_model, save_model
    from surrogate.scaling import Scaling

    out, _, _ = runs
    rc, cap = _cli(["--vehicle", "freight", "--spot-checks", str(N_SPOT), "--seed", str(SEED),
                    "--out", str(out), "--json"], capsys)
    doc = json.loads(cap.out)
    assert rc == 0 and doc["passed"], doc["vehicles"]["freight"]["checks"]
    m = load_model(SHIPPED)
    sc = m.scaling
    wrong = SurrogateModel(m.members, m.net_config,
                           Scaling(sc.x_mean, sc.x_scale, 1.05 * sc.y_mean, 1.05 * sc.y_scale),
                           dict(m.metadata), student=m.student)
    x = np.array([[nominal_inputs("freight")[n] for n in INPUT_NAMES]])
    assert math.isclose(float(wrong.predict(x)["peak_stress_mpa"].max()),
                        1.05 * float(m.predict(x)["peak_stress_mpa"].max()), rel_tol=1e-5)
    save_model(wrong, tmp_path / "freight")
    rc, cap = _cli(["--vehicle", "freight", "--model", str(tmp_path), "--spot-checks", str(N_SPOT),
                    "--seed", str(SEED), "--out", str(out)], capsys)
    assert rc == 1 and "FAILED" in cap.out


# ------------------------------------------------------------- walkthrough s12 --
def test_coverage_is_a_check_only_when_one_is_asked_for(runs):
    """By default (coverage_min = 0) the members' coverage is reported, not checked: a
    check against 0 could never fail, and it printed as one ("tolerance >= 0.00 % ok").
    With --coverage-min above 0 it is a check of the verdict and can fail it."""
    _, cases, ds = runs
    shifted = Lookup(ds, factor=1.05)  # its members' min–max never holds the solver
    loose = Tolerances(stress_rel_error_p95=0.06, stress_rel_error_max=0.06, life_log10_error_max=1.0)
    res = compare(shifted, ds, tolerances=loose)
    assert res["coverage"] == 0.0  # still reported
    assert "coverage" not in res["checks"] and res["passed"]
    assert set(res["checks"]) == {"stress_rel_error_p95", "stress_rel_error_max",
                                  "life_log10_error_max", "critical_location_failures"}
    asked = compare(shifted, ds, tolerances=loose.replace(coverage_min=0.5))
    assert asked["checks"]["coverage"] == {"tolerance": 0.5, "rule": ">=", "passed": False}
    assert not asked["passed"]
    assert compare(Lookup(ds), ds, tolerances=loose.replace(coverage_min=0.5))["checks"]["coverage"]["passed"]


@pytest.mark.skipif(not (SHIPPED / "model.json").is_file(),
                    reason="the shipped freight surrogate (surrogate/models/freight) is not built yet")
def test_cli_prints_coverage_as_information_not_as_a_check(runs, capsys):
    out, _, _ = runs
    argv = ["--vehicle", "freight", "--spot-checks", str(N_SPOT), "--seed", str(SEED), "--out", str(out)]
    rc, cap = _cli(argv, capsys)
    assert rc == 0
    lines = cap.out.splitlines()
    check_line = re.compile(r"^  coverage +[\d.]+ % +\(tolerance ")
    assert not any(check_line.match(line) for line in lines), cap.out  # no check line
    assert "tolerance >= 0.00 %" not in cap.out
    [info] = [line for line in lines if line.startswith("  coverage (reported, not part of the verdict): ")]
    assert re.search(rf"the calibrated 90 % interval holds the solver in \d of {N_SPOT} cases at the "
                     rf"critical section, [\d.]+ % over all sections; members' min–max: \d of "
                     rf"{N_SPOT} cases at the critical section", info), info
    rc, cap = _cli([*argv, "--coverage-min", "0.99"], capsys)
    [check] = [line for line in cap.out.splitlines() if check_line.match(line)]
    assert "(tolerance >= 99.00 %)" in check and check.endswith(("ok", "FAIL"))
