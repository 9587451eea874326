"""The default example study (``examples/studies/default``) is the shipped data's own: its
stages recognise the shipped designs, datasets and models by their digests (done without a
run), its design stage reproduces the shipped designs bit for bit, a rerun of shipped cases
reproduces their rows (bit for bit, or to roundoff: ``ROUNDOFF``), and its life stage gives the shipped ``frog life``
answer — the regression anchor of the whole pipeline.

References: the shipped files themselves (``datasets/``, ``surrogate/models/``) and the
shipped ``frog life`` answer computed here by :func:`reliability.life.life_query` with its
defaults.  Nothing here is hard-coded: after the shipped data are regenerated (a new
solver), ``frog study run examples/studies/default`` brings the study's own stages
(validate, life, report) up to date and these tests hold again.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from highfidelity.inputs import INPUT_NAMES
from highfidelity.runs.design import load_design
from reliability.study.status import evaluate, study_config, study_status

ROOT = Path(__file__).resolve().parents[3]
DEFAULT = ROOT / "examples" / "studies" / "default"
VEHICLES = ("passenger", "freight")
RERUN = "run `frog study run examples/studies/default` (after regenerating the shipped data)"


def test_the_default_study_is_done_without_a_run():
    st = study_status(DEFAULT)
    for v in VEHICLES:
        for stage in ("design", "generate", "train-surrogate"):
            s = st["vehicles"][v][stage]
            assert s["state"] == "done" and s["reused"], (v, stage, s)
    paths = {(DEFAULT / st["vehicles"][v]["train-surrogate"]["path"]).resolve() for v in VEHICLES}
    assert paths == {ROOT / "surrogate" / "models" / v for v in VEHICLES}
    assert st["done"], f"stages not done: {st['vehicles']} {st['mix']}; {RERUN}"


def test_its_design_stage_reproduces_the_shipped_designs_bit_for_bit():
    cfg, d, m = study_config(DEFAULT)
    ctx, rows = evaluate(cfg, d, m, upto="freight/design/test")
    from reliability.study.stages import DesignStage

    for v in VEHICLES:
        for split in ("train", "test"):
            df, _digest = DesignStage(v, split)._design(ctx)  # made in memory, now
            shipped, meta = load_design(ROOT / "datasets" / v / f"{split}_design.parquet")
            assert meta["method"] == getattr(cfg, split).method and meta["seed"] == getattr(cfg, split).seed
            np.testing.assert_array_equal(df["case_id"].to_numpy(), shipped["case_id"].to_numpy())
            a = df[list(INPUT_NAMES)].to_numpy(np.float64)
            b = shipped[list(INPUT_NAMES)].to_numpy(np.float64)
            assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), (v, split)


def test_its_life_stage_gives_the_shipped_frog_life_answer():
    from reliability.life import life_query

    st = study_status(DEFAULT)
    assert st["mix"]["life"]["state"] == "done", RERUN
    got = json.loads((DEFAULT / "life" / "life.json").read_text())
    want, _ = life_query()  # frog life with every default: the shipped answer
    for k in ("format", "samples", "seed", "method", "vehicle", "sections_m", "traffic", "levels",
              "out_of_training_range_samples", "predictive_interval"):
        assert got[k] == want[k], k
    assert {v: m["weights_sha256"] for v, m in got["models"].items()} == \
        {v: m["weights_sha256"] for v, m in want["models"].items()}


def _some_cases(vehicle: str, n: int) -> list[int]:
    df, _ = load_design(ROOT / "datasets" / vehicle / "train_design.parquet")
    rng = np.random.default_rng(20)
    return sorted(int(i) for i in rng.choice(df["case_id"].to_numpy()[1:], n, replace=False))


#: How far a rerun may be from a shipped row, relative to the case's peak stress.  The
#: requirement is bit for bit; today's shipped rows were made before refactors that were
#: checked bit-identical on a few passages only, and this solver (main's as well as this
#: branch's: the same numbers) reproduces them to 9e-13 MPa (3e-14 of the peak) — roundoff,
#: not physics (a changed parameter or step moves them by 1e-6 and more).  After the shipped
#: data are regenerated the rows are this solver's own and the reruns are bit for bit.
ROUNDOFF = 1e-12


def _check(res) -> None:
    assert res["identical"] or (res["max_rel_difference"] is not None
                                and res["max_rel_difference"] <= ROUNDOFF), res["differences"][:5]


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_a_rerun_of_a_shipped_case_reproduces_its_row(vehicle, tmp_path, inprocess_scheduler):
    from reliability.study.reproduce import rerun_cases

    _check(rerun_cases(DEFAULT, vehicle, "train", _some_cases(vehicle, 1), tmp_path,
                       scheduler=inprocess_scheduler))


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_a_rerun_of_8_shipped_cases_reproduces_their_rows(vehicle, tmp_path, inprocess_scheduler):
    from reliability.study.reproduce import rerun_cases

    res = rerun_cases(DEFAULT, vehicle, "train", _some_cases(vehicle, 8), tmp_path,
                      scheduler=inprocess_scheduler)
    assert len(res["case_ids"]) == 8
    _check(res)


def test_the_other_example_studies_are_run_and_reuse_what_applies_to_them():
    """Both are run on this solver (every stage done, none stale: a solver change that
    orphans them fails here — rerun them with ``frog study run``).  fleet-empty-return:
    the CRH2 and the loaded C70 are the shipped definitions (under other labels), so their
    designs, datasets and models are the shipped ones; the empty C70's stages are the
    study's own.  elastic-baseplate: the same designs, but another turnout, so none of the
    shipped solver runs applies: its datasets and models are its own."""
    fleet = study_status(ROOT / "examples" / "studies" / "fleet-empty-return")
    assert fleet["stages"] == {"done": 20, "stale": 0, "missing": 0}, fleet["stages"]
    for v in ("crh2", "c70"):
        for stage in ("design", "generate", "train-surrogate"):
            assert fleet["vehicles"][v][stage]["state"] == "done", (v, stage)
            assert fleet["vehicles"][v][stage]["reused"]
    assert not any(s["reused"] for s in fleet["vehicles"]["c70-empty"].values())
    elastic = study_status(ROOT / "examples" / "studies" / "elastic-baseplate")
    assert elastic["stages"]["stale"] == 0 and elastic["stages"]["missing"] == 0, elastic["stages"]
    for v in VEHICLES:
        assert elastic["vehicles"][v]["design"]["reused"]
        for stage in ("generate", "train-surrogate"):
            assert elastic["vehicles"][v][stage]["state"] == "done" and not elastic["vehicles"][v][stage]["reused"]


def _example_checkout(tmp_path: Path) -> Path:
    """A copy of what the example studies read: ``examples/studies/``, ``datasets/`` and
    ``surrogate/models/`` at the same relative places (their search paths and
    ``compare_with`` hold)."""
    import shutil

    for rel in ("examples/studies", "datasets", "surrogate/models"):
        shutil.copytree(ROOT / rel, tmp_path / rel, symlinks=True)
    return tmp_path


def _snapshot(d: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(d)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(d.rglob("*"))}


@pytest.mark.parametrize("name", ["default", "elastic-baseplate", "fleet-empty-return"])
def test_a_run_with_nothing_to_do_writes_nothing(name, tmp_path):
    """``frog study run`` on a committed example study (done, its stages made by an earlier
    solver of the same numbers: the lineage) runs nothing and leaves the directory as it
    was: ``study.json`` byte for byte (no command appended, no action or solver digest
    rewritten), no file added or touched; the study is still done."""
    from reliability.study.runner import run_study

    d = _example_checkout(tmp_path) / "examples" / "studies" / name
    manifest = (d / "study.json").read_bytes()
    before = _snapshot(d)
    res = run_study(d / "study.toml", command="frog study run (test)")
    assert res["ran"] == [] and set(s["action"] for s in res["stages"].values()) <= {"skipped", "reused"}
    assert (d / "study.json").read_bytes() == manifest
    assert _snapshot(d) == before
    assert study_status(d)["done"]
