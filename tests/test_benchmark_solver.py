"""benchmarks/solver.py's ``--baseline-tree``: another checkout's default passage timed in
its own process, alternating with this tree's configurations (issue 21: the solver as the
issue measured it, side by side with the fast one on the same machine)."""
from __future__ import annotations

import importlib.util
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _script(name: str):
    """benchmarks/<name>.py as a module (the scripts are no package)."""
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _bench():
    return _script("solver")


def _ab():
    return _script("solver_ab")


def test_a_directory_without_the_package_is_refused_in_one_line(tmp_path):
    with pytest.raises(SystemExit) as err:
        _bench().Baseline(str(tmp_path), "passenger")
    msg = str(err.value)
    assert msg.startswith("--baseline-tree: ") and "highfidelity" in msg and "\n" not in msg


@pytest.mark.slow
def test_the_baseline_child_runs_that_trees_default_passage(tmp_path, monkeypatch):
    """This checkout as its own baseline: the child's nominal passage has the default
    configuration's steps and the same critical peak, to the bit, as the passage run here
    (the child imports the tree's package, not some other one)."""
    from highfidelity.solver.runner import Solver
    from highfidelity.vehicle.case import Case

    monkeypatch.setenv("FROG_CACHE_DIR", str(tmp_path))
    base = _bench().Baseline(str(ROOT), "passenger")
    try:
        reply = base.run()
    finally:
        base.close()
    p = Solver("passenger").run(Case.nominal("passenger"))
    assert reply["steps"] == p.meta["steps"] == 20160
    assert reply["max_peak_stress_mpa"] == float(p.peak_stress_mpa[p.critical_index])
    assert np.isfinite(reply["run_cpu_s"]) and reply["run_cpu_s"] > 0.0


def test_solver_ab_refuses_a_directory_without_the_package_in_one_line(tmp_path):
    with pytest.raises(SystemExit) as err:
        _ab().import_tree(str(tmp_path), str(tmp_path / "work"))
    msg = str(err.value)
    assert msg.startswith("--tree: ") and "highfidelity" in msg and "\n" not in msg


@pytest.mark.slow
def test_solver_ab_runs_another_trees_solver_in_this_process(tmp_path, monkeypatch):
    """This checkout against a renamed copy of itself in one process: both passages give
    the same critical peak to the bit (the copy is the same solver, imported apart: its
    modules are the alias's, not this tree's), and a ratio per pair."""
    import sys

    monkeypatch.setenv("FROG_CACHE_DIR", str(tmp_path / "cache"))
    ab = _ab()
    other = ab.import_tree(str(ROOT), str(tmp_path))
    try:
        assert other.__name__ == ab.ALIAS and other.__file__.startswith(str(tmp_path))
        res = ab.compare(other, "passenger", 1)
        assert sys.modules[ab.ALIAS + ".solver.runner"].__file__.startswith(str(tmp_path))
    finally:
        sys.path.remove(str(tmp_path))
        for name in [m for m in sys.modules if m == ab.ALIAS or m.startswith(ab.ALIAS + ".")]:
            del sys.modules[name]
    assert res["same_peak"] and len(res["ratios"]) == 1 and res["ratios"][0] > 0.0
