"""The adaptive design end to end on the real solver (short passages), its resumption
after ``kill -9`` of the driver, and its stopping rules.

Reference for "continues from its last complete round, every case once": the design
files themselves — the union dataset must hold every case of every round exactly once,
with the round's inputs; the parts and the model of the round finished before the kill
must be the same files afterwards (not recomputed).  The stopping rules are checked on
the measures they read (the decision is a pure function of them) and, in the slow tier,
end to end.
"""
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from highfidelity.inputs import INPUT_NAMES
from highfidelity.params import ParameterError
from highfidelity.runs.dataset import load_dataset
from highfidelity.runs.design import load_design
from surrogate.adaptive import StopRules, adaptive_design, load_state, rules_met, stop_reason
from surrogate.train import TrainConfig

from ..passages import SHORT, settings_toml
from ..processes import kill_group

TINY = dict(initial=8, check_initial=9, batch=4, check=2, candidates=256, ensemble=2, trials=0,
            workers=2, settings=SHORT, cycle_floor_mpa=1.0)
CLI = """
import sys
from reliability.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _parts(run_dir):
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in (Path(run_dir) / "parts").glob("case-*")}


def _check_union(out):
    """Every case of every round once in the union dataset, with the round's inputs."""
    state = load_state(out)
    ds = load_dataset(Path(out) / "dataset")
    ids = sorted(list(ds.case_ids) + [f["case_id"] for f in ds.failures])
    want = []
    for rs in state["rounds"]:
        df, _ = load_design(Path(out) / "rounds" / f"{rs['round']:03d}" / "design.parquet")
        want.extend(int(i) for i in df["case_id"])
        by_id = df.set_index("case_id")
        for k, cid in enumerate(ds.case_ids):
            if cid in by_id.index:
                np.testing.assert_array_equal(ds.inputs[k], by_id.loc[cid, list(INPUT_NAMES)].to_numpy(float))
    assert ids == sorted(want) and len(set(ids)) == len(ids)
    return state, ds


def test_stopping_rules_each_trigger():
    stop = StopRules(median_life_rel_half_width=0.05, check_rel_error=0.01)
    kw = dict(n_runs=100, next_round_runs=40, budget=256)
    assert stop_reason(rules_met(stop, median_life_rel_half_width=0.04, check_rel_error_p95=0.02, **kw)) == "interval"
    assert stop_reason(rules_met(stop, median_life_rel_half_width=0.06, check_rel_error_p95=0.009, **kw)) == "check"
    assert stop_reason(rules_met(stop, median_life_rel_half_width=0.06, check_rel_error_p95=0.02,
                                 n_runs=220, next_round_runs=40, budget=256)) == "budget"
    assert stop_reason(rules_met(stop, median_life_rel_half_width=0.06, check_rel_error_p95=0.02, **kw)) is None
    # a measure not yet available (round 0 has no fresh check batch) or a rule off never holds
    assert stop_reason(rules_met(stop, median_life_rel_half_width=None, check_rel_error_p95=None, **kw)) is None
    off = StopRules(None, None)
    assert stop_reason(rules_met(off, median_life_rel_half_width=0.0, check_rel_error_p95=0.0, **kw)) is None
    # both targets met: the first named rule is reported
    assert stop_reason(rules_met(stop, median_life_rel_half_width=0.01, check_rel_error_p95=0.001, **kw)) == "interval"


def test_bad_settings_are_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "a"
    with pytest.raises(ParameterError, match="check_initial"):
        adaptive_design("freight", out, initial=8, check_initial=4)
    with pytest.raises(ParameterError, match="adaptive.budget"):
        adaptive_design("freight", out, initial=8, check_initial=9, budget=10)
    with pytest.raises(ParameterError, match="vehicle"):
        adaptive_design("tram", out)
    with pytest.raises(ParameterError, match="stop.check_rel_error"):
        StopRules(check_rel_error=0.0)
    assert not out.exists()


def test_resume_after_the_driver_is_killed(tmp_path, inprocess_scheduler):
    """``frog adapt`` killed (SIGKILL, its workers with it) during round 1's solver runs;
    the same call again (in this process, its runs on the in-process cluster) finishes
    round 1 and stops on its budget, every case once, round 0 untouched; train-surrogate
    on the result calibrates on the check runs."""
    (tmp_path / "short.toml").write_text(settings_toml())
    out = tmp_path / "adapt"
    argv = [sys.executable, "-c", CLI, "adapt", "--vehicle", "freight", "--out", str(out),
            "--initial", "8", "--check-initial", "9", "--batch", "4", "--check", "2",
            "--budget", "24", "--candidates", "256", "--ensemble", "2", "--trials", "0",
            "--median-life-halfwidth", "0", "--check-error", "0", "--workers", "2",
            "--settings", str(tmp_path / "short.toml"), "--no-final", "--no-progress"]
    log = open(tmp_path / "log.txt", "w")
    proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    r1 = out / "rounds" / "001" / "run"
    try:
        deadline = time.monotonic() + 900
        while not (r1 / "parts").is_dir() or not _parts(r1):
            assert proc.poll() is None, (tmp_path / "log.txt").read_text()[-3000:]
            assert time.monotonic() < deadline, "round 1 never started"
            time.sleep(0.05)
    finally:
        kill_group(proc)  # nothing of the killed run is left running
        log.close()
    state = load_state(out)
    assert [rs["status"] for rs in state["rounds"]] == ["trained", "selected"]
    r0 = out / "rounds" / "000"
    parts0, model0 = _parts(r0 / "run"), (r0 / "model" / "weights.safetensors").stat().st_mtime_ns
    parts1 = _parts(r1)
    assert 1 <= len(parts1) < 6
    here = {**TINY, "workers": None, "scheduler": inprocess_scheduler}
    res = adaptive_design("freight", out, budget=24, stop=StopRules(None, None), seed=0,
                          train_final=False, config=TrainConfig(), **here)
    assert res.stopped_by == "budget" and res.n_runs == 24 and res.n_check == 11
    assert len(res.rounds) == 2 and all(rs["status"] == "trained" for rs in res.rounds)
    assert _parts(r0 / "run") == parts0                          # round 0 not recomputed
    assert (r0 / "model" / "weights.safetensors").stat().st_mtime_ns == model0
    after = _parts(r1)
    assert all(after[name] == stat for name, stat in parts1.items())  # kept, not rerun
    assert len(after) == 6
    sessions = json.loads((r1 / "run.json").read_text())["sessions"]
    assert sessions[-1]["n_todo"] == 6 - len(parts1)
    state, ds = _check_union(out)
    assert res.rounds[1]["check_rel_error_p95"] is not None      # round 1 met a fresh batch
    # the design names its check runs, and train-surrogate calibrates on them
    from surrogate.pipeline import designated_calibration, train_surrogate

    cal = designated_calibration(ds)
    assert sorted(cal) == sorted(i for rs in state["rounds"] for i in rs["check_case_ids"])
    tr = train_surrogate(ds, None, trials=0, ensemble=1, seed=0, baselines=False,
                         learning_curve=False, distill_samples=None,
                         config=TrainConfig(max_epochs=20, patience=5))
    assert tr.report["n_calibration"] == int(np.isin(ds.case_ids, cal).sum())
    assert "names as its calibration runs" in tr.report["interval"]["calibrated_on"]
    # the same call once more does nothing
    again = adaptive_design("freight", out, budget=24, stop=StopRules(None, None), seed=0,
                            train_final=False, config=TrainConfig(), **here)
    assert again.n_runs == 24 and _parts(r1) == after
    with pytest.raises(ParameterError, match="different batch"):
        adaptive_design("freight", out, budget=24, stop=StopRules(None, None), seed=0,
                        train_final=False, config=TrainConfig(), **{**here, "batch": 5})


@pytest.mark.slow
@pytest.mark.parametrize("rule", ["interval", "check"])
def test_a_target_stops_the_design(tmp_path, rule):
    """A generous target ends the design before its budget, and says which one did; the
    final model is trained and serves.

    The CRH2, because in the shortened passage (tests/passages.py) it crosses the transfer
    and its critical section's peak is developed: an 18-run model of it gives a median-life
    interval of ± 18–42 % and a check error (p95) of 6–8 % (seeds 1–3), well inside 0.99.
    The C70 only reaches the transfer in those 45 ms, so its critical-section peak depends
    on how far the wheel got, and the same tiny model's interval is ± 300 %: no target the
    rules accept (≤ 1) would be met."""
    stop = (StopRules(median_life_rel_half_width=0.99, check_rel_error=None) if rule == "interval"
            else StopRules(median_life_rel_half_width=None, check_rel_error=0.99))
    res = adaptive_design("passenger", tmp_path / rule, budget=40, stop=stop, seed=1,
                          final_ensemble=2, distill_samples=1024,
                          config=TrainConfig(max_epochs=60, patience=20), **TINY)
    assert res.stopped_by == rule
    assert len(res.rounds) == (1 if rule == "interval" else 2) and res.n_runs < 40
    _check_union(tmp_path / rule)
    from surrogate.model_io import load_model

    m = load_model(res.model_path)
    assert m.calibration is not None and m.metadata["adaptive"]["stopped_by"] == rule
    assert m.calibration.n_calibration == res.n_check
