"""Rare-event estimators against OpenTURNS on exact problems: prints JSON.

Problems (standard normal space, exact Pf known): linear limit states with β = 3 and
β = 4.5 in 7 dimensions, R–S (lognormal resistance, normal load; Pf by quadrature), and
the four-branch series system with c = 6 and c = 7 (Pf 4.4573e-3, 2.2228e-3).

Methods: ours — mixture importance sampling over multi-start FORM
(``reliability.rare_events.importance_sampling``), subset simulation (N = 2000 per
level); OpenTURNS (optional: ``pip install -e '.[bench]'``) — FORM (Abdo–Rackwitz) then
importance sampling at its design point (started at u = 0.1·1: on the symmetric
four-branch system ∇g(0) = 0), SubsetSampling (N = 2000 per level), and
NAIS (nonparametric adaptive IS) and StandardSpaceCrossEntropyImportanceSampling where
they run.

Each method is run ``--reps`` times (seeds 0..reps-1) at a fixed budget; reported:
mean estimate / exact, the empirical CoV over the seeds (around the exact Pf), the mean
CoV the method reports, the coverage of its 95 % interval where it has one, the mean
number of limit-state calls, and the calls to reach a 10 % CoV:
``search + sampling · (CoV_emp / 0.1)²`` (the search — FORM — is not repeated).

Run: ``python benchmarks/rare_events.py [--reps 40]``.
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time

import numpy as np
from scipy import integrate, stats

from reliability.rare_events import importance_sampling, subset_simulation

D = 7
ALPHA = np.arange(1.0, D + 1.0) / np.linalg.norm(np.arange(1.0, D + 1.0))
_R = stats.lognorm(s=0.1, scale=200.0)
_S = stats.norm(120.0, 15.0)
PF_RS = integrate.quad(lambda s: _R.cdf(s) * _S.pdf(s), 0, 400, epsabs=1e-14, limit=200)[0]


def _linear(beta):
    return lambda u: beta - u @ ALPHA


def _rs(u):
    return 200.0 * np.exp(0.1 * u[:, 0]) - (120.0 + 15.0 * u[:, 1])


def _four(c):
    k = c / math.sqrt(2.0)

    def g(u):
        x1, x2 = u[:, 0], u[:, 1]
        a = 3.0 + 0.1 * (x1 - x2) ** 2
        s = (x1 + x2) / math.sqrt(2.0)
        return np.minimum.reduce([a - s, a + s, (x1 - x2) + k, (x2 - x1) + k])
    return g


PROBLEMS = {
    "linear_beta3": (_linear(3.0), D, float(stats.norm.cdf(-3.0))),
    "linear_beta4.5": (_linear(4.5), D, float(stats.norm.cdf(-4.5))),
    "R-S": (_rs, 2, PF_RS),
    "four_branch_c6": (_four(6.0), 2, 4.4573e-3),
    "four_branch_c7": (_four(7.0), 2, 2.2228e-3),
}
N_IS = 2000
N_SUS = 2000


def _summary(runs, exact):
    pf = np.array([r["pf"] for r in runs])
    emp = float(np.sqrt(np.mean((pf / exact - 1.0) ** 2)))
    calls = float(np.mean([r["calls"] for r in runs]))
    search = float(np.mean([r.get("search_calls", 0) for r in runs]))
    out = {"mean_pf_over_exact": float(pf.mean() / exact), "cov_empirical": emp,
           "cov_reported_mean": _f(np.mean([r["cov"] for r in runs])),
           "calls_mean": calls,
           "calls_for_10pct_cov": search + (calls - search) * (emp / 0.1) ** 2,
           "wall_s_mean": float(np.mean([r["wall_s"] for r in runs]))}
    if all("ci" in r for r in runs):
        out["coverage_95"] = float(np.mean([r["ci"][0] <= exact <= r["ci"][1] for r in runs]))
    if any(r.get("warnings") for r in runs):
        out["runs_with_warnings"] = int(sum(bool(r.get("warnings")) for r in runs))
    return out


def _f(v):
    v = float(v)
    return v if math.isfinite(v) else None


def ours_is(g, d, seed):
    r = importance_sampling(g, d, N_IS, seed=seed)
    return {"pf": r.pf, "cov": r.cov, "calls": r.n_evaluations, "ci": (r.ci_low, r.ci_high),
            "search_calls": r.n_evaluations - N_IS, "warnings": list(r.warnings)}


def ours_subset(g, d, seed):
    r = subset_simulation(g, d, N_SUS, seed=seed)
    return {"pf": r.pf, "cov": r.cov, "calls": r.n_evaluations, "ci": (r.ci_low, r.ci_high)}


class _Counted:
    """Counts the points OpenTURNS evaluates (its own call counters stay at 0 where an
    algorithm works on a copy of the function)."""

    def __init__(self, g):
        self.g, self.calls = g, 0

    def __call__(self, x):
        x = np.asarray(x)
        self.calls += x.shape[0]
        return np.asarray(self.g(x))[:, None]


def _ot_event(ot, g, d):
    counted = _Counted(g)
    fun = ot.PythonFunction(d, 1, func_sample=counted)
    dist = ot.Normal(d)
    y = ot.CompositeRandomVector(fun, ot.RandomVector(dist))
    return counted, dist, ot.ThresholdEvent(y, ot.LessOrEqual(), 0.0)


def ot_form_is(ot, g, d, seed):
    ot.RandomGenerator.SetSeed(seed)
    fun, dist, event = _ot_event(ot, g, d)
    # started off the origin: on the symmetric four-branch system ∇g(0) = 0
    solver = ot.AbdoRackwitz()
    solver.setStartingPoint(ot.Point(d, 0.1))
    form = ot.FORM(solver, event)
    form.run()
    search = fun.calls
    u_star = form.getResult().getStandardSpaceDesignPoint()
    exp = ot.ImportanceSamplingExperiment(ot.Normal(u_star, ot.Point(d, 1.0), ot.CorrelationMatrix(d)))
    algo = ot.ProbabilitySimulationAlgorithm(event, exp)
    algo.setBlockSize(N_IS)
    algo.setMaximumOuterSampling(1)
    algo.run()
    r = algo.getResult()
    p, sd = r.getProbabilityEstimate(), r.getStandardDeviation()
    return {"pf": p, "cov": r.getCoefficientOfVariation(), "calls": fun.calls,
            "search_calls": search, "ci": (p - 1.96 * sd, p + 1.96 * sd)}


def ot_subset(ot, g, d, seed):
    ot.RandomGenerator.SetSeed(seed)
    fun, _, event = _ot_event(ot, g, d)
    algo = ot.SubsetSampling(event)
    algo.setConditionalProbability(0.1)
    algo.setBlockSize(100)
    algo.setMaximumOuterSampling(N_SUS // 100)
    algo.run()
    r = algo.getResult()
    p, sd = r.getProbabilityEstimate(), r.getStandardDeviation()
    return {"pf": p, "cov": r.getCoefficientOfVariation(), "calls": fun.calls,
            "ci": (p - 1.96 * sd, p + 1.96 * sd)}


def ot_nais(ot, g, d, seed):
    ot.RandomGenerator.SetSeed(seed)
    fun, _, event = _ot_event(ot, g, d)
    algo = ot.NAIS(event, 0.1)
    algo.setMaximumOuterSampling(N_IS // 100)
    algo.setBlockSize(100)
    algo.run()
    r = algo.getResult()
    return {"pf": r.getProbabilityEstimate(), "cov": r.getCoefficientOfVariation(),
            "calls": fun.calls}


def ot_cross_entropy(ot, g, d, seed):
    ot.RandomGenerator.SetSeed(seed)
    fun, _, event = _ot_event(ot, g, d)
    algo = ot.StandardSpaceCrossEntropyImportanceSampling(event, 0.1)
    algo.setMaximumOuterSampling(N_IS // 100)
    algo.setBlockSize(100)
    algo.run()
    r = algo.getResult()
    return {"pf": r.getProbabilityEstimate(), "cov": r.getCoefficientOfVariation(),
            "calls": fun.calls}


def _timed(fn, *a):
    t = time.perf_counter()
    out = fn(*a)
    out["wall_s"] = time.perf_counter() - t
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=40)
    args = ap.parse_args(argv)
    logging.disable(logging.WARNING)  # the warnings are counted in the output instead
    try:
        import openturns as ot
    except ImportError:
        ot = None
    methods = {"ours_mixture_is": lambda g, d, s: ours_is(g, d, s),
               "ours_subset": lambda g, d, s: ours_subset(g, d, s)}
    if ot is not None:
        methods.update({
            "openturns_form_is": lambda g, d, s: ot_form_is(ot, g, d, s),
            "openturns_subset": lambda g, d, s: ot_subset(ot, g, d, s),
            "openturns_nais": lambda g, d, s: ot_nais(ot, g, d, s),
            "openturns_cross_entropy_is": lambda g, d, s: ot_cross_entropy(ot, g, d, s),
        })
    result = {"reps": args.reps, "n_is": N_IS, "n_subset_per_level": N_SUS,
              "openturns": None if ot is None else ot.__version__, "problems": {}}
    for name, (g, d, exact) in PROBLEMS.items():
        block = {"d": d, "exact_pf": exact}
        for mname, fn in methods.items():
            try:
                runs = [_timed(fn, g, d, s) for s in range(args.reps)]
                block[mname] = _summary(runs, exact)
            except Exception as exc:  # an OpenTURNS algorithm that does not run here
                block[mname] = {"error": f"{type(exc).__name__}: {str(exc).splitlines()[0][:200]}"}
        result["problems"][name] = block
        print(f"{name} done", file=sys.stderr, flush=True)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
