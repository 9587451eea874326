"""``--vehicle NAME|FILE`` on every command that takes a vehicle (issue 20), the vehicle's
own input ranges (issue 23 item 6, vehicle side), and the refusal of a model trained for
another vehicle definition — each bad input one line, exit code 2."""
from __future__ import annotations

import json

import pytest

from reliability.cli import main
from surrogate.shipped import default_model_dir


def _err(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "--vehicle", "c70", "--set", "speed_kmh=390"],
     "frog: error: speed_kmh: 390 is out of range [1, 168] for c70 (nominal 120 km/h"),
    (["simulate", "--vehicle", "c70", "--speed-kmh", "390"], "out of range [1, 168] for c70"),
    (["simulate", "--vehicle", "crh2", "--set", "car_body_mass_kg=5000"],
     "car_body_mass_kg: 5000 is out of range [8350, 75150] for crh2"),
    (["predict", "--vehicle", "freight", "--set", "speed_kmh=390"], "out of range [1, 168] for c70"),
    (["simulate", "--vehicle", "frieght"], "did you mean 'freight'"),
    (["geometry", "--vehicle", "frieght"], "did you mean 'freight'"),
    (["static", "--vehicle", "c70-emty"], "did you mean 'c70-empty'"),
    (["design", "--vehicle", "c70-emty", "--n", "4", "--seed", "1", "--out", "x.parquet"],
     "did you mean 'c70-empty'"),
    (["design", "--vehicle", "c70", "--n", "4", "--seed", "1", "--cov", "speed_kmh=2",
      "--out", "x.parquet"], "--cov speed_kmh: 2 is out of range [0, 1]"),
    (["design", "--vehicle", "c70", "--n", "4", "--seed", "1", "--input-truncation-sigma", "9",
      "--out", "x.parquet"], "--input-truncation-sigma: 9 is out of range (0, 8]"),
    (["adapt", "--vehicle", "c70", "--cov", "speed_kmh=0.9", "--out", "a"],
     "--cov speed_kmh: truncated support"),
    (["simulate", "--vehicle", "no/such.toml"], "file not found"),
    (["predict", "--vehicle", "c70-empty"], "c70-empty ships no model"),
    (["life", "--vehicle", "frieght"], "did you mean 'freight'"),
    (["validate", "--vehicle", "frieght"], "did you mean 'freight'"),
])
def test_bad_vehicle_input_is_one_line(argv, fragment, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = _err(capsys)
    assert fragment in err, err
    assert not list(tmp_path.iterdir())  # nothing written


def test_predict_refuses_a_model_of_another_vehicle(capsys):
    assert main(["predict", "--vehicle", "freight", "--model", str(default_model_dir("crh2"))]) == 2
    err = _err(capsys)
    assert "made for vehicle 'crh2'" in err and "asked about 'c70'" in err


def test_predict_takes_a_vehicle_file_of_the_same_definition(tmp_path, capsys):
    """A copy of the C70's file under another name is the same vehicle: the shipped model
    of the C70 answers it (the name is a label, not part of the definition)."""
    from highfidelity.vehicle.presets import preset_file

    f = tmp_path / "mine.toml"
    f.write_text(preset_file("c70").read_text().replace('name = "c70"', 'name = "my-c70"'))
    assert main(["predict", "--vehicle", str(f), "--model", str(default_model_dir("c70")),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["vehicle"] == "my-c70" and out["inputs"]["speed_kmh"] == pytest.approx(120.0)
    assert main(["predict", "--vehicle", "c70", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["peak_stress_mpa"] == out["peak_stress_mpa"]


def test_design_of_a_preset_with_its_own_law(tmp_path, capsys):
    out = tmp_path / "d.parquet"
    assert main(["design", "--vehicle", "c70-empty", "--n", "8", "--seed", "1", "--cov",
                 "car_body_mass_kg=0.02", "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["design"]
    assert d["vehicle"] == "c70-empty" and d["input_law"]["covs"]["car_body_mass_kg"] == 0.02
    assert d["vehicle_definition"]["car_body_mass_kg"] == 16400.0


def test_static_with_the_empty_wagon(capsys):
    """Four wheel loads of the empty C70 at its static wheel load, 23.8 t · g / 8."""
    assert main(["static", "--vehicle", "c70-empty", "--position-m", "1.0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["load_kn"] == pytest.approx(23800 * 9.81 / 8 / 1e3, rel=1e-9)


def test_validate_refuses_a_model_of_another_vehicle(tmp_path):
    from highfidelity.params import ParameterError
    from reliability.validate import validate

    with pytest.raises(ParameterError, match="made for vehicle 'crh2'.*asked about 'c70-empty'"):
        validate("c70-empty", models={"c70-empty": default_model_dir("crh2")}, out=tmp_path,
                 spot_checks=2)
    assert not list(tmp_path.iterdir())


def test_predict_takes_vehicle_equals_dir_as_its_message_says(capsys):
    """``frog predict --vehicle X`` without a model says "give one with --model-dir X=DIR":
    that form is taken (the name before ``=`` the vehicle asked about, as given or as
    its preset), the answer is the plain DIR's; another vehicle's name is refused."""
    d = str(default_model_dir("c70"))
    assert main(["predict", "--vehicle", "freight", "--model-dir", d, "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)["peak_stress_mpa"]
    for name in ("c70", "freight", "C70"):
        assert main(["predict", "--vehicle", "freight", "--model-dir", f"{name}={d}", "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["peak_stress_mpa"] == plain
    assert main(["predict", "--vehicle", "freight", "--model-dir", f"crh2={d}"]) == 2
    assert "predict answers for c70; give DIR or c70=DIR" in _err(capsys)
