"""Bad study files: one line naming the key and what is allowed, exit code 2, nothing written.

Each case is a valid study file with one thing wrong; the reference is the file itself
(which key was broken) and the study directory, which must hold nothing after the refusal
(no manifest, no designs, no run directory).  The valid base file loads (checked first),
so every refusal comes from the one broken key.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from highfidelity.params import ParameterError
from reliability.cli import main
from reliability.study.config import load_study

BASE = """\
[study]
name = "t"
[vehicles]
passenger = "passenger"
freight = "freight"
[traffic]
passenger = 640
freight = 1500
[design.train]
n = 64
method = "sobol"
seed = 1
spread = 1.5
[design.test]
n = 4
method = "lhs"
seed = 2
[surrogate]
trials = 1
ensemble = 2
"""


def _write(tmp_path: Path, text: str) -> Path:
    d = tmp_path / "study"
    d.mkdir(exist_ok=True)
    (d / "study.toml").write_text(text)
    return d / "study.toml"


def _replace(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new)


def test_the_base_study_loads(tmp_path):
    cfg = load_study(_write(tmp_path, BASE))
    assert cfg.vehicle_names == ("passenger", "freight")
    assert cfg.traffic == {"passenger": 640.0, "freight": 1500.0}
    assert cfg.train.include_nominal and not cfg.test.include_nominal
    assert cfg.turnout.point_geometry_path is None and cfg.point_rail is None


CASES = [
    # (file text, the error's start, something the line must also say)
    (BASE + "[surogate]\n", "study file: unknown key 'surogate'", "did you mean 'surrogate'"),
    (_replace("trials = 1", "trails = 1"), "surrogate: unknown key 'trails'", "did you mean 'trials'"),
    (BASE.replace('[study]\nname = "t"', '[study]\nname = "t"\nnmae = "x"'), "study: unknown key 'nmae'",
     "did you mean 'name'"),
    (_replace("[vehicles]", "[turnout]\nplate_pad_vertical_stifness_n_per_m = 3e7\n[vehicles]"),
     "turnout: unknown key 'plate_pad_vertical_stifness_n_per_m'",
     "did you mean 'plate_pad_vertical_stiffness_n_per_m'"),
    (_replace("[vehicles]", "[turnout]\nplate_pad_vertical_stiffness_n_per_m = -1\n[vehicles]"),
     "turnout.plate_pad_vertical_stiffness_n_per_m: -1 is out of range", "(0, inf]"),
    (_replace("[vehicles]", "[turnout]\npoint_rail = \"nope.toml\"\n[vehicles]"),
     "turnout.point_rail: file 'nope.toml' not found", "relative to the study file"),
    (_replace("[vehicles]", "[turnout]\nbase = \"my_turnout.toml\"\n[vehicles]"),
     "turnout.base: file 'my_turnout.toml' not found", ""),
    (_replace("[vehicles]", "[solver]\ndt_s = 1\n[vehicles]"), "solver: settings.dt_s: 1 is out of range", ""),
    (_replace("[vehicles]", "[solver]\ncycle_flor_mpa = 1\n[vehicles]"), "solver: unknown key 'cycle_flor_mpa'",
     "did you mean 'cycle_floor_mpa'"),
    (_replace('freight = "freight"\n', 'freight = "frieght"\n'), "vehicles.freight: unknown vehicle 'frieght'",
     "did you mean 'freight'"),
    (_replace('freight = "freight"\n', 'freight = "wagon.toml"\n'), "vehicles.freight:", ""),
    (_replace("freight = 1500", "freight = 1500\ntram = 10"),
     "traffic.tram: vehicle 'tram' is not defined in [vehicles]", "defined: passenger, freight"),
    (_replace("freight = 1500", ""), "traffic: no vehicles per day for freight", "share > 0"),
    (_replace("freight = 1500", "freight = 0"), "traffic.freight: 0 is out of range (0, 1e+07]", ""),
    (_replace("freight = 1500", "freight = -5"), "traffic.freight: -5 is out of range (0, 1e+07]", ""),
    (_replace("n = 64", "n = 4"), "design.train.n: 4 gives 5 training runs", "the surrogate needs at least 8"),
    (_replace("n = 64", "n = 9"), "design.train.n: 9 gives 10 training runs, 2 of them for the calibration",
     "a 90 % interval needs at least 9"),
    (_replace("n = 4\n", "n = 1\n"), "design.test.n: 1 held-out runs", "at least 2"),
    (_replace('method = "lhs"', 'method = "lsh"'), "design.test.method: unknown method 'lsh'",
     "did you mean 'lhs'"),
    (_replace("spread = 1.5", "spread = 0.5"), "design.train.spread: 0.5 is out of range [1, 4]", ""),
    (_replace("[design.train]", "[design]\nadaptive = 1\n[design.train]"), "design.adaptive:",
     "expected true or false"),
    (_replace("[design.train]", "[design]\nadaptive = true\n[design.rounds]\nbatchsize = 4\n"
                                "[design.train]"), "design.rounds: unknown key 'batchsize'",
     "did you mean 'batch'"),
    (_replace("[design.train]", "[design]\nadaptive = true\n[design.rounds]\ninitial = 8\n"
                                "check_initial = 5\n[design.train]"),
     "design.rounds.check_initial: 5 check runs cannot calibrate a 90 % interval", "at least 9"),
    (_replace("[design.train]", "[design]\nadaptive = true\n[design.rounds]\ninitial = 4\n"
                                "[design.train]"), "design.rounds.initial: 4 is out of range", ""),
    (_replace("[design.train]", "[design]\nadaptive = true\n[design.rounds]\ninitial = 8\n"
                                "check_initial = 9\nbudget = 17\n[design.train]"),
     "design.rounds.budget: 17 is out of range [18,", ""),
    (_replace("[design.train]", "[design]\nadaptive = true\n[design.rounds]\ncheck_error = 2\n"
                                "[design.train]"), "design.rounds.check_error: 2 is out of range [0, 1]", ""),
    (BASE + "[artifacts]\nsearch = [\"no/such/dir\"]\n", "artifacts.search: directory 'no/such/dir' not found", ""),
    (BASE + "[report]\ncompare_with = \"../elsewhere\"\n", "report.compare_with: study directory '../elsewhere'",
     "not found"),
    (BASE + "[life]\nsamples = 10\n", "life.samples: 10 is out of range", ""),
    (BASE + "[report]\npf_samples = 5\n", "report.pf_samples: 5 is out of range [100, 1e+08]", ""),
    (BASE + "[report]\npf_samles = 5000\n", "report: unknown key 'pf_samles'", "did you mean 'pf_samples'"),
    (BASE + "[life]\ncycle_definiton = \"peak\"\n", "life: unknown key 'cycle_definiton'",
     "did you mean 'cycle_definition'"),
    (BASE + "[validate]\nstress_p95 = 0.03\n", "validate: unknown key 'stress_p95'",
     "did you mean 'stress_rel_error_p95'"),
]


@pytest.mark.parametrize("text,start,also", CASES)
def test_bad_study_file_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, text, start, also):
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError) as exc:
        load_study(path)
    msg = str(exc.value)
    assert msg.startswith(start) and also in msg, msg
    before = sorted(p.name for p in path.parent.iterdir())
    capsys.readouterr()
    rc = main(["study", "run", str(path), "--workers", "1"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err == f"frog: error: {msg}\n"
    assert sorted(p.name for p in path.parent.iterdir()) == before == ["study.toml"]
    out = tmp_path / "elsewhere-out"
    assert main(["study", "run", str(path), "--out", str(out)]) == 2
    assert not out.exists()


def test_report_pf_samples_reaches_the_report_and_leaves_other_keys_alone(tmp_path):
    """[report] pf_samples: parsed, in the report stage's key where set; unset, the key's
    report settings are what they were before the setting existed (no study goes stale)."""
    from reliability.study.keys import report_inputs

    plain = load_study(_write(tmp_path, BASE))
    assert plain.report.pf_samples is None and "pf_samples" not in plain.report.to_dict()
    set_ = load_study(_write(tmp_path, BASE + "[report]\npf_samples = 50000\n"))
    assert set_.report.pf_samples == 50000
    a = report_inputs({}, {}, plain, None)
    b = report_inputs({}, {}, set_, None)
    assert "pf_samples" not in a["report"] and b["report"]["pf_samples"] == 50000


def test_an_adaptive_study_loads_its_rounds(tmp_path):
    """``[design] adaptive = true``: the rounds' settings as written, the others at
    ``frog adapt``'s defaults; the training design's sizes are not checked (an adaptive
    design replaces it), the stages replace design/train and generate/train by adaptive."""
    from reliability.study.stages import build_stages

    cfg = load_study(_write(tmp_path, _replace(
        "[design.train]\nn = 64", "[design]\nadaptive = true\n[design.rounds]\ninitial = 8\n"
        "check_initial = 9\nbudget = 40\ncheck_error = 0\n[design.train]\nn = 4")))
    assert cfg.adaptive and cfg.rounds.initial == 8 and cfg.rounds.budget == 40
    assert cfg.rounds.batch == 32 and cfg.rounds.median_life_halfwidth == 0.05
    assert cfg.rounds.stop_rules().check_rel_error is None
    ids = [s.id for s in build_stages(cfg)]
    assert "passenger/adaptive/train" in ids and "passenger/design/test" in ids
    assert not [i for i in ids if i.endswith(("design/train", "generate/train"))]


def test_missing_study_file_and_status_of_a_non_study(tmp_path, capsys):
    assert main(["study", "run", str(tmp_path / "none.toml")]) == 2
    assert capsys.readouterr().err.startswith("frog: error: study ")
    assert main(["study", "status", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a study directory" in err
    assert list(tmp_path.iterdir()) == []


def test_workers_with_scheduler_and_a_foreign_out_are_refused(tmp_path, capsys):
    path = _write(tmp_path, BASE)
    rc = main(["study", "run", str(path), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"])
    assert rc == 2 and "--workers" in capsys.readouterr().err
    other = tmp_path / "other"
    other.mkdir()
    (other / "study.toml").write_text(BASE)
    (other / "study.json").write_text('{"format": "frog-fatigue/study/1", "study_file": "study.toml"}')
    rc = main(["study", "run", str(path), "--out", str(other)])
    err = capsys.readouterr().err
    assert rc == 2 and "holds the study of" in err and err.count("\n") == 1
    assert sorted(p.name for p in other.iterdir()) == ["study.json", "study.toml"]
