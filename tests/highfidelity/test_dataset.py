"""The dataset format: a round trip of real solver rows is exact, and every kind of damaged,
truncated or mismatched dataset is refused by load_dataset with a one-line message.

The rows come from real (short) solver runs of two design cases, run in-process through
the same task function the Dask workers execute."""
import json
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from highfidelity.runs.dataset import (DIAGNOSTIC_COLUMNS, 
    CASES_FILE, DATASET_FORMAT, FAILURES_FILE, MANIFEST_FILE, load_dataset, sha256_file, write_dataset,
)
from highfidelity.runs.design import make_design
from highfidelity.digest import with_digest
from highfidelity.runs.generate import run_case
from highfidelity.inputs import INPUT_NAMES
from highfidelity.params import ParameterError
from highfidelity.geometry.turnout import Turnout
from highfidelity.vehicle.model import vehicle_by_name

from ..passages import SHORT

ROW_KEYS = ("case_id", *INPUT_NAMES, "peak_stress_mpa", "min_stress_mpa", "cycles_ranges_mpa",
            "cycles_means_mpa", "cycles_counts", *DIAGNOSTIC_COLUMNS, "wall_s")


@pytest.fixture(scope="module")
def solver_rows():
    design = make_design("freight", 2, seed=21, include_nominal=False)
    turnout = json.dumps(Turnout.default().to_dict(), sort_keys=True)
    settings = json.dumps(SHORT.__dict__, sort_keys=True)
    rows = [run_case(r, "freight", turnout, settings) for r in design.to_dict("records")]
    assert all(r["status"] == "ok" for r in rows), [r.get("reason") for r in rows]
    return rows


def _manifest(rows):
    from highfidelity.inputs import InputLaw
    from highfidelity.vehicle.presets import vehicle_digest

    v = vehicle_by_name("freight")
    return {"vehicle": v.to_dict(), "vehicle_sha256": vehicle_digest(v),
            "input_law": InputLaw.for_vehicle(v).to_dict(), "sections_m": rows[0]["sections_m"],
            "solver_version": "test"}


@pytest.fixture
def dataset(tmp_path, solver_rows):
    rows = [{k: r[k] for k in ROW_KEYS} for r in solver_rows]
    failure = {"case_id": 99, **{n: rows[0][n] for n in INPUT_NAMES}, "reason": "SimulationError: test"}
    return write_dataset(tmp_path / "ds", rows, [failure], _manifest(solver_rows))


def test_roundtrip_is_exact(dataset, solver_rows):
    ds = load_dataset(dataset)
    assert len(ds) == 2 and ds.vehicle == "c70"
    assert ds.manifest["format"] == DATASET_FORMAT and ds.manifest["n_failed"] == 1
    for k, row in enumerate(sorted(solver_rows, key=lambda r: r["case_id"])):
        assert ds.case_ids[k] == row["case_id"]
        np.testing.assert_array_equal(ds.inputs[k], [row[n] for n in INPUT_NAMES])
        np.testing.assert_array_equal(ds.peak_stress_mpa[k], row["peak_stress_mpa"])
        np.testing.assert_array_equal(ds.min_stress_mpa[k], row["min_stress_mpa"])
        assert len(ds.cycles[k]) == ds.sections_m.size
        for s, (r, m, c) in enumerate(ds.cycles[k]):
            np.testing.assert_array_equal(r, row["cycles_ranges_mpa"][s])
            np.testing.assert_array_equal(m, row["cycles_means_mpa"][s])
            np.testing.assert_array_equal(c, row["cycles_counts"][s])
    # rainflow counts are whole or half cycles; the peak bounds every cycle's upper turn
    for k in range(len(ds)):
        for s, (r, m, c) in enumerate(ds.cycles[k]):
            assert set(np.unique(c)) <= {0.5, 1.0}
            assert np.all(m + r / 2 <= ds.peak_stress_mpa[k, s] + 1e-9)
    assert ds.failures[0]["reason"] == "SimulationError: test"
    assert ds.checksum == sha256_file(dataset / CASES_FILE)


def test_empty_failures_and_all_failed(tmp_path, solver_rows):
    rows = [{k: r[k] for k in ROW_KEYS} for r in solver_rows]
    ds = load_dataset(write_dataset(tmp_path / "a", rows, [], _manifest(solver_rows)))
    assert ds.failures == [] and len(ds) == 2
    fail = [{"case_id": 1, **{n: 1.0 for n in INPUT_NAMES}, "reason": "x"}]
    ds = load_dataset(write_dataset(tmp_path / "b", [], fail, _manifest(solver_rows)))
    assert len(ds) == 0 and ds.peak_stress_mpa.shape == (0, len(solver_rows[0]["sections_m"]))
    with pytest.raises(ParameterError, match="more than once"):
        write_dataset(tmp_path / "c", rows, [dict(fail[0], case_id=rows[0]["case_id"])], _manifest(solver_rows))


def _edit_manifest(d, sign=True, **changes):
    """Edit the manifest; ``sign``: re-sign it (a consistent but wrong writer, which the
    deeper checks must catch), else leave the old digest (a hand edit)."""
    m = json.loads((d / MANIFEST_FILE).read_text())
    for k, v in changes.items():
        if v is None:
            m.pop(k)
        else:
            m[k] = v
    (d / MANIFEST_FILE).write_text(json.dumps(with_digest(m) if sign else m))


def _flip_byte(path, where=0.5):
    data = bytearray(path.read_bytes())
    i = int(len(data) * where)
    data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def _rewrite_with_checksum(d, name, table):
    pq.write_table(table, d / name)
    m = json.loads((d / MANIFEST_FILE).read_text())
    m["sha256"][name] = sha256_file(d / name)
    (d / MANIFEST_FILE).write_text(json.dumps(with_digest(m)))


DAMAGES = {
    "manifest_missing": (lambda d: (d / MANIFEST_FILE).unlink(), "manifest.json missing"),
    "manifest_truncated": (lambda d: (d / MANIFEST_FILE).write_text((d / MANIFEST_FILE).read_text()[:40]),
                           "not valid JSON"),
    "manifest_format": (lambda d: _edit_manifest(d, format="frog-fatigue/dataset/0"), "unsupported format"),
    "manifest_in_range_edit": (lambda d: _edit_manifest(d, sign=False, sections_m=[
        x + 1e-3 for x in json.loads((d / MANIFEST_FILE).read_text())["sections_m"]]),
        "manifest.json does not match its content_sha256"),
    "manifest_without_digest": (lambda d: _edit_manifest(d, sign=False, content_sha256=None),
                                "carries no content_sha256.*python -m highfidelity.digest"),
    "manifest_lacks_sha": (lambda d: _edit_manifest(d, sha256=None), "lacks 'sha256'"),
    "manifest_vehicle": (lambda d: _edit_manifest(d, vehicle={"name": "tram"}),
                         "manifest 'vehicle' is not a valid vehicle"),
    "manifest_vehicle_edit": (lambda d: _edit_manifest(d, vehicle={
        **json.loads((d / MANIFEST_FILE).read_text())["vehicle"], "car_body_mass_kg": 9e4}),
        "manifest 'vehicle' does not match its vehicle_sha256"),
    "manifest_without_vehicle_sha256": (lambda d: _edit_manifest(d, vehicle_sha256=None),
                                        "records no vehicle_sha256.*--vehicle"),
    "manifest_n_cases": (lambda d: _edit_manifest(d, n_cases=3), "2 cases in cases.parquet, manifest says 3"),
    "manifest_n_failed": (lambda d: _edit_manifest(d, n_failed=0), "1 failures"),
    "manifest_sections": (lambda d: _edit_manifest(d, sections_m=[0.0, 0.15]), "manifest lists 2 sections"),
    "cases_missing": (lambda d: (d / CASES_FILE).unlink(), "cases.parquet missing"),
    "failures_missing": (lambda d: (d / FAILURES_FILE).unlink(), "failures.parquet missing"),
    "cases_bitflip": (lambda d: _flip_byte(d / CASES_FILE), "does not match the manifest checksum"),
    "cases_truncated": (lambda d: (d / CASES_FILE).write_bytes((d / CASES_FILE).read_bytes()[:500]),
                        "does not match the manifest checksum"),
    "failures_bitflip": (lambda d: _flip_byte(d / FAILURES_FILE, 0.3), "failures.parquet does not match"),
    "cases_garbage_with_checksum": (
        lambda d: ((d / CASES_FILE).write_bytes(b"PAR1 not really"),
                   _edit_manifest(d, sha256={CASES_FILE: sha256_file(d / CASES_FILE),
                                             FAILURES_FILE: sha256_file(d / FAILURES_FILE)})),
        "unreadable Parquet"),
    "cases_column_dropped": (
        lambda d: _rewrite_with_checksum(d, CASES_FILE, pq.read_table(d / CASES_FILE).drop(["cycles_counts"])),
        "lacks columns cycles_counts"),
    "cases_nan_stress": (
        lambda d: _rewrite_with_checksum(
            d, CASES_FILE, pq.read_table(d / CASES_FILE).set_column(
                pq.read_table(d / CASES_FILE).schema.get_field_index("peak_stress_mpa"), "peak_stress_mpa",
                pa.array([[float("nan")] * len(v) for v in pq.read_table(d / CASES_FILE)["peak_stress_mpa"].to_pylist()]))),
        "non-finite peak_stress_mpa"),
    "not_a_directory": (lambda d: (shutil.rmtree(d), d.write_text("x")), "not a directory"),
}


def test_mismatched_dataset_from_another_run(tmp_path, solver_rows):
    """A cases.parquet copied in from another (valid) dataset does not match this manifest."""
    rows = [{k: r[k] for k in ROW_KEYS} for r in solver_rows]
    a = write_dataset(tmp_path / "a", rows, [], _manifest(solver_rows))
    b = write_dataset(tmp_path / "b", rows[:1], [], _manifest(solver_rows))
    shutil.copy(b / CASES_FILE, a / CASES_FILE)
    with pytest.raises(ParameterError, match="cases.parquet does not match the manifest checksum"):
        load_dataset(a)


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_damaged_dataset_refused(dataset, damage):
    action, message = DAMAGES[damage]
    load_dataset(dataset)  # intact before
    action(dataset)
    with pytest.raises(ParameterError, match=message) as exc:
        load_dataset(dataset)
    assert "\n" not in str(exc.value) and str(dataset) in str(exc.value)


def test_cycle_floor_keeps_the_exact_subset(solver_rows):
    """``cycle_floor_mpa`` drops only cycles with a smaller range, in order, values unchanged."""
    row = solver_rows[0]
    case = {"case_id": row["case_id"], **{n: row[n] for n in INPUT_NAMES}}
    turnout = json.dumps(Turnout.default().to_dict(), sort_keys=True)
    settings = json.dumps(SHORT.__dict__, sort_keys=True)
    floored = run_case(case, "freight", turnout, settings, cycle_floor_mpa=0.5)
    assert floored["peak_stress_mpa"] == row["peak_stress_mpa"]
    n_full = n_kept = 0
    for s in range(len(row["sections_m"])):
        r = np.asarray(row["cycles_ranges_mpa"][s])
        keep = r >= 0.5
        np.testing.assert_array_equal(floored["cycles_ranges_mpa"][s], r[keep])
        np.testing.assert_array_equal(floored["cycles_means_mpa"][s], np.asarray(row["cycles_means_mpa"][s])[keep])
        np.testing.assert_array_equal(floored["cycles_counts"][s], np.asarray(row["cycles_counts"][s])[keep])
        n_full, n_kept = n_full + r.size, n_kept + int(keep.sum())
    assert 0 < n_kept < n_full


def test_legacy_dataset_upgraded_by_the_digest_command(dataset, capsys):
    """A manifest from before the digest is refused naming the command; the command
    checks the Parquet files against the manifest, adds the digest (the one the writer
    gives, nothing else changed) and the dataset loads."""
    from highfidelity.digest import DIGEST_KEY, main as digest_main

    m = json.loads((dataset / MANIFEST_FILE).read_text())
    legacy = {k: v for k, v in m.items() if k != DIGEST_KEY}
    (dataset / MANIFEST_FILE).write_text(json.dumps(legacy, indent=2))
    with pytest.raises(ParameterError, match="carries no content_sha256"):
        load_dataset(dataset)
    assert digest_main([str(dataset)]) == 0 and "added" in capsys.readouterr().out
    up = json.loads((dataset / MANIFEST_FILE).read_text())
    assert up[DIGEST_KEY] == m[DIGEST_KEY] and {k: v for k, v in up.items() if k != DIGEST_KEY} == legacy
    load_dataset(dataset)


def test_shipped_datasets_and_models_carry_a_valid_digest():
    """Every shipped dataset and model loads (its metadata digest is checked)."""
    from pathlib import Path

    from surrogate.model_io import load_model

    repo = Path(__file__).resolve().parents[2]
    manifests = sorted((repo / "datasets").glob("*/*/manifest.json"))
    models = sorted((repo / "surrogate" / "models").glob("*/model.json"))
    assert manifests and models
    for p in manifests:
        load_dataset(p.parent)
    for p in models:
        load_model(p.parent)
