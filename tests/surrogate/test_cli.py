"""`train-surrogate` and `frog predict` end to end on the analytic oracle's datasets."""
import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from highfidelity.inputs import INPUT_NAMES
from surrogate import cli


def _frog(argv):
    """``frog`` with the surrogate's subcommands registered (as reliability.cli does)."""
    from reliability import cli as rcli

    parser = rcli.build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and "predict" not in action.choices:
            cli.register(action)
    args = parser.parse_args(argv)
    return args.handler(args)


@pytest.fixture(scope="module")
def trained_dir(synthetic_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "model"
    train, test = synthetic_data
    db = out.parent / "study.db"
    rc = cli.main(["--data", str(train.path), "--test", str(test.path), "--out", str(out),
                   "--trials", "2", "--ensemble", "2", "--max-epochs", "60",
                   "--distill-samples", "1024",  # the default 16384 is most of the time
                   "--storage", f"sqlite:///{db}", "--json", "--no-learning-curve"])
    assert rc == 0
    assert db.is_file()
    return out


def test_train_surrogate_json_and_files(trained_dir, capsys):
    report = json.loads((trained_dir / "report.json").read_text())
    for k in ("r2_mean", "r2_min", "rmse_mpa", "critical_section_m", "critical_rel_error_p95",
              "critical_rel_error_max", "train_s", "n_train"):
        assert k in report
    assert set(report["baselines"]) == {"gaussian_process", "polynomial_ridge"}
    for f in ("weights.safetensors", "model.json", "parity.png", "error_along_rail.png"):
        assert (trained_dir / f).stat().st_size > 0
    assert report["tuning"]["storage"].startswith("sqlite:///")


def test_predict_json(trained_dir, capsys):
    capsys.readouterr()
    rc = _frog(["predict", "--vehicle", "freight", "--model", str(trained_dir),
                "--set", "speed_kmh=125", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    n = len(out["sections_m"])
    for k in ("peak_stress_mpa", "peak_stress_low_mpa", "peak_stress_high_mpa",
              "peak_stress_members_min_mpa", "peak_stress_members_max_mpa"):
        assert len(out[k]) == n
    for a, b in (("low", "high"), ("members_min", "members_max")):
        assert all(lo <= p <= hi for lo, p, hi in zip(out[f"peak_stress_{a}_mpa"],
                                                       out["peak_stress_mpa"],
                                                       out[f"peak_stress_{b}_mpa"]))
    assert out["interval_level"] == 0.9
    assert out["critical_section_m"] in out["sections_m"]
    assert out["inputs"]["speed_kmh"] == 125.0 and set(out["inputs"]) == set(INPUT_NAMES)


def test_cli_errors_are_one_line(trained_dir, tmp_path, capsys):
    from highfidelity.params import ParameterError

    rc = cli.main(["--data", str(tmp_path / "none"), "--out", str(tmp_path / "m")])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("train-surrogate: error:") and err.count("\n") == 1
    with pytest.raises(ParameterError, match="did you mean 'speed_kmh'"):
        _frog(["predict", "--vehicle", "freight", "--model", str(trained_dir), "--set", "sped=3"])
    with pytest.raises(ParameterError, match="vehicle"):
        _frog(["predict", "--vehicle", "passenger", "--model", str(trained_dir)])
    with pytest.raises(ParameterError, match="speed_kmh"):
        _frog(["predict", "--vehicle", "freight", "--model", str(trained_dir), "--set", "speed_kmh=-3"])


def test_default_model_dir_is_package_data():
    import surrogate

    from surrogate.shipped import default_model_dir

    d = default_model_dir("freight")
    assert d.parts[-3:] == ("surrogate", "models", "freight")
    assert d.parent.parent == Path(surrogate.__file__).parent  # found via the package, not the cwd
    assert cli.MODELS_ROOT.is_absolute()
    for v in ("passenger", "freight"):  # shipped: the loader's two files
        assert (default_model_dir(v) / "model.json").is_file()
        assert (default_model_dir(v) / "weights.safetensors").is_file()


def test_corrupted_dataset_is_one_line_error(synthetic_data, tmp_path, capsys):
    import shutil

    d = tmp_path / "bad"
    shutil.copytree(synthetic_data[0].path, d)
    p = d / "cases.parquet"
    p.write_bytes(p.read_bytes()[:-100])
    rc = cli.main(["--data", str(d), "--out", str(tmp_path / "m"), "--trials", "0"])
    err = capsys.readouterr().err
    assert rc == 2 and "checksum" in err and err.count("\n") == 1
    assert not (tmp_path / "m").exists()


def test_parser_defaults_equal_the_library_defaults():
    """The CLI repeats the defaults as plain numbers (so building the parser imports
    nothing heavy): they must be the library's."""
    from surrogate.conformal import DEFAULT_CALIBRATION_FRACTION, DEFAULT_LEVEL
    from surrogate.distill import DEFAULT_DISTILL_SAMPLES
    from surrogate.pipeline import DEFAULT_ENSEMBLE, DEFAULT_TRIALS

    assert cli._defaults() == {"trials": DEFAULT_TRIALS, "ensemble": DEFAULT_ENSEMBLE,
                               "calibration_fraction": DEFAULT_CALIBRATION_FRACTION,
                               "interval_level": DEFAULT_LEVEL,
                               "distill_samples": DEFAULT_DISTILL_SAMPLES}


# ---------------------------------------------- issue 23: the box it was trained on --
def _shipped(vehicle):
    from surrogate.model_io import load_model
    from surrogate.shipped import default_model_dir

    return load_model(default_model_dir(vehicle), vehicle=vehicle)


def test_input_box_is_the_training_designs_reach():
    """The box = each input's nominal mean ± the training design's truncation (4 sd, as
    its manifest records), independently recomputed from the nominal moments; never
    narrower than the training runs' own range."""
    from highfidelity.vehicle.case import nominal_moments

    for v in ("passenger", "freight"):
        m = _shipped(v)
        sigma = m.metadata["datasets"]["train"]["design"]["sigma"]
        assert sigma == 4.0
        mean, sd = nominal_moments(v)
        lo, hi = m.input_box
        np.testing.assert_allclose(lo, np.minimum(mean - 4 * sd, m.training_range[0]))
        np.testing.assert_allclose(hi, np.maximum(mean + 4 * sd, m.training_range[1]))
    lo, hi = _shipped("freight").input_box
    assert (lo[0], hi[0]) == pytest.approx((72.0, 168.0))  # C70: 120 km/h ± 4 · 12


def test_predict_outside_the_box_is_refused_in_one_line(capsys):
    from reliability.cli import main

    capsys.readouterr()
    rc = main(["predict", "--vehicle", "freight", "--set", "speed_kmh=40"])
    cap = capsys.readouterr()
    assert rc == 2 and cap.out == ""
    assert cap.err.strip() == ("frog: error: speed_kmh: 40 is outside the box the c70 "
                               "surrogate was trained on [72, 168] (the training design's "
                               "nominal ± 4 sd); the network would extrapolate (give "
                               "--extrapolate to answer anyway)")


def test_predict_extrapolates_only_when_asked_without_numpy_warnings(capsys):
    """With --extrapolate the answer comes with one warning line of ours and no numpy
    RuntimeWarning (pytest turns any warning into an error here; the overflow in exp did)."""
    from reliability.cli import main

    capsys.readouterr()
    rc = main(["predict", "--vehicle", "freight", "--set", "speed_kmh=40", "--extrapolate",
               "--json"])
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert rc == 0 and out["extrapolated"] == ["speed_kmh"]
    assert all(np.isfinite(out["peak_stress_mpa"]))
    assert cap.err.strip().startswith("frog: warning: speed_kmh 40 is outside the box")
    assert "RuntimeWarning" not in cap.err and len(cap.err.strip().splitlines()) == 1


def test_predict_inside_the_box_beyond_the_training_runs_answers(capsys):
    """3.95 sd: inside the design's reach, beyond the training runs' largest speed."""
    from reliability.cli import main

    m = _shipped("freight")
    v = 120.0 + 3.95 * 12.0
    assert v > m.training_range[1][0]
    capsys.readouterr()
    rc = main(["predict", "--vehicle", "freight", "--set", f"speed_kmh={v}", "--json"])
    cap = capsys.readouterr()
    assert rc == 0 and json.loads(cap.out)["extrapolated"] == [] and cap.err == ""


def test_predict_stress_api_has_the_same_rule():
    import surrogate
    from highfidelity.params import ParameterError

    with pytest.raises(ParameterError, match=r"^speed_kmh: 40 is outside the box .*extrapolate=True"):
        surrogate.predict_stress("freight", speed_kmh=[100, 40])
    df = surrogate.predict_stress("freight", speed_kmh=[100, 40], extrapolate=True)
    assert np.isfinite(df["peak_stress_mpa"]).all()
    assert df.groupby("case")["out_of_training_range"].first().tolist() == [False, True]


# ------------------------------------------------------------- walkthrough s12 --
class _StubModel:
    """What :func:`surrogate.prediction.predict_summary` asks of a model, with set answers:
    four sections, their peaks and S_eq (the floor is the omission level, 10 MPa)."""

    def __init__(self, peak, seq, amplitude="peak"):
        from surrogate.targets import TargetSettings

        self.sections_m = np.array([0.0, 0.5, 1.0, 1.5])
        self.target_settings = TargetSettings(amplitude=amplitude)
        self.calibration = None
        self.n_members = 2
        self._y = {"peak_stress_mpa": np.array([peak], float),
                   "equivalent_stress_mpa": np.array([seq], float)}

    def check_inside_box(self, x, *, extrapolate=False, hint=""):
        return []

    def count_out_of_range(self, x):
        return 0

    def predict_interval(self, x, *, warn=True):
        out = {t: {"mean": y, "low": None, "high": None, "members_low": y, "members_high": y,
                   "std": 0 * y} for t, y in self._y.items()}
        return {**out, "level": None}


def test_predict_marks_the_sections_no_cycle_of_which_reaches_the_omission_level():
    """S_eq is floored at the omission level where no cycle reaches it: that floor means
    no damage, not a stress.  Such a section is marked (``no_damaging_cycle``) where the
    network's S_eq is at or below the floor, and — with amplitude "peak", where no cycle
    exceeds the section's peak — where the peak is below the omission level (the network
    answers 10 ± 1 MPa about the floor there: S_eq 10.4 MPa over a 7.8 MPa peak)."""
    from highfidelity.vehicle.case import Case
    from surrogate.prediction import STRESS_COLUMNS, predict_summary, stress_table

    case = Case.nominal("freight")
    peak, seq = [0.09, 7.8, 9.5, 59.1], [10.0, 10.4, 10.0, 83.6]
    out = predict_summary(_StubModel(peak, seq), case)
    assert out["no_damaging_cycle"] == [True, True, True, False]
    assert out["equivalent_stress_mpa"] == seq  # the network's values stay as they are
    # amplitude "range": a cycle's range may exceed the section's peak, so only the floor says it
    out = predict_summary(_StubModel(peak, seq, amplitude="range"), case)
    assert out["no_damaging_cycle"] == [True, False, True, False]
    table = stress_table(out)
    assert list(table.columns) == list(STRESS_COLUMNS)
    assert table.no_damaging_cycle.tolist() == [True, False, True, False]


def test_predict_shows_no_equivalent_stress_where_nothing_reaches_the_omission_level(capsys):
    """The shipped C70 at its nominal inputs: at the point-rail tip (peak 0.08 MPa) the
    S_eq column showed 10.00 MPa, the floor; it shows — and says what that means."""
    from reliability.cli import main

    capsys.readouterr()
    assert main(["predict", "--vehicle", "freight", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    omit = doc["targets"]["omission_level_mpa"]
    assert main(["predict", "--vehicle", "freight"]) == 0
    text = capsys.readouterr().out
    rows = [line.split() for line in text.splitlines() if line[:2] == "  " and line.split()[0][:1].isdigit()]
    assert len(rows) == len(doc["sections_m"])
    for row, p, e, none in zip(rows, doc["peak_stress_mpa"], doc["equivalent_stress_mpa"],
                               doc["no_damaging_cycle"]):
        assert none == (p < omit or e <= omit)
        assert row[-1] == ("—" if none else f"{e:.2f}")
    assert doc["no_damaging_cycle"][0] and doc["peak_stress_mpa"][0] < 1.0
    assert not all(doc["no_damaging_cycle"])
    assert f"—: no cycle reaches the omission level ({omit:g} MPa), no damage" in text
