"""Solvers with the same numbers (highfidelity/lineage.py).

Reference: the committed example study (examples/studies/default), whose every stage was
made by this tree's solver.  Under another solver digest it is stale; with that digest
recorded as giving this solver's numbers it is done again, stage for stage — while the
lineage file itself refuses what would make the relation wrong (a cycle, a digest listed
twice, an entry without evidence).
"""
from __future__ import annotations

from pathlib import Path

import pytest

import highfidelity
from highfidelity import lineage
from highfidelity.params import ParameterError

ROOT = Path(__file__).resolve().parents[2]
A, B, C = "a" * 64, "b" * 64, "c" * 64


def _entry(new, old, evidence="regression passages bit-identical"):
    return f'[[same_numbers]]\ndigest = "{new}"\nas = "{old}"\nevidence = "{evidence}"\n'


def _clear_caches():
    """Every per-process cache that holds a numbers digest."""
    from highfidelity.solver import table_cache
    from reliability.study import keys

    lineage.lineage.cache_clear()
    keys._versions.cache_clear()
    table_cache._process_versions.cache_clear()


@pytest.fixture
def lineage_file(tmp_path):
    """A copy of the packaged lineage file in its place, for the test to change; the
    caches that hold a numbers digest are cleared before and after (after the test's own
    monkeypatches are undone)."""
    path = tmp_path / "solver_lineage.toml"
    path.write_text(lineage._path().read_text())
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(lineage, "_path", lambda: path)
        _clear_caches()
        yield path
    _clear_caches()


def test_the_packaged_lineage_reads_and_maps_this_solver_to_a_digest():
    """The shipped file parses; this solver's numbers digest is a SHA-256 (itself when no
    entry names it)."""
    lineage.lineage.cache_clear()
    table = lineage.lineage()
    d = lineage.current_numbers_digest()
    assert len(d) == 64 and (d == highfidelity.solver_source_digest()) == (highfidelity.solver_source_digest() not in table)


def test_chains_end_at_the_earliest_solver(lineage_file):
    lineage_file.write_text(_entry(C, B) + _entry(B, A))
    assert lineage.numbers_digest(C) == A and lineage.numbers_digest(B) == A
    assert lineage.numbers_digest(A) == A and lineage.numbers_digest(None) is None
    assert lineage.same_numbers(C, B) and lineage.same_numbers(A, C)
    assert not lineage.same_numbers(A, "d" * 64) and not lineage.same_numbers(None, A)


@pytest.mark.parametrize("text, match", [
    (_entry(A, B) + _entry(B, A), "cycle"),
    (_entry(A, B) + _entry(A, C), "listed twice"),
    (_entry(A, A), "two different"),
    (_entry(A, "b" * 10), "two different"),
    (_entry(A, B, evidence=""), "evidence"),
    ("[[same_numbers\n", "not valid TOML"),
])
def test_a_wrong_lineage_is_refused(lineage_file, text, match):
    lineage_file.write_text(text)
    with pytest.raises(ParameterError, match=match):
        lineage.lineage()


def test_the_command_adds_an_entry_once_and_only_with_the_proof(lineage_file, capsys, monkeypatch):
    """``python -m highfidelity.digest --same-numbers-as OLD --bit-identical --evidence …``
    writes this solver → OLD; without --bit-identical or evidence it is a usage line, a
    second entry for this solver or one that would close a cycle is refused."""
    from highfidelity.digest import main

    monkeypatch.setattr(highfidelity, "solver_source_digest", lambda: B)
    assert main(["--same-numbers-as", A, "--evidence", "compare: equal"]) == 2
    assert "usage" in capsys.readouterr().err
    assert main(["--same-numbers-as", A, "--bit-identical"]) == 2
    capsys.readouterr()
    assert main(["--same-numbers-as", A, "--bit-identical", "--evidence", "compare: all equal"]) == 0
    assert "gives the numbers of" in capsys.readouterr().out
    assert lineage.numbers_digest(B) == A and 'evidence = "compare: all equal"' in lineage_file.read_text()
    before = lineage_file.read_text()
    assert main(["--same-numbers-as", C, "--bit-identical", "--evidence", "x"]) == 2
    assert "already has an entry" in capsys.readouterr().err
    monkeypatch.setattr(highfidelity, "solver_source_digest", lambda: A)
    assert main(["--same-numbers-as", B, "--bit-identical", "--evidence", "x"]) == 2
    assert "cycle" in capsys.readouterr().err
    assert lineage_file.read_text() == before


@pytest.mark.skipif(not (ROOT / "examples/studies/default/study.json").is_file(),
                    reason="the example studies are not in this checkout")
def test_a_study_made_by_a_solver_with_the_same_numbers_stays_done(lineage_file, monkeypatch):
    """The committed default study under a changed solver digest: every stage that names
    the solver is stale; with the new digest recorded as giving the old numbers, the study
    is done again (its shipped datasets, too, are found as this solver's)."""
    from reliability.study.status import study_status

    study = ROOT / "examples/studies/default"
    real = highfidelity.solver_source_digest()
    assert study_status(study)["done"]
    monkeypatch.setattr(highfidelity, "solver_source_digest", lambda: C)
    _clear_caches()
    st = study_status(study)
    assert not st["done"] and st["stages"]["stale"] > 0
    lineage_file.write_text(lineage_file.read_text() + "\n" + _entry(C, real))
    _clear_caches()
    st = study_status(study)
    assert st["done"] and st["stages"]["stale"] == 0
