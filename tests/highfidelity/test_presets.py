"""Vehicles as data (issue 20): the preset files, aliases, vehicle files and the digest."""
from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from highfidelity.params import ParameterError
from highfidelity.vehicle.model import Vehicle
from highfidelity.vehicle.presets import (PRESET_NAMES, VEHICLE_ALIASES, canonical_content,
                                          canonical_name, given_label, preset, preset_file,
                                          resolve_vehicle, vehicle_digest)

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = {"crh2": ROOT / "datasets" / "passenger" / "train" / "manifest.json",
           "c70": ROOT / "datasets" / "freight" / "train" / "manifest.json"}

#: The digests of the presets' definitions: a change to a preset file (or to the canonical
#: layout) changes them, and every model trained for the old definition is then refused.
PINNED_DIGESTS = {
    "crh2": "58f6bf841e7e1c2594be83311d03210b6cac14bea9c81316bcad4db71e6f511e",
    "c70": "510ad8ee73bf43229c9a57d15e0b2881469394c225dc4708ffb879331ff7d28c",
    "c70-empty": "884de3382e9b8036f739cabd676fa75e6bfc85657188f973815d29e5586e1cf7",
}


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_preset_file_and_constructor_agree_and_round_trip(name, tmp_path):
    """One source of truth: the named constructor is the file; to_toml → from_toml is exact."""
    ctor = {"crh2": Vehicle.crh2_motor_car, "c70": Vehicle.c70_loaded,
            "c70-empty": Vehicle.c70_empty}[name]
    v = preset(name)
    assert ctor() == v == Vehicle.from_toml(preset_file(name))
    assert v.name == name
    assert Vehicle.from_toml(v.to_toml(tmp_path / "v.toml")) == v


@pytest.mark.parametrize("name", ["crh2", "c70"])
def test_presets_are_the_definitions_the_shipped_data_were_made_with(name):
    """Reference: the whole vehicle definition each shipped dataset's manifest records
    (written by the constructors in code before the presets became files) equals the
    preset, field by field, bit for bit."""
    if not SHIPPED[name].is_file():
        pytest.skip("the shipped datasets are not in this checkout")
    recorded = json.loads(SHIPPED[name].read_text())["vehicle"]
    want = preset(name).to_dict()
    assert {k: v for k, v in recorded.items() if k != "name"} == \
        {k: v for k, v in want.items() if k != "name"}
    assert json.loads(SHIPPED[name].read_text())["vehicle_sha256"] == vehicle_digest(preset(name))


def test_aliases_resolve_to_their_presets():
    for alias, name in VEHICLE_ALIASES.items():
        assert resolve_vehicle(alias) is preset(name)
    assert resolve_vehicle(preset("c70")) is preset("c70")
    assert resolve_vehicle(preset_file("c70-empty")) == preset("c70-empty")


def test_digest_is_pinned_and_stable():
    """Stability: the same definition gives the same digest in every process (pinned) and
    through a file round trip; the name is a label, not part of it."""
    for name, h in PINNED_DIGESTS.items():
        assert vehicle_digest(preset(name)) == h
    v = preset("c70")
    assert vehicle_digest(v.replace(name="my-c70")) == PINNED_DIGESTS["c70"]
    assert len({vehicle_digest(preset(n)) for n in PRESET_NAMES}) == 3


def test_digest_changes_with_every_field(tmp_path):
    """Sensitivity: a change of any one field but the name changes the digest."""
    v = preset("crh2")
    base = vehicle_digest(v)
    for f in dataclasses.fields(Vehicle):
        if f.name == "name":
            continue
        old = getattr(v, f.name)
        if f.name == "wheel_profile":
            new = "lm"
        elif f.name == "bogie_wheelbase_m":
            new = old * 0.99
        else:
            new = old * 1.01 if old else 1.0
        assert vehicle_digest(v.replace(**{f.name: new})) != base, f.name


def test_csv_profile_enters_by_content_not_path(tmp_path):
    """A wheel profile given as a CSV path: moving the file keeps the digest, editing a
    point changes it; a relative path resolves against the vehicle file's directory."""
    src = Path(__file__).resolve().parents[2] / "highfidelity" / "data" / "wheel_lm.csv"
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    shutil.copy(src, a / "wheel.csv")
    shutil.copy(src, b / "other.csv")
    body = preset_file("c70-empty").read_text().replace('name = "c70-empty"', 'name = "my-wagon"')
    (a / "w.toml").write_text(body.replace('wheel_profile = "lm"', 'wheel_profile = "wheel.csv"'))
    (b / "w.toml").write_text(body.replace('wheel_profile = "lm"', 'wheel_profile = "other.csv"'))
    va, vb = resolve_vehicle(a / "w.toml"), resolve_vehicle(str(b / "w.toml"))
    assert Path(va.wheel_profile) == (a / "wheel.csv").resolve()
    assert vehicle_digest(va) == vehicle_digest(vb)
    assert canonical_content(va)["wheel_profile"]["points"] > 4
    assert vehicle_digest(va) != vehicle_digest(preset("c70-empty"))  # by name vs by content
    lines = (b / "other.csv").read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line and not line.startswith("#"))
    s, h = lines[i].split(",")
    lines[i] = f"{s},{float(h) + 1e-6!r}"
    (b / "other.csv").write_text("\n".join(lines) + "\n")
    assert vehicle_digest(vb) != vehicle_digest(va)


def test_base_preset_and_overrides(tmp_path):
    p = tmp_path / "heavy.toml"
    p.write_text('[vehicle]\nbase = "c70"\nname = "c70-heavy"\ncar_body_mass_kg = 90000.0\n')
    v = resolve_vehicle(p)
    assert v.name == "c70-heavy" and v.car_body_mass_kg == 90000.0
    assert v.replace(car_body_mass_kg=preset("c70").car_body_mass_kg, name="c70") == preset("c70")


@pytest.mark.parametrize("body, fragment", [
    ('name = "x"\n', "missing key(s)"),
    ('base = "c70"\nname = "x"\ncar_body_mass_kg = -5.0\n', "vehicle.car_body_mass_kg: -5 is out of range (0, 200000]"),
    ('base = "c70"\nname = "x"\ncar_body_mas_kg = 5.0\n', "did you mean 'car_body_mass_kg'"),
    ('base = "c7O"\nname = "x"\n', "vehicle.base: 'c7O' is not a preset"),
    ('base = "c70"\nname = "a b"\n', "vehicle.name: 'a b' is not a name"),
    ('base = "c70"\nname = "mix"\n', "reserved"),
    ('base = "c70"\nname = "c70"\ncar_body_mass_kg = 50000.0\n', "is the preset 'c70''s name"),
    ('base = "c70"\nname = "x"\nwheel_profile = "missing.csv"\n', "file not found"),
    ('base = "c70"\nname = "x"\nwheel_radius_m = 2.0\n', "vehicle.wheel_radius_m: 2 is out of range [0.2, 0.7]"),
    ('base = = 1\n', "not valid TOML"),
])
def test_bad_vehicle_file_is_one_line(tmp_path, body, fragment):
    p = tmp_path / "bad.toml"
    p.write_text(body)
    with pytest.raises(ParameterError) as exc:
        resolve_vehicle(p)
    msg = str(exc.value)
    assert fragment in msg and "\n" not in msg, msg


def test_preset_names_and_aliases_in_any_case():
    """The names as the docs write them (CRH2, C70) are the presets; the label is the
    name given in lower case, so that a traffic mix or an output directory is the same
    whichever way it was typed."""
    assert resolve_vehicle("CRH2") is preset("crh2")
    assert resolve_vehicle(" C70-Empty ") is preset("c70-empty")
    assert resolve_vehicle("Freight") is preset("c70")
    assert canonical_name("Passenger") == "crh2" and given_label("Passenger") == "passenger"
    assert given_label("my/wagon.toml") is None and canonical_name("tram") is None
    from reliability.sn import TrafficMix

    mix = TrafficMix.parse("CRH2=640,Freight=1500")
    assert mix.vehicles == ("crh2", "freight")
    with pytest.raises(ParameterError, match="crh2 given twice"):
        TrafficMix.parse("CRH2=640,crh2=10")
    with pytest.raises(ParameterError, match="did you mean 'freight'"):
        resolve_vehicle("Frieght")


def test_unknown_vehicle_names_the_choices():
    with pytest.raises(ParameterError) as exc:
        resolve_vehicle("frieght")
    msg = str(exc.value)
    assert "did you mean 'freight'" in msg and "c70-empty" in msg and "\n" not in msg
    with pytest.raises(ParameterError, match="file not found"):
        resolve_vehicle("no/such/vehicle.toml")


def test_c70_empty_is_the_tare_wagon_on_the_same_running_gear():
    """The empty C70: tare 23.8 t (sourced), the loaded preset's bogies, wheelsets, wheel
    profile and primary pads; softer, less damped secondary (estimates)."""
    e, c = preset("c70-empty"), preset("c70")
    assert e.total_mass_kg == pytest.approx(23800.0)
    assert e.wheel_profile == "lm"
    for f in ("bogie_mass_kg", "wheelset_mass_kg", "bogie_wheelbase_m", "bogie_centre_distance_m",
              "wheel_radius_m", "primary_vertical_stiffness_n_per_m", "nominal_speed_m_per_s"):
        assert getattr(e, f) == getattr(c, f), f
    assert e.secondary_vertical_stiffness_n_per_m < c.secondary_vertical_stiffness_n_per_m
    assert e.secondary_vertical_damping_n_s_per_m < c.secondary_vertical_damping_n_s_per_m
    assert e.car_body_cg_height_m < c.car_body_cg_height_m
