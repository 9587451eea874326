"""A tiny study end to end through ``frog study run``: every stage once, a second run does
nothing, a changed turnout reruns from generate on, and the study's answers (``frog life
--study``, ``frog report --study``, ``frog compare``).

The study is written here: the two shipped presets, 11 training runs + the nominal case
and 4 test runs per vehicle, passages shortened by the solver settings (the leading axle
starts 0.5 m before the point-rail tip and the run lasts 45 ms: the CRH2 crosses the
transfer, the C70 reaches it), one tuning trial, two members, loose tolerances.  The
solver runs on an in-process Dask cluster (one worker thread), so each solver is built
once per process and shared by the stages.

References: the designs (every case exactly once, by id and inputs), the stage graph's
rules stated in :mod:`reliability.study.keys` (which stages a changed input reaches),
and, for ``frog compare``, the ratios recomputed here from the two studies' ``life.json``
files read directly.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from highfidelity.inputs import INPUT_NAMES
from highfidelity.runs.dataset import load_dataset
from highfidelity.runs.design import load_design

from ...cli import frog_json
from ...passages import settings_toml

TINY = """\
[study]
name = "tiny"
[vehicles]
passenger = "passenger"
freight = "freight"
[traffic]
passenger = 640
freight = 1500
[design.train]
n = 11
method = "lhs"
seed = 5
spread = 1.5
[design.test]
n = 4
method = "lhs"
seed = 6
{solver}[surrogate]
trials = 1
ensemble = 2
max_epochs = 60
distill_samples = 512
baselines = false
learning_curve = false
calibration_fraction = 0.3
interval_level = 0.8
[validate]
spot_checks = 2
stress_rel_error_p95 = 1.0
stress_rel_error_max = 1.0
life_log10_error_max = 10.0
[life]
samples = 2000
interval_samples = 1000
[report]
samples = 2000
box_samples = 200
sobol_samples = 16
interval_samples = 500
""".format(solver=settings_toml(table="solver", cycle_floor_mpa=1.0))
VEHICLES = ("passenger", "freight")
ALL_STAGES = sorted([f"{v}/{k}/{s}" for v in VEHICLES for k in ("design", "generate")
                     for s in ("train", "test")]
                    + [f"{v}/{k}" for v in VEHICLES for k in ("train-surrogate", "validate")]
                    + ["life", "report"])



@pytest.fixture(scope="module")
def first(tmp_path_factory, inprocess_scheduler):
    """The study after its first run (and a copy of it, the comparison's a)."""
    d = tmp_path_factory.mktemp("tiny")
    (d / "study.toml").write_text(TINY)
    from reliability.study.runner import run_study

    res = run_study(d / "study.toml", scheduler=inprocess_scheduler, command="frog study run (test)")
    a = tmp_path_factory.mktemp("a") / "tiny"
    shutil.copytree(d, a)
    return d, a, res


def _status(d, capsys) -> dict:
    rc, st = frog_json(["study", "status", str(d), "--json"], capsys)
    assert rc == 0, st
    return st


def _states(st: dict) -> dict[str, str]:
    out = {f"{v}/{s}": d["state"] for v, stages in st["vehicles"].items() for s, d in stages.items()}
    out.update({s: d["state"] for s, d in st["mix"].items()})
    return out


def _every_case_once(dataset_dir: Path, design_file: Path) -> None:
    df, _ = load_design(design_file)
    ds = load_dataset(dataset_dir)
    ids = sorted([int(i) for i in ds.case_ids] + [int(f["case_id"]) for f in ds.failures])
    assert ids == sorted(int(i) for i in df["case_id"])
    by_id = df.set_index("case_id")
    for k, cid in enumerate(ds.case_ids):
        np.testing.assert_array_equal(ds.inputs[k], by_id.loc[cid, list(INPUT_NAMES)].to_numpy(float))


def test_the_first_run_runs_every_stage_once(first, capsys):
    d, _a, res = first
    assert sorted(res["ran"]) == ALL_STAGES
    assert res["passed"] and set(res["validation_passed"]) == set(VEHICLES)
    st = _status(d, capsys)
    assert st["done"] and set(_states(st).values()) == {"done"}
    for v in VEHICLES:
        for split in ("train", "test"):
            _every_case_once(d / "vehicles" / v / split, d / "vehicles" / v / f"{split}_design.parquet")
        assert (d / "vehicles" / v / "model" / "model.json").is_file()
        assert (d / "vehicles" / v / "validate" / "validation.json").is_file()
    life = json.loads((d / "life" / "life.json").read_text())
    assert life["format"] == "frog-fatigue/life/2" and set(life["traffic"]) == set(VEHICLES)
    assert (d / "report" / "report.html").is_file()
    m = json.loads((d / "study.json").read_text())
    assert m["format"] == "frog-fatigue/study/1" and len(m["commands"]) == 1
    assert set(m["inputs"]["vehicles"]) == set(VEHICLES)
    assert all(len(v["vehicle_sha256"]) == 64 for v in m["inputs"]["vehicles"].values())
    assert m["solver_source_sha256"] and m["versions"]["numpy"]
    assert sorted(m["stages"]) == ALL_STAGES
    assert all(len(r["key"]) == 64 and r["output"]["digest"] for r in m["stages"].values())
    # nothing half-made is left: no temporaries, no set-aside directories
    assert not [p for p in d.rglob(".*") if p.is_dir()]


def test_a_second_run_does_nothing(first, inprocess_scheduler, capsys):
    d, _a, _res = first
    model = d / "vehicles" / "freight" / "model" / "weights.safetensors"
    before = (model.stat().st_ino, model.stat().st_mtime_ns)
    manifest = (d / "study.json").read_bytes()
    rc, res = frog_json(["study", "run", str(d / "study.toml"), "--scheduler", inprocess_scheduler, "--json"],
                   capsys)
    assert rc == 0, res
    assert res["ran"] == [] and {s["action"] for s in res["stages"].values()} == {"skipped"}
    assert (model.stat().st_ino, model.stat().st_mtime_ns) == before
    # nothing to do, nothing written: no command recorded, every stage still recorded as ran
    assert (d / "study.json").read_bytes() == manifest


def test_life_study_answers_from_the_studys_models(first, capsys):
    d, _a, _res = first
    life = json.loads((d / "life" / "life.json").read_text())
    rc, got = frog_json(["life", "--study", str(d), "--samples", "2000", "--json"], capsys)
    assert rc == 0, got
    assert got["traffic"] == life["traffic"]
    for lv, lev in life["levels"].items():
        assert got["levels"][lv]["critical_section_m"] == lev["critical_section_m"]
        assert got["levels"][lv]["life_years_quantiles"] == lev["life_years_quantiles"]
    assert {v: m["path"] for v, m in got["models"].items()} == {
        v: str(d / "vehicles" / v / "model") for v in VEHICLES}


def test_report_study_is_the_studys_report(first, tmp_path, capsys):
    d, _a, _res = first
    out = tmp_path / "rep"
    rc, rep = frog_json(["report", "--study", str(d), "--out", str(out), "--samples", "2000", "--json"], capsys)
    assert rc == 0, rep
    assert rep["study"]["name"] == "tiny" and set(rep["vehicles"]) == set(VEHICLES)
    assert rep["validation"]["passed"] and set(rep["validation"]["vehicles"]) == set(VEHICLES)
    assert rep["settings"]["turnout"]["plate_pad_vertical_stiffness_n_per_m"] == 60e6
    assert (out / "report.html").is_file()


def test_a_changed_turnout_value_reruns_from_generate(first, inprocess_scheduler, capsys):
    d, _a, _res = first
    (d / "study.toml").write_text(TINY.replace(
        "[vehicles]", "[turnout]\nplate_pad_vertical_stiffness_n_per_m = 45e6\n[vehicles]"))
    states = _states(_status(d, capsys))
    assert {k: s for k, s in states.items() if k.endswith("/design")} == {f"{v}/design": "done" for v in VEHICLES}
    assert all(s == "stale" for k, s in states.items() if not k.endswith("/design"))
    old = json.loads((d / "study.json").read_text())["stages"]
    rc, res = frog_json(["study", "run", str(d / "study.toml"), "--scheduler", inprocess_scheduler, "--json"],
                   capsys)
    assert rc == 0, res
    assert sorted(res["ran"]) == [s for s in ALL_STAGES if "/design/" not in s]
    m = json.loads((d / "study.json").read_text())
    new = m["stages"]
    for sid in ALL_STAGES:
        assert (new[sid]["key"] == old[sid]["key"]) == ("/design/" in sid), sid
        assert new[sid]["action"] == "ran"
    assert all(new[sid] == old[sid] for sid in ALL_STAGES if "/design/" in sid)  # as made
    assert [c["command"] for c in m["commands"]][-1].startswith("frog study run") and len(m["commands"]) == 2
    for v in VEHICLES:
        _every_case_once(d / "vehicles" / v / "train", d / "vehicles" / v / "train_design.parquet")
        run = json.loads((d / "vehicles" / v / "train" / "run.json").read_text())
        assert run["turnout"]["plate_pad_vertical_stiffness_n_per_m"] == 45e6
    assert _status(d, capsys)["done"]


def _ratio(a, b):
    return None if a is None or b is None else b / a


def test_compare_against_the_two_life_files(first, tmp_path, capsys):
    """``frog compare`` of the study before (a) and after (b) the turnout change: the JSON
    keys of issue 20, each ratio and its interval recomputed from the life files."""
    d, a, _res = first
    if not _status(d, capsys)["done"]:
        pytest.skip("needs test_a_changed_turnout_value_reruns_from_generate first")
    csv = tmp_path / "cmp.csv"
    rc, cmp = frog_json(["compare", str(a), str(d), "--json", "--csv", str(csv), "--out", str(tmp_path / "f")],
                   capsys)
    assert rc == 0, cmp
    assert cmp["format"] == "frog-fatigue/compare/1"
    assert cmp["a"] == str(a) and cmp["b"] == str(d)
    la = json.loads((a / "life" / "life.json").read_text())["levels"]
    lb = json.loads((d / "life" / "life.json").read_text())["levels"]
    assert set(cmp["levels"]) == set(la) == {"99", "99.9", "99.99"}
    for lv, row in cmp["levels"].items():
        for k in ("critical_section_m_a", "critical_section_m_b", "median_life_years_a",
                  "median_life_years_b", "median_life_ratio", "median_life_ratio_interval"):
            assert k in row
        assert row["critical_section_m_a"] == la[lv]["critical_section_m"]
        assert row["critical_section_m_b"] == lb[lv]["critical_section_m"]
        ma, mb = la[lv]["life_years_quantiles"]["p50"], lb[lv]["life_years_quantiles"]["p50"]
        assert row["median_life_years_a"] == ma and row["median_life_years_b"] == mb
        assert row["median_life_ratio"] == pytest.approx(_ratio(ma, mb), rel=1e-12)
        ia = la[lv]["predictive_interval_life_years"]["p50"]
        ib = lb[lv]["predictive_interval_life_years"]["p50"]
        assert row["median_life_ratio_interval"] == pytest.approx([ib[0] / ia[1], ib[1] / ia[0]], rel=1e-12)
        assert row["median_life_ratio_interval"][0] <= row["median_life_ratio"] <= row["median_life_ratio_interval"][1]
    for v in VEHICLES:
        rec = cmp["vehicles"][v]
        for side, study in (("a", a), ("b", d)):
            ds = load_dataset(study / "vehicles" / v / "train")
            k = list(ds.case_ids).index(0)
            assert rec[f"peak_stress_mpa_{side}"] == ds.peak_stress_mpa[k].tolist()
            assert rec[f"peak_wheel_load_factor_{side}"] == ds.diagnostics["peak_wheel_load_factor"][k]
            assert rec[f"max_wheel_flight_ms_{side}"] == ds.diagnostics["max_wheel_flight_ms"][k]
    table = pd.read_csv(csv)
    assert set(table["survival_pct"]) == {99.0, 99.9, 99.99}
    crit = table[table["is_critical_section_b"] & (table["survival_pct"] == 99.0)]
    assert crit["median_life_years_b"].iloc[0] == pytest.approx(lb["99"]["life_years_quantiles"]["p50"], rel=1e-9)
    assert all(Path(p).is_file() for p in cmp["figures"].values())
    # the same comparison as a section of b's report, every number from report.json
    out = tmp_path / "rep"
    rc, rep = frog_json(["report", "--study", str(d), "--compare", str(a), "--out", str(out),
                    "--samples", "2000", "--json"], capsys)
    assert rc == 0, rep
    assert rep["comparison"]["levels"] == cmp["levels"]
    page = (out / "report.html").read_text()
    assert 'data-key="/comparison/levels/99/median_life_ratio"' in page
    assert 'data-figure="compare-life_along_rail"' in page


def test_life_study_refuses_models_of_another_vehicle_definition_or_solver(first, capsys, monkeypatch,
                                                                           tmp_path):
    d, a, _res = first
    # another definition of the freight vehicle: a vehicle file, the C70 with another body
    from highfidelity.vehicle.presets import preset_file

    wagon = a / "wagon.toml"
    wagon.write_text(Path(preset_file("c70")).read_text().replace('name = "c70"', 'name = "heavy-c70"')
                     .replace("car_body_mass_kg = 86600.0", "car_body_mass_kg = 90000.0"))
    (a / "study.toml").write_text(TINY.replace('freight = "freight"\n', 'freight = "wagon.toml"\n', 1))
    rc, err = frog_json(["life", "--study", str(a)], capsys)
    assert rc == 2 and err.count("\n") == 1, err
    assert err.startswith("frog: error: --study") and "another definition of vehicle 'freight'" in err
    (a / "study.toml").write_text(TINY)
    # another solver: the recorded runs name another source digest than this tree's
    import highfidelity

    from reliability.study import keys

    monkeypatch.setattr(highfidelity, "solver_source_digest", lambda: "0" * 64)
    keys._versions.cache_clear()
    try:
        rc, err = frog_json(["life", "--study", str(a)], capsys)
    finally:
        monkeypatch.undo()
        keys._versions.cache_clear()
    assert rc == 2 and err.count("\n") == 1, err
    assert "another solver" in err
