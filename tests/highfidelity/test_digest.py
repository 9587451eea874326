"""The solver digest recorded in the shipped data, and the restamp that rewrites it
(:func:`highfidelity.digest.restamp`, ``python -m highfidelity.digest --restamp``)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import highfidelity
from highfidelity.runs.dataset import load_dataset
from highfidelity.digest import SOLVER_DIGEST_KEY, main, restamp
from highfidelity.params import ParameterError

ROOT = Path(__file__).resolve().parents[2]
DATASETS = sorted(p.parent for p in (ROOT / "datasets").glob("*/*/manifest.json"))
MODELS = sorted(p.parent for p in (ROOT / "surrogate" / "models").glob("*/model.json"))


@pytest.mark.skipif(not DATASETS, reason="the solver datasets are not in this checkout")
def test_shipped_data_records_this_solver():
    """Every shipped dataset, run and model names the solver in this tree or one with its
    numbers: a change to the solver's sources (even a pure move) must regenerate the data
    or, once the passages are shown bit-identical, record the same numbers
    (highfidelity/lineage.py) or restamp it (docs/model.md "Provenance")."""
    from highfidelity.lineage import same_numbers

    digest = highfidelity.solver_source_digest()
    for d in DATASETS:
        assert same_numbers(json.loads((d / "manifest.json").read_text())[SOLVER_DIGEST_KEY], digest), d
        assert same_numbers(json.loads((d / "run.json").read_text())[SOLVER_DIGEST_KEY], digest), d
    for d in MODELS:
        for name, info in json.loads((d / "model.json").read_text())["datasets"].items():
            assert same_numbers(info[SOLVER_DIGEST_KEY], digest), (d, name)


@pytest.fixture
def copies(tmp_path):
    if not DATASETS or not MODELS:
        pytest.skip("the shipped data are not in this checkout")
    ds, model = tmp_path / "ds", tmp_path / "model"
    shutil.copytree(DATASETS[0], ds)
    shutil.copytree(MODELS[0], model)
    return ds, model


def test_restamp_rewrites_the_digest_and_keeps_the_data_loadable(copies):
    from surrogate.model_io import load_model

    ds, model = copies
    old, new = json.loads((ds / "manifest.json").read_text())[SOLVER_DIGEST_KEY], "f" * 64
    cases = (ds / "cases.parquet").read_bytes()
    assert len(restamp(ds, old, new=new)) == 2
    assert len(restamp(model, old, new=new)) == 1
    assert json.loads((ds / "manifest.json").read_text())[SOLVER_DIGEST_KEY] == new
    assert json.loads((ds / "run.json").read_text())[SOLVER_DIGEST_KEY] == new
    assert all(i[SOLVER_DIGEST_KEY] == new
               for i in json.loads((model / "model.json").read_text())["datasets"].values())
    assert (ds / "cases.parquet").read_bytes() == cases
    load_dataset(ds)  # content_sha256 recomputed: still accepted
    load_model(model)
    assert "already records" in restamp(model, old, new=new)[0]  # idempotent


def test_restamp_refuses_a_foreign_digest_and_damaged_data(copies):
    ds, model = copies
    before = (model / "model.json").read_text()
    with pytest.raises(ParameterError, match="neither --from"):
        restamp(model, "e" * 64, new="d" * 64)
    assert (model / "model.json").read_text() == before
    with open(ds / "cases.parquet", "ab") as fh:
        fh.write(b"x")
    with pytest.raises(ParameterError, match="does not match the checksum"):
        restamp(ds, highfidelity.solver_source_digest(), new="d" * 64)


def test_restamp_needs_the_regression_check_confirmed(copies, capsys):
    ds, _ = copies
    before = (ds / "manifest.json").read_text()
    old = json.loads(before)[SOLVER_DIGEST_KEY]
    assert main(["--restamp", "--from", old, str(ds)]) == 2
    assert "--bit-identical" in capsys.readouterr().err
    assert (ds / "manifest.json").read_text() == before
    assert main(["--restamp", "--from", old, "--bit-identical", str(ds)]) == 0
    assert json.loads((ds / "manifest.json").read_text())[SOLVER_DIGEST_KEY] == highfidelity.solver_source_digest()
    assert main(["--restamp", "--from", old, "--bit-identical", str(ds)]) == 0  # no change now
    assert "already records" in capsys.readouterr().out
