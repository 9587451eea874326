"""Coverage of the rare-event estimators' 95 % intervals over many seeds (slow tier).

Each case is an exact problem (tests/reliability/test_rare_events.py: linear limit states
with β = 3 and β = 4.5 in 7 standard normals, R–S with a lognormal resistance by
quadrature, the four-branch series system with c = 6 and 7).  Over 300 seeds the
fraction of intervals that contain the exact Pf must lie within ±3 points of the
nominal 95 % (the binomial standard error at 300 seeds is 1.26 points).
"""
import numpy as np
import pytest

from reliability.rare_events import importance_sampling, subset_simulation

from .test_rare_events import (
    D,
    PF_FOUR,
    PF_LINEAR,
    PF_LINEAR_45,
    PF_RS,
    four_branch,
    g_linear,
    g_linear_45,
    g_rs_fast,
)

pytestmark = pytest.mark.slow

SEEDS = 300
PROBLEMS = {
    "linear-beta3": (g_linear, D, PF_LINEAR),
    "linear-beta4.5": (g_linear_45, D, PF_LINEAR_45),
    "R-S": (g_rs_fast, 2, PF_RS),
    "four-branch-6": (four_branch(6), 2, PF_FOUR[6]),
    "four-branch-7": (four_branch(7), 2, PF_FOUR[7]),
}


def _coverage(runs, exact):
    return float(np.mean([r.ci_low <= exact <= r.ci_high for r in runs]))


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_importance_sampling_coverage(name):
    """Mixture IS (multi-start FORM, n = 2000): coverage of the exact Pf within
    95 ± 3 %, no run warns (no false alarm of an uncovered region), and the mean
    estimate is within 2 % of exact.  (At n = 1000 the four-branch c = 7 case covers
    92 %: the weighted estimator's skew makes the normal interval miss low.)"""
    g, d, exact = PROBLEMS[name]
    runs = [importance_sampling(g, d, 2000, seed=s) for s in range(SEEDS)]
    assert abs(_coverage(runs, exact) - 0.95) <= 0.03
    assert not any(r.warnings for r in runs)
    assert abs(np.mean([r.pf for r in runs]) / exact - 1) < 0.02


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_subset_simulation_coverage(name):
    """Subset simulation (N = 2000 per level, p0 = 0.1): coverage of the exact Pf within
    95 ± 3 %, and the mean reported CoV within 15 % of the seeds' spread."""
    g, d, exact = PROBLEMS[name]
    runs = [subset_simulation(g, d, 2000, seed=s) for s in range(SEEDS)]
    assert abs(_coverage(runs, exact) - 0.95) <= 0.03
    pf = np.array([r.pf for r in runs])
    spread = float(np.sqrt(np.mean((pf / exact - 1) ** 2)))
    assert abs(np.mean([r.cov for r in runs]) / spread - 1) < 0.15
