"""``frog adapt`` on vehicles as data: a vehicle file with its own input law, every design,
dataset and model it writes carrying the vehicle's identity and that law, and its final
model serving ``frog life`` / ``validate`` like a train-surrogate model — and refused,
in one line, for another vehicle definition.

A vehicle file: the C70 preset renamed ``heavy-c70`` with a heavier car body (90 t), its
speed at CoV 0.05 and the inputs truncated at ±3.5 σ.  One round (8 Sobol' points + the
nominal case + 9 check runs; the budget of 18 stops it there) of shortened passages (the
leading axle from 0.5 m before the point-rail tip, 45 ms, as the study tests) on an
in-process Dask cluster, the final model untuned with two members.

References: the vehicle's digest (:func:`highfidelity.vehicle.presets.vehicle_digest` of
the file's definition) and the law (:class:`highfidelity.inputs.InputLaw` of the options)
as ``frog design`` records them; the law's support (no input outside mean ± 3.5 sd, the
speed within ± 17.5 %, which the default law's ± 40 % would not keep); the refusal text of
:func:`highfidelity.vehicle.presets.check_vehicle_identity`.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from highfidelity.inputs import INPUT_NAMES, InputLaw
from highfidelity.runs.dataset import load_dataset
from highfidelity.runs.design import load_design
from highfidelity.vehicle.presets import preset_file, resolve_vehicle, vehicle_digest
from reliability.cli import main

from ..cli import frog_json
from ..passages import SHORT, settings_toml

# The whole module runs the solver and trains in rounds (minutes on two cores): the slow
# tier (make test-slow) keeps it; tests/surrogate/test_adaptive.py keeps the adaptive
# driver's stopping rules and its kill -9 resume in the default tier.
pytestmark = pytest.mark.slow

ROUNDS = ["--initial", "8", "--check-initial", "9", "--budget", "18", "--batch", "4", "--check", "2",
          "--candidates", "64", "--ensemble", "2", "--trials", "0", "--median-life-halfwidth", "0",
          "--check-error", "0"]



@pytest.fixture(scope="module")
def adapted(tmp_path_factory, inprocess_scheduler):
    """``frog adapt`` of the vehicle file without the final model, then the same call
    through the library with it (a resume: no solver run): (dir, wagon file, law, result)."""
    from surrogate.adaptive import StopRules, adaptive_design
    from surrogate.train import TrainConfig

    d = tmp_path_factory.mktemp("adapt-vehicle-file")
    wagon = d / "wagon.toml"
    wagon.write_text(Path(preset_file("c70")).read_text().replace('name = "c70"', 'name = "heavy-c70"')
                     .replace("car_body_mass_kg = 86600.0", "car_body_mass_kg = 90000.0"))
    (d / "short.toml").write_text(settings_toml())
    out = d / "adapt"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["adapt", "--vehicle", str(wagon), "--cov", "speed_kmh=0.05",
                   "--input-truncation-sigma", "3.5", "--out", str(out), *ROUNDS, "--scheduler",
                   inprocess_scheduler, "--settings", str(d / "short.toml"), "--no-final",
                   "--no-progress", "--json"])
    assert rc == 0, buf.getvalue()
    law = InputLaw.for_vehicle(resolve_vehicle(wagon), covs={"speed_kmh": 0.05}, truncation_sigma=3.5)
    js = json.loads(buf.getvalue())
    assert js["vehicle"] == "heavy-c70" and js["input_law"] == law.to_dict()
    assert js["vehicle_sha256"] == vehicle_digest(resolve_vehicle(wagon)) and js["model"] is None
    res = adaptive_design(wagon, out, law=law, initial=8, check_initial=9, budget=18, batch=4,
                          check=2, candidates=64, ensemble=2, trials=0, seed=0,
                          stop=StopRules(None, None), scheduler=inprocess_scheduler, settings=SHORT,
                          final_ensemble=2, distill_samples=512, config=TrainConfig())
    return d, wagon, law, res


def test_every_artifact_records_the_vehicle_file_and_its_law(adapted):
    d, wagon, law, res = adapted
    v = resolve_vehicle(wagon)
    sha = vehicle_digest(v)
    assert v.name == "heavy-c70" and sha != vehicle_digest(resolve_vehicle("c70"))
    assert res.stopped_by == "budget" and res.n_runs == 18 and res.n_check == 9
    for path in (res.out_dir / "rounds" / "000" / "design.parquet", res.design_path):
        df, meta = load_design(path)
        assert meta["vehicle"] == "heavy-c70" and meta["vehicle_sha256"] == sha
        assert meta["input_law"] == law.to_dict() and meta["sigma"] == 3.5
        for name, (lo, hi) in law.bounds().items():
            col = df[name].to_numpy()
            assert col.min() >= lo * (1 - 1e-12) and col.max() <= hi * (1 + 1e-12), name
    df, _ = load_design(res.design_path)
    speed = df["speed_kmh"].to_numpy()
    assert np.all(np.abs(speed / 120.0 - 1.0) <= 3.5 * 0.05 + 1e-12)  # not the default ±40 %
    ds = load_dataset(res.dataset_path)
    assert ds.vehicle == "heavy-c70" and ds.vehicle_sha256 == sha
    assert ds.manifest["input_law"] == law.to_dict()
    np.testing.assert_array_equal(np.sort(ds.case_ids), np.sort(df["case_id"].to_numpy()))
    for mdir in (res.out_dir / "rounds" / "000" / "model", res.model_path):
        meta = json.loads((mdir / "model.json").read_text())
        assert meta["vehicle"] == "heavy-c70" and meta["vehicle_sha256"] == sha
        assert meta["input_law"] == law.to_dict()
    state = json.loads((res.out_dir / "adaptive.json").read_text())
    assert state["settings"]["vehicle_sha256"] == sha and state["settings"]["input_law"] == law.to_dict()


def test_another_definition_or_law_in_the_same_out_is_refused(adapted):
    from highfidelity.params import ParameterError
    from surrogate.adaptive import StopRules, adaptive_design

    d, wagon, law, res = adapted
    kw = dict(initial=8, check_initial=9, budget=18, batch=4, check=2, candidates=64, ensemble=2,
              trials=0, stop=StopRules(None, None), settings=SHORT, train_final=False)
    with pytest.raises(ParameterError, match="different vehicle "):
        adaptive_design("c70", res.out_dir, **kw)
    with pytest.raises(ParameterError, match="different input_law"):
        adaptive_design(wagon, res.out_dir, law=law.replace(covs={"speed_kmh": 0.1}), **kw)


def test_the_model_serves_life_and_is_refused_for_another_definition(adapted, capsys):
    d, wagon, _law, res = adapted
    rc, got = frog_json(["life", "--traffic", f"{wagon}=1500", "--model-dir", f"heavy-c70={res.model_path}",
                    "--samples", "2000", "--json"], capsys)
    assert rc == 0, got
    assert got["models"]["heavy-c70"]["vehicle_sha256"] == vehicle_digest(resolve_vehicle(wagon))
    assert got["levels"]["99"]["life_years_quantiles"]["p50"] > 0
    for argv in (["life", "--traffic", "c70=1500", "--model-dir", f"c70={res.model_path}",
                  "--samples", "2000"],
                 ["validate", "--vehicle", "c70", "--model-dir", f"c70={res.model_path}",
                  "--spot-checks", "1", "--out", str(d / "val-refused")]):
        capsys.readouterr()
        rc = main(argv)
        err = capsys.readouterr().err
        # (frog validate says what it is about to check on stderr first)
        errors = [ln for ln in err.splitlines() if ln.startswith("frog: error: ")]
        assert rc == 2 and len(errors) == 1 and err.endswith(errors[0] + "\n"), err
        assert "another vehicle definition" in errors[0] and "heavy-c70" in errors[0], err
    assert not (d / "val-refused").exists()


def test_the_model_validates_against_the_solver(adapted, inprocess_scheduler, tmp_path):
    """``frog validate``'s library call on the adapted model (one spot check, the short
    passages it was trained on): its cases drawn from the model's input law."""
    from reliability.validate import Tolerances, validate
    from surrogate.model_io import load_model

    d, wagon, law, res = adapted
    v = resolve_vehicle(wagon)
    model = load_model(res.model_path, vehicle=v)
    out = validate("heavy-c70", definition=v, models={"heavy-c70": model}, spot_checks=1,
                   scheduler=inprocess_scheduler, out=tmp_path / "val", settings=SHORT, figures=False,
                   tolerances=Tolerances.from_dict({"stress_rel_error_p95": 1.0,
                                                    "stress_rel_error_max": 1.0,
                                                    "life_log10_error_max": 10.0}))
    doc = json.loads((tmp_path / "val" / "validation.json").read_text())
    assert doc["vehicles_validated"] == ["heavy-c70"] and doc["spot_checks"] == 1
    assert isinstance(out["passed"], bool) and np.isfinite(doc["stress_rel_error_max"])
