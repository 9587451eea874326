"""``kill -9`` of ``frog study run`` loses nothing finished: once during generate, once
during the training, then a rerun completes with every case exactly once.

A one-vehicle tiny study (the loaded C70, 11 + 1 training and 4 test runs of shortened
passages, ``tests.passages.SHORT``) is run by a real ``frog study run --workers 1`` in its
own process group.  It is killed (SIGKILL to the driver alone; its local worker dies with
it, ``tests/test_robustness_runs.py``) after its first finished solver case, and again
when it logs the start of the training; the third run completes — in this process
(:func:`reliability.study.runner.run_study`, what ``frog study run`` calls), on a cluster
of one worker thread here, so that its spot check and report reuse the solver this
process has already built instead of building it in two more processes.

References: the design (every case exactly once, by id and inputs; the parts finished
before a kill are kept, same inode and mtime), the manifest (it never claims a stage
whose output is not complete), and the stage graph (the last run reruns only what was
not finished: no finished case or stage is recomputed).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from highfidelity.inputs import INPUT_NAMES
from highfidelity.runs.dataset import load_dataset
from highfidelity.runs.design import load_design
from highfidelity.runs.generate import PARTS_DIR

from .passages import settings_toml

STUDY = """\
[study]
name = "killed"
[vehicles]
freight = "freight"
[traffic]
freight = 1500
[design.train]
n = 11
method = "lhs"
seed = 7
spread = 1.5
[design.test]
n = 4
method = "lhs"
seed = 8
{solver}[surrogate]
trials = 1
ensemble = 3
max_epochs = 400
distill_samples = 512
baselines = false
learning_curve = false
calibration_fraction = 0
[validate]
spot_checks = 1
stress_rel_error_p95 = 1.0
stress_rel_error_max = 1.0
life_log10_error_max = 10.0
[life]
samples = 1000
interval_samples = 0
[report]
samples = 1000
box_samples = 100
sobol_samples = 16
interval_samples = 0
""".format(solver=settings_toml(table="solver"))
CLI = "import sys; from reliability.cli import main; sys.exit(main(sys.argv[1:]))"


def _start(study: Path, log_path: Path) -> subprocess.Popen:
    argv = [sys.executable, "-c", CLI, "-v", "study", "run", str(study), "--workers", "1"]
    with open(log_path, "w") as log:  # the child keeps its own copy of the descriptor
        return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _wait(proc, log_path: Path, done, what: str, timeout: float = 600) -> None:
    deadline = time.monotonic() + timeout
    while not done():
        assert proc.poll() is None, f"ended before {what}: " + log_path.read_text()[-3000:]
        assert time.monotonic() < deadline, f"no {what} in time"
        time.sleep(0.05)


def _kill(proc) -> None:
    os.kill(proc.pid, signal.SIGKILL)  # the driver alone, as kill -9 PID
    proc.wait()
    deadline = time.monotonic() + 30
    while True:  # its worker dies with it
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return
        assert time.monotonic() < deadline, "the killed driver's worker outlived it"
        time.sleep(0.1)


def _parts(d: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(d)): (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in d.glob(f"vehicles/freight/*/{PARTS_DIR}/case-*")}


def _stages(d: Path) -> dict:
    p = d / "study.json"
    return json.loads(p.read_text())["stages"] if p.is_file() else {}


def test_kill_9_during_generate_and_during_training_then_rerun(tmp_path, inprocess_scheduler):
    d = tmp_path / "study"
    d.mkdir()
    study = d / "study.toml"
    study.write_text(STUDY)
    train_parts = d / "vehicles" / "freight" / "train" / PARTS_DIR
    try:
        # 1. killed during generate, after its first finished case
        proc = _start(study, tmp_path / "log1.txt")
        _wait(proc, tmp_path / "log1.txt", lambda: any(train_parts.glob("case-*")), "finished case")
        _kill(proc)
        kept = _parts(d)
        assert 1 <= len(kept) < 12
        assert not (d / "vehicles" / "freight" / "train" / "manifest.json").exists()
        assert not any(k.startswith("freight/generate") for k in _stages(d))
        # 2. killed during the training (the driver logs the stage's start at INFO)
        log2 = tmp_path / "log2.txt"
        proc = _start(study, log2)
        _wait(proc, log2, lambda: "running freight/train-surrogate" in log2.read_text(), "training")
        _kill(proc)
        assert all(_parts(d)[k] == v for k, v in kept.items())  # finished cases kept
        assert {"freight/generate/train", "freight/generate/test"} <= set(_stages(d))
        assert "freight/train-surrogate" not in _stages(d)
        assert not (d / "vehicles" / "freight" / "model").exists()
        parts2 = _parts(d)
        made = {k: s for k, s in _stages(d).items() if "/generate/" in k or "/design/" in k}
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    # 3. the rerun completes, computing nothing that was finished
    from reliability.study.runner import run_study

    res = run_study(study, scheduler=inprocess_scheduler, command="frog study run (test)")
    assert res["passed"] and "freight/train-surrogate" in res["ran"]
    assert _parts(d) == parts2  # no case recomputed
    stages = _stages(d)
    # this run found them done; their records stay those of the run that made them
    assert {res["stages"][k]["action"] for k in made} == {"skipped"}
    assert {k: stages[k] for k in made} == made
    assert stages["freight/train-surrogate"]["action"] == "ran"
    for split in ("train", "test"):
        df, _ = load_design(d / "vehicles" / "freight" / f"{split}_design.parquet")
        ds = load_dataset(d / "vehicles" / "freight" / split)
        ids = sorted([int(i) for i in ds.case_ids] + [int(f["case_id"]) for f in ds.failures])
        assert ids == sorted(int(i) for i in df["case_id"])
        assert len(list((d / "vehicles" / "freight" / split / PARTS_DIR).glob("case-*"))) == len(ids)
        by_id = df.set_index("case_id")
        for k, cid in enumerate(ds.case_ids):
            np.testing.assert_array_equal(ds.inputs[k], by_id.loc[cid, list(INPUT_NAMES)].to_numpy(float))
    assert (d / "report" / "report.html").is_file()
    assert not [p for p in d.rglob(".*") if p.is_dir()]
