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
