"""A study whose training data come from an adaptive design (``[design] adaptive = true``):
end to end on a tiny budget, interrupted inside the adaptive stage and resumed, a second
run that does nothing, and a larger budget that continues the design in place.

The study is written here: the loaded C70, passages shortened as in ``test_run.py`` (the
leading axle starts 0.5 m before the point-rail tip, 45 ms), round 0 = 8 Sobol' points +
the nominal case + 4 check runs, then rounds of 2 acquired runs + 1 check run, a budget of
16 runs (so the budget stops it after round 1), 4 held-out test runs, untuned round fits
of two members.  The solver runs on an in-process Dask cluster (one worker thread).

References: the adaptive run's own round designs (every case of every round exactly once
in the stage's dataset, with its inputs; the parts and model of a finished round are the
same files after the interruption), the stage rules of :mod:`reliability.study.keys`
(train-surrogate calibrates on the design's check runs, tests on the unchanged held-out
test design; only a grown budget continues a run in place), and the manifest.  The slow
tier adds a real ``kill -9`` of ``frog study run`` inside the adaptive stage.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from highfidelity.inputs import INPUT_NAMES
from highfidelity.runs.dataset import load_dataset
from highfidelity.runs.design import load_design
from reliability.cli import main

from ...passages import settings_toml

# The whole module runs the solver and trains in rounds (minutes on two cores): the slow
# tier (make test-slow) keeps it; tests/surrogate/test_adaptive.py keeps the adaptive
# driver's stopping rules and its kill -9 resume in the default tier.
pytestmark = pytest.mark.slow

STUDY = """\
[study]
name = "tiny-adaptive"
[vehicles]
freight = "freight"
[traffic]
freight = 1500
[design]
adaptive = true
[design.rounds]
initial = 8
check_initial = 4
batch = 2
check = 1
budget = 16
candidates = 64
seed = 3
ensemble = 2
trials = 0
median_life_halfwidth = 0
check_error = 0
[design.test]
n = 4
method = "lhs"
seed = 6
{solver}[surrogate]
trials = 0
ensemble = 2
max_epochs = 60
distill_samples = 512
baselines = false
learning_curve = false
calibration_fraction = 0.3
interval_level = 0.8
[validate]
spot_checks = 1
stress_rel_error_p95 = 1.0
stress_rel_error_max = 1.0
life_log10_error_max = 10.0
[life]
samples = 2000
interval_samples = 500
[report]
samples = 2000
box_samples = 200
sobol_samples = 16
interval_samples = 200
""".format(solver=settings_toml(table="solver", cycle_floor_mpa=1.0))
STAGES = sorted(["freight/design/test", "freight/generate/test", "freight/adaptive/train",
                 "freight/train-surrogate", "freight/validate", "life", "report"])


def _status(d, capsys) -> dict:
    capsys.readouterr()
    assert main(["study", "status", str(d), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _parts(run: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(run)): (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in run.glob("rounds/*/run/parts/case-*")}


def _every_case_once(run: Path) -> None:
    """The stage's dataset holds every case of every round design once, with its inputs."""
    from surrogate.adaptive import load_state

    state = load_state(run)
    ds = load_dataset(run / "dataset")
    ids = sorted([int(i) for i in ds.case_ids] + [int(f["case_id"]) for f in ds.failures])
    want = []
    for rs in state["rounds"]:
        df, _ = load_design(run / "rounds" / f"{rs['round']:03d}" / "design.parquet")
        want += [int(i) for i in df["case_id"]]
        by_id = df.set_index("case_id")
        for k, cid in enumerate(ds.case_ids):
            if cid in by_id.index:
                np.testing.assert_array_equal(ds.inputs[k], by_id.loc[cid, list(INPUT_NAMES)].to_numpy(float))
    assert ids == sorted(want) and len(set(ids)) == len(ids)


@pytest.fixture(scope="module")
def study(tmp_path_factory, inprocess_scheduler):
    """The study interrupted during round 1's training (after its solver runs), then run
    again to the end: (directory, the interrupted status, round 0's files before)."""
    import surrogate.rounds as rounds

    from reliability.study.runner import run_study
    from reliability.study.status import study_status

    d = tmp_path_factory.mktemp("adaptive-study")
    (d / "study.toml").write_text(STUDY)
    real, calls = rounds.fit_round, []

    def interrupted(*a, **kw):
        calls.append(1)
        if len(calls) == 2:  # round 1's fit: its 3 solver runs are done
            raise KeyboardInterrupt
        return real(*a, **kw)

    rounds.fit_round = interrupted
    try:
        with pytest.raises(KeyboardInterrupt):
            run_study(d / "study.toml", scheduler=inprocess_scheduler, command="frog study run (test 1)")
    finally:
        rounds.fit_round = real
    st = study_status(d)
    run = d / "vehicles" / "freight" / "adaptive" / "run"
    before = (_parts(run), (run / "rounds" / "000" / "model" / "weights.safetensors").stat().st_mtime_ns)
    res = run_study(d / "study.toml", scheduler=inprocess_scheduler, command="frog study run (test 2)")
    return d, st, before, res


def test_interrupted_in_the_adaptive_stage_the_status_says_how_far(study):
    _d, st, (parts, _w), _res = study
    a = st["vehicles"]["freight"]["adaptive"]
    assert st["adaptive"] and st["vehicle_stages"] == ["design", "generate", "adaptive",
                                                       "train-surrogate", "validate"]
    assert a["state"] == "missing" and a["rounds"] == 1 and a["stopped_by"] is None
    assert a["cases_done"] == 13 + 3 == len(parts) and a["cases_total"] == 16
    assert st["vehicles"]["freight"]["generate"]["state"] == "done"  # the test split
    assert st["vehicles"]["freight"]["train-surrogate"]["state"] == "missing"


def test_the_rerun_completes_from_the_last_finished_step(study, capsys):
    d, _st, (parts, weights0), res = study
    run = d / "vehicles" / "freight" / "adaptive" / "run"
    assert _parts(run) == parts  # no solver case of either round recomputed
    assert (run / "rounds" / "000" / "model" / "weights.safetensors").stat().st_mtime_ns == weights0
    _every_case_once(run)
    # the test split finished before the interruption; everything from the adaptive stage on
    assert sorted(res["ran"]) == [s for s in STAGES if "/test" not in s] and res["passed"]
    assert {res["stages"][s]["action"] for s in STAGES if "/test" in s} == {"skipped"}
    st = _status(d, capsys)
    assert st["done"]
    a = st["vehicles"]["freight"]["adaptive"]
    assert a["state"] == "done" and a["rounds"] == 2 and a["stopped_by"] == "budget"
    m = json.loads((d / "study.json").read_text())
    out = m["stages"]["freight/adaptive/train"]["output"]
    assert out["n_runs"] == 16 and out["n_check"] == 5 and out["stopped_by"] == "budget"
    assert m["inputs"]["design"]["adaptive"] and m["inputs"]["design"]["rounds"]["budget"] == 16
    # train-surrogate: the adaptive dataset, calibrated on its check runs, tested on the
    # held-out test design
    from surrogate.model_io import load_model

    model = load_model(d / "vehicles" / "freight" / "model")
    ds = load_dataset(run / "dataset")
    assert model.metadata["datasets"]["train"]["sha256"] == ds.checksum == out["digest"]
    assert model.metadata["datasets"]["test"]["sha256"] == load_dataset(d / "vehicles" / "freight" / "test").checksum
    assert model.calibration.n_calibration == out["n_calibration"] == 5
    assert model.vehicle_sha256 == ds.vehicle_sha256 == m["inputs"]["vehicles"]["freight"]["vehicle_sha256"]
    assert not [p for p in d.rglob(".*") if p.is_dir()]


def test_a_second_run_does_nothing(study, inprocess_scheduler, capsys):
    d = study[0]
    capsys.readouterr()
    assert main(["study", "run", str(d / "study.toml"), "--scheduler", inprocess_scheduler,
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["ran"] == [] and {s["action"] for s in res["stages"].values()} == {"skipped"}


def test_life_and_compare_answer_from_the_adaptive_study(study, tmp_path, capsys):
    """``frog life --study`` gives the life stage's answer; ``frog compare`` finds the
    nominal passage (case 0) in the adaptive design's dataset."""
    d = study[0]
    life = json.loads((d / "life" / "life.json").read_text())
    capsys.readouterr()
    assert main(["life", "--study", str(d), "--samples", "2000", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["levels"]["99"]["life_years_quantiles"] == life["levels"]["99"]["life_years_quantiles"]
    assert main(["compare", str(d), str(d), "--json", "--out", str(tmp_path / "f")]) == 0
    cmp = json.loads(capsys.readouterr().out)
    ds = load_dataset(d / "vehicles" / "freight" / "adaptive" / "run" / "dataset")
    k = list(ds.case_ids).index(0)
    assert cmp["vehicles"]["freight"]["peak_stress_mpa_a"] == ds.peak_stress_mpa[k].tolist()
    assert cmp["levels"]["99"]["median_life_ratio"] == pytest.approx(1.0, rel=1e-12)


def test_a_larger_budget_continues_the_design_in_place(study, inprocess_scheduler, capsys):
    """budget 16 → 19: the adaptive stage is stale, and its rerun adds one round to the
    two finished ones (their parts untouched), then everything after it reruns."""
    d = study[0]
    run = d / "vehicles" / "freight" / "adaptive" / "run"
    parts = _parts(run)
    (d / "study.toml").write_text(STUDY.replace("budget = 16", "budget = 19"))
    st = _status(d, capsys)
    assert st["vehicles"]["freight"]["adaptive"]["state"] == "stale"
    assert st["vehicles"]["freight"]["generate"]["state"] == "done"
    from reliability.study.runner import run_study

    res = run_study(d / "study.toml", scheduler=inprocess_scheduler, command="frog study run (test 3)")
    assert sorted(res["ran"]) == sorted(s for s in STAGES if "/test" not in s)
    after = _parts(run)
    assert all(after[k] == v for k, v in parts.items()) and len(after) == 19
    _every_case_once(run)
    a = _status(d, capsys)["vehicles"]["freight"]["adaptive"]
    assert a["state"] == "done" and a["rounds"] == 3 and a["stopped_by"] == "budget"


def test_kill_9_in_the_adaptive_stage_then_rerun(tmp_path):
    """``frog study run`` (its own process, one local worker) killed with SIGKILL once
    round 1's first solver case is written; the rerun completes, computing none of the
    finished cases again, every case once (the kill of ``tests/test_robustness_study.py``)."""
    import os
    import signal

    from tests.test_robustness_study import _kill, _start, _wait

    d = tmp_path / "study"
    d.mkdir()
    (d / "study.toml").write_text(STUDY)
    run = d / "vehicles" / "freight" / "adaptive" / "run"
    r1 = run / "rounds" / "001" / "run" / "parts"
    try:
        proc = _start(d / "study.toml", tmp_path / "log1.txt")
        _wait(proc, tmp_path / "log1.txt", lambda: any(r1.glob("case-*")), "round 1's first case")
        _kill(proc)
        kept = _parts(run)
        assert 13 < len(kept) <= 16
        st = json.loads((d / "study.json").read_text())["stages"]
        assert "freight/adaptive/train" not in st and "freight/generate/test" in st
        proc = _start(d / "study.toml", tmp_path / "log2.txt")
        assert proc.wait(timeout=900) == 0, (tmp_path / "log2.txt").read_text()[-3000:]
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    after = _parts(run)
    assert all(after[k] == v for k, v in kept.items()) and len(after) == 16
    _every_case_once(run)
    stages = json.loads((d / "study.json").read_text())["stages"]
    assert stages["freight/adaptive/train"]["action"] == "ran"
    assert stages["freight/adaptive/train"]["output"]["stopped_by"] == "budget"
    assert (d / "report" / "report.html").is_file()
