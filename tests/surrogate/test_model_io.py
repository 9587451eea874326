"""Saved models: round trip, metadata, and refusal of corrupted, mismatched or malicious
files (a pickle payload must never execute); the out-of-range warning."""
import json
import pickle

import numpy as np
import pytest

from highfidelity.digest import DIGEST_KEY, main as digest_main, with_digest
from highfidelity.inputs import INPUT_NAMES
from highfidelity.params import ParameterError
from surrogate import OutOfRangeWarning, load_model
from surrogate.model_io import METADATA_FILE, WEIGHTS_FILE, save_model


@pytest.fixture()
def saved(trained, tmp_path):
    return save_model(trained.model, tmp_path / "model")


def test_round_trip_and_metadata(trained, saved, synthetic_data):
    """Loaded model predicts exactly what the trained one does; the metadata holds what the
    reliability layer checks (targets' life parameters, sections, inputs, checksum)."""
    m = load_model(saved, sections_m=synthetic_data[0].sections_m, input_names=INPUT_NAMES,
                   vehicle="freight")
    x = synthetic_data[1].inputs
    a, b = trained.model.predict(x, warn=False), m.predict(x, warn=False)
    for k in ("peak_stress_mpa", "equivalent_stress_mpa"):
        np.testing.assert_array_equal(a[k], b[k])
        assert b[k].shape == (len(x), m.n_sections) and b[k].dtype == np.float32
        assert m.predict_members(x, warn=False)[k].shape == (2, len(x), m.n_sections)
    meta = json.loads((saved / METADATA_FILE).read_text())
    assert meta["targets"]["sn_b_mpa"] == 48.08 and meta["targets"]["amplitude"] == "peak"
    assert meta["targets"]["omission_level_mpa"] == 10.0
    assert meta["datasets"]["train"]["sha256"] == synthetic_data[0].checksum
    assert meta["input_names"] == list(INPUT_NAMES) and len(meta["input_units"]) == 7
    assert len(meta["scaling"]["input"]["mean"]) == 7
    assert {"torch", "numpy", "scikit-learn", "optuna"} <= set(meta["versions"])
    # the box of the runs the members were fitted on: the training data less the
    # calibration split
    lo, hi = m.training_range
    x = synthetic_data[0].inputs
    n_cal = meta["calibration"]["n_calibration"]
    assert np.all(lo >= x.min(axis=0)) and np.all(hi <= x.max(axis=0))
    inside = np.all((x >= lo) & (x <= hi), axis=1)
    assert inside.sum() >= len(x) - n_cal


def test_mismatched_sections_inputs_vehicle_refused(saved, synthetic_data):
    s = synthetic_data[0].sections_m
    with pytest.raises(ParameterError, match="sections"):
        load_model(saved, sections_m=s[:-1])
    with pytest.raises(ParameterError, match="sections"):
        load_model(saved, sections_m=s + 0.01)
    with pytest.raises(ParameterError, match="inputs"):
        load_model(saved, input_names=INPUT_NAMES[::-1])
    with pytest.raises(ParameterError, match="vehicle"):
        load_model(saved, vehicle="passenger")


def test_corrupted_files_refused(saved):
    w = saved / WEIGHTS_FILE
    data = bytearray(w.read_bytes())
    data[len(data) // 2] ^= 0xFF
    w.write_bytes(bytes(data))
    with pytest.raises(ParameterError, match="checksum"):
        load_model(saved)
    (saved / METADATA_FILE).write_text((saved / METADATA_FILE).read_text()[:200])
    with pytest.raises(ParameterError, match="not valid JSON"):
        load_model(saved)
    (saved / METADATA_FILE).unlink()
    with pytest.raises(ParameterError, match="missing"):
        load_model(saved)
    with pytest.raises(ParameterError, match="not a directory"):
        load_model(saved / "nowhere")


def _rewrite_weights(saved, payload: bytes):
    from highfidelity.runs.dataset import sha256_file

    (saved / WEIGHTS_FILE).write_bytes(payload)
    meta = json.loads((saved / METADATA_FILE).read_text())
    meta["weights_sha256"] = sha256_file(saved / WEIGHTS_FILE)   # an attacker controls both
    (saved / METADATA_FILE).write_text(json.dumps(with_digest(meta)))  # and re-signs


class _Exploit:
    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))   # unpickling would create the marker file


def test_pickle_payload_is_never_executed(saved, tmp_path):
    """A weights file crafted as a pickle (with a matching checksum) is refused as not
    safetensors, and its payload does not run."""
    marker = tmp_path / "pwned"
    _rewrite_weights(saved, pickle.dumps({"member0.layer0.weight": _Exploit(marker)}))
    with pytest.raises(ParameterError, match="not a valid safetensors"):
        load_model(saved)
    assert not marker.exists()
    import torch

    buf = tmp_path / "torch.pt"
    torch.save({"x": _Exploit(marker)}, buf)   # a torch.save'd file: zip of pickles
    _rewrite_weights(saved, buf.read_bytes())
    with pytest.raises(ParameterError, match="not a valid safetensors"):
        load_model(saved)
    assert not marker.exists()


def test_wrong_tensor_shapes_refused(trained, saved):
    from safetensors.numpy import load_file, save_file

    t = load_file(str(saved / WEIGHTS_FILE))
    t["member1.layer0.weight"] = t["member1.layer0.weight"][:, :-1].copy()
    tmp = saved / "x.safetensors"
    save_file(t, str(tmp))
    _rewrite_weights(saved, tmp.read_bytes())
    with pytest.raises(ParameterError, match="shape"):
        load_model(saved)


def test_out_of_range_warns_and_counts(trained, synthetic_data):
    m = trained.model
    lo, hi = m.training_range
    x = np.tile((lo + hi) / 2, (5, 1))
    x[1, 0] = hi[0] * 1.5
    x[3, 6] = lo[6] * 0.5
    assert m.count_out_of_range(x) == 2
    before = m.n_out_of_range
    with pytest.warns(OutOfRangeWarning, match="2 of 5 samples"):
        m.predict(x)
    assert m.n_out_of_range == before + 2
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m.predict(x[[0, 2, 4]])          # inside: silent
        m.predict(x, warn=False)         # caller counts itself
    with pytest.raises(ParameterError, match="NaN"):
        m.predict(np.full((1, 7), np.nan))
    with pytest.raises(ParameterError, match="shape"):
        m.predict(np.ones((2, 6)))



def test_in_range_metadata_edit_is_refused(saved):
    """Changing one scaler parameter by 1 % (a plausible, in-range value the other checks
    cannot tell from the real one) is refused: model.json no longer matches its digest."""
    meta = json.loads((saved / METADATA_FILE).read_text())
    load_model(saved)
    text = json.dumps(meta["scaling"])
    import re
    m = re.search(r"-?\d+\.\d+", text)
    edited = text[:m.start()] + repr(float(m.group()) * 1.01) + text[m.end():]
    assert edited != text
    meta["scaling"] = json.loads(edited)
    (saved / METADATA_FILE).write_text(json.dumps(meta))
    with pytest.raises(ParameterError, match=f"model.json does not match its {DIGEST_KEY}") as exc:
        load_model(saved)
    assert "\n" not in str(exc.value)


def test_legacy_model_is_refused_then_upgraded(saved, capsys):
    """A model.json from before the digest is refused with the one-line upgrade hint;
    `python -m highfidelity.digest DIR` verifies the weights, adds the digest (touching
    nothing else) and the model loads; a second run finds it current."""
    meta = json.loads((saved / METADATA_FILE).read_text())
    legacy = {k: v for k, v in meta.items() if k != DIGEST_KEY}
    (saved / METADATA_FILE).write_text(json.dumps(legacy, indent=2))
    weights = (saved / WEIGHTS_FILE).read_bytes()
    with pytest.raises(ParameterError, match="carries no content_sha256.*python -m highfidelity.digest"):
        load_model(saved)
    assert digest_main([str(saved)]) == 0
    assert "added" in capsys.readouterr().out
    upgraded = json.loads((saved / METADATA_FILE).read_text())
    assert {k: v for k, v in upgraded.items() if k != DIGEST_KEY} == legacy
    assert upgraded[DIGEST_KEY] == meta[DIGEST_KEY]  # the same digest the writer gives
    assert (saved / WEIGHTS_FILE).read_bytes() == weights
    load_model(saved)
    assert digest_main([str(saved)]) == 0 and "already present" in capsys.readouterr().out


def test_upgrade_refuses_to_sign_what_does_not_match(saved, capsys):
    """The upgrade signs nothing whose weights differ from model.json's checksum, nor a
    model.json whose digest is present but wrong (exit 2, one line)."""
    meta = json.loads((saved / METADATA_FILE).read_text())
    (saved / METADATA_FILE).write_text(json.dumps(dict(meta, **{DIGEST_KEY: "0" * 64})))
    assert digest_main([str(saved)]) == 2
    err = capsys.readouterr().err.strip()
    assert "does not match its content_sha256" in err and "\n" not in err
    legacy = {k: v for k, v in meta.items() if k != DIGEST_KEY}
    (saved / METADATA_FILE).write_text(json.dumps(legacy))
    data = bytearray((saved / WEIGHTS_FILE).read_bytes())
    data[-1] ^= 1
    (saved / WEIGHTS_FILE).write_bytes(bytes(data))
    assert digest_main([str(saved)]) == 2
    assert "not signing it" in capsys.readouterr().err
    assert DIGEST_KEY not in json.loads((saved / METADATA_FILE).read_text())
def test_calibration_and_student_round_trip(trained, saved, synthetic_data):
    """The conformal quantiles and the student's weights survive save/load; the loaded
    model's fast path and intervals equal the trained model's."""
    m = load_model(saved)
    assert m.calibration is not None and m.has_student
    np.testing.assert_array_equal(m.calibration.q, trained.model.calibration.q)
    assert m.calibration.level == 0.9
    x = synthetic_data[1].inputs
    a = trained.model.predict_fast(x, warn=False)
    b = m.predict_fast(x, warn=False)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    iv = m.predict_interval(x, warn=False)["peak_stress_mpa"]
    assert np.all(iv["low"] <= iv["mean"]) and np.all(iv["mean"] <= iv["high"])
    assert np.all(iv["members_low"] <= iv["members_high"])
    meta = json.loads((saved / METADATA_FILE).read_text())
    cov = meta["calibration"]["test_coverage"]
    assert 0 <= cov["coverage"] <= 1 and cov["n_calibration"] == meta["calibration"]["n_calibration"]


def test_model_without_calibration_or_student_loads_and_serves(trained, tmp_path, synthetic_data):
    """A model of an earlier version (no calibration, no student) still serves: the fast
    path is the ensemble mean and the calibrated interval is None."""
    from surrogate.model import SurrogateModel

    t = trained.model
    meta = {k: v for k, v in t.metadata.items() if k not in ("calibration", "student")}
    old = SurrogateModel(t.members, t.net_config, t.scaling, meta)
    d = save_model(old, tmp_path / "old")
    m = load_model(d)
    assert m.calibration is None and not m.has_student
    x = synthetic_data[1].inputs
    np.testing.assert_array_equal(m.predict_fast(x, warn=False)["peak_stress_mpa"],
                                  m.predict(x, warn=False)["peak_stress_mpa"])
    iv = m.predict_interval(x, warn=False)
    assert iv["level"] is None and iv["peak_stress_mpa"]["low"] is None


def test_tampered_calibration_is_refused(saved):
    """Even re-signed (so the content digest passes), malformed calibration is refused."""
    from highfidelity.digest import with_digest

    meta = json.loads((saved / METADATA_FILE).read_text())
    meta["calibration"]["q"] = meta["calibration"]["q"][:-1]
    (saved / METADATA_FILE).write_text(json.dumps(with_digest(meta)))
    with pytest.raises(ParameterError, match="calibration metadata does not match"):
        load_model(saved)
    meta["calibration"]["q"] = "x"
    (saved / METADATA_FILE).write_text(json.dumps(with_digest(meta)))
    with pytest.raises(ParameterError, match="calibration metadata is malformed"):
        load_model(saved)


def test_missing_student_tensor_is_refused(saved):
    from safetensors.numpy import load_file, save_file

    from highfidelity.runs.dataset import sha256_file

    t = load_file(str(saved / WEIGHTS_FILE))
    del t["student.layer0.weight"]
    save_file(t, str(saved / WEIGHTS_FILE))
    from highfidelity.digest import with_digest

    meta = json.loads((saved / METADATA_FILE).read_text())
    meta["weights_sha256"] = sha256_file(saved / WEIGHTS_FILE)
    (saved / METADATA_FILE).write_text(json.dumps(with_digest(meta)))
    with pytest.raises(ParameterError, match="lacks tensor student.layer0.weight"):
        load_model(saved)
