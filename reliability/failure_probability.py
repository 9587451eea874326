"""P(life < target) on the surrogate, by Monte Carlo or a rare-event method.

What ``frog life --target-years T --pf-method auto|mc|is|subset`` answers, per survival
level: the probability that the rail's life (the first section to fail) under the
traffic is below T years, with its interval, the method and the number of surrogate
evaluations.

The limit state lives in the standard-normal inputs of every vehicle of the traffic
(7 per vehicle: 7 for one vehicle, 14 for the passenger + freight mix), mapped to the
physical inputs by the exact Rosenblatt map of the truncated normals
(:meth:`~reliability.distributions.InputDistribution.from_standard_normal`).  With the
damage index of the streaming engine (:mod:`reliability.engine`),
``q = lg Σ_v share_v n 10^((k/b) S_v)`` per section and the rail's ``q`` the largest over
sections,

    g_p(u) = a_p/b − q(u) − lg T_passages        (failure: g ≤ 0, life < T)

for survival level p, exactly the event the engine counts (its Monte Carlo count is the
``mc`` answer).

Methods
-------
``mc``
    The engine's count over its samples, Clopper–Pearson interval (exact for i.i.d.
    samples, conservative for LHS/Sobol').
``is``
    :func:`reliability.rare_events.mixture_importance_sampling`: multi-start FORM, a
    defensive Gaussian mixture centred on every design point, a warning for failure
    regions it does not cover.
``subset``
    :func:`reliability.rare_events.subset_simulation` (p0 = 0.1), CoV with the chains'
    correlation; needs no design point, so it is the robust choice on a surrogate that is
    flat beyond the ±4σ truncation and noisy at float32 resolution.
``auto`` (the default)
    ``mc``, and for each level where Monte Carlo saw fewer than :data:`MIN_MC_FAILURES`
    failing samples (its CoV then exceeds ≈ 10 %), ``subset`` — and the answer says so.
"""
from __future__ import annotations

import logging
import math
from typing import Callable, Mapping, Sequence

import numpy as np

from highfidelity.params import ParameterError, check_number, did_you_mean

from .distributions import InputDistribution
from .engine import _pick_stress
from .sampling import spawn
from .sn import LifeSettings, TrafficMix

__all__ = ["PF_METHODS", "MIN_MC_FAILURES", "DEFAULT_PF_SAMPLES", "check_pf_method",
           "rail_limit_state", "failure_probabilities"]

log = logging.getLogger(__name__)

PF_METHODS = ("auto", "mc", "is", "subset")
#: Below this many failing Monte Carlo samples ``auto`` switches to subset simulation.
MIN_MC_FAILURES = 100
#: Importance samples, or subset-simulation samples per level.
DEFAULT_PF_SAMPLES = 10_000
#: FORM on the surrogate: a finite-difference step above the float32 noise and a
#: convergence tolerance it can reach.
SURROGATE_FORM = {"fd_step": 0.02, "tol": 1e-3, "max_iter": 40}
#: Below this a probability is set by the ±4σ truncation and the surrogate's
#: extrapolation, not by the physics (said in the answer's warnings).
TINY_PF = 1e-10
#: g where no section sees a damaging cycle (life = inf): large, finite for FORM.
_G_SAFE = 50.0

_NAMES = {"mc": "Monte Carlo", "is": "importance sampling", "subset": "subset simulation"}


def check_pf_samples(n, where: str = "--pf-samples") -> int:
    """``n`` as the importance / subset samples per level: an integer in [100, 1e8]."""
    return int(check_number(where, n, 100, 1e8, integer=True))


def check_pf_method(method: str) -> str:
    if method not in PF_METHODS:
        raise ParameterError(f"--pf-method: unknown method {method!r}"
                             f"{did_you_mean(str(method), PF_METHODS)}; allowed: "
                             + ", ".join(PF_METHODS))
    return method


def rail_limit_state(predict: Mapping[str, Callable[[np.ndarray], object]],
                     dists: Mapping[str, InputDistribution], settings: LifeSettings,
                     traffic: TrafficMix, *, level: float, target_years: float,
                     counter: dict | None = None) -> tuple[Callable[[np.ndarray], np.ndarray], int]:
    """``(g, d)``: the rail's limit state for one survival level in the standard normal
    inputs of the vehicles of ``predict`` (in that order, 7 each), and its dimension.

    ``counter["points"]`` (if given) counts the points evaluated; each point goes through
    every vehicle's predictor once.
    """
    names = tuple(predict)
    if set(names) != set(dists):
        raise ParameterError("life: predict and distribution name different vehicles")
    a, b = settings.sn_constants(level)
    c = settings.goodman_factor / b
    shares = traffic.shares if len(names) > 1 else {names[0]: 1.0}
    logn = {v: math.log10(settings.passage_cycle_count * shares[v]) for v in names}
    lt = math.log10(float(check_number("--target-years", target_years, 0, lo_open=True))
                    * traffic.passages_per_year)
    ds = [dists[v].d for v in names]
    omit = settings.omission_level_mpa

    def g(u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64)
        q = None
        col = 0
        for v, dv in zip(names, ds):
            x = dists[v].from_standard_normal(u[:, col:col + dv])
            col += dv
            s = _pick_stress(predict[v](x), settings, u.shape[0]).astype(np.float64)
            if np.isnan(s).any():
                raise ParameterError(f"life: predict returned NaN stress ({v})")
            with np.errstate(divide="ignore"):
                qv = np.where(s >= omit, logn[v] + c * s, -np.inf)
            q = qv if q is None else np.logaddexp(q * math.log(10), qv * math.log(10)) / math.log(10)
        if counter is not None:
            counter["points"] = counter.get("points", 0) + u.shape[0]
        return np.minimum(a / b - q.max(axis=1) - lt, _G_SAFE)

    return g, int(sum(ds))


def failure_probabilities(predict: Mapping[str, Callable[[np.ndarray], object]],
                          dists: Mapping[str, InputDistribution], settings: LifeSettings,
                          traffic: TrafficMix, *, target_years: float, levels: Sequence[float],
                          mc_failures: Sequence[int], mc_samples: int,
                          mc_ci: Sequence[Sequence[float]], method: str = "auto",
                          samples: int = DEFAULT_PF_SAMPLES, seed: int = 0,
                          confidence: float = 0.95) -> dict[str, dict]:
    """P(rail life < target_years) per survival level (keys ``f"{level:g}"``).

    ``mc_failures``/``mc_samples``/``mc_ci``: the engine's Monte Carlo count per level
    (the ``mc`` answer, and what ``auto`` decides on).  Each level's rare-event run has
    its own child seed of ``seed``.  Returns per level ``p_fail_rail``, ``p_fail_rail_ci``,
    ``p_fail_rail_upper_bound``, ``p_fail_method``, ``p_fail_cov``,
    ``p_fail_surrogate_evaluations`` (points, each through every vehicle's surrogate),
    ``p_fail_mc_failures``, ``p_fail_note`` (why the method was chosen; None when it was
    asked for) and ``p_fail_warnings``.

    A probability the method never observed (no failing sample) is not a number with an
    interval but an upper bound: ``p_fail_rail`` and ``p_fail_rail_ci`` are then None and
    ``p_fail_rail_upper_bound`` is the one-sided ``confidence`` bound the evaluations
    resolve — Monte Carlo: Clopper–Pearson's 1 − (1 − c)^(1/n); importance sampling: that
    bound over the defensive share α, as every weight is ≤ 1/α; subset simulation: the
    bound of the last level's probability, which contains the failure domain
    (:mod:`reliability.rare_events`).  Otherwise ``p_fail_rail_upper_bound`` is None.
    """
    method = check_pf_method(method)
    n = int(check_number("--pf-samples", samples, 100, 1e8, integer=True))
    out: dict[str, dict] = {}
    rngs = spawn(int(seed) + 15_000_000, len(levels))  # apart from the engine's own stream
    for li, lv in enumerate(levels):
        k = int(mc_failures[li])
        p_mc = k / mc_samples
        use, note = method, None
        if method == "auto":
            use = "mc" if k >= MIN_MC_FAILURES else "subset"
            if use != "mc":
                note = (f"Monte Carlo saw {k} failing sample{'s' if k != 1 else ''} of "
                        f"{mc_samples:,} (< {MIN_MC_FAILURES}): subset simulation")
        entry = {"p_fail_mc": p_mc, "p_fail_mc_failures": k, "p_fail_mc_samples": int(mc_samples),
                 "p_fail_note": note}
        if use == "mc":
            cov = math.sqrt((1 - p_mc) / (mc_samples * p_mc)) if k else math.inf
            entry.update(p_fail_rail=p_mc if k else None,
                         p_fail_rail_ci=[float(mc_ci[li][0]), float(mc_ci[li][1])] if k else None,
                         p_fail_rail_upper_bound=None if k else _zero_bound(mc_samples, confidence),
                         p_fail_method="mc", p_fail_cov=_num(cov),
                         p_fail_surrogate_evaluations=int(mc_samples), p_fail_warnings=[])
            if not k and entry["p_fail_rail_upper_bound"] < TINY_PF:
                entry["p_fail_warnings"].append(_tiny(entry["p_fail_rail_upper_bound"], bound=True))
        else:
            counter: dict = {}
            g, d = rail_limit_state(predict, dists, settings, traffic, level=lv,
                                    target_years=target_years, counter=counter)
            r = _rare_event(use, g, d, n, rngs[li], confidence)
            warnings = list(r.warnings)
            seen = r.n_failures > 0
            if seen and 0 < r.pf < TINY_PF:
                warnings.append(_tiny(r.pf, bound=False))
            elif not seen and r.upper_bound is not None and r.upper_bound < TINY_PF:
                warnings.append(_tiny(r.upper_bound, bound=True))
            entry.update(p_fail_rail=float(r.pf) if seen else None,
                         p_fail_rail_ci=[float(r.ci_low), float(r.ci_high)] if seen else None,
                         p_fail_rail_upper_bound=None if seen else r.upper_bound,
                         p_fail_method=use, p_fail_cov=_num(r.cov) if seen else None,
                         p_fail_surrogate_evaluations=int(counter.get("points", 0)),
                         p_fail_warnings=warnings)
            if use == "is":
                entry["p_fail_design_points"] = len(r.design_points)
            for w in warnings:  # in the answer (JSON and text); logged for -v only
                log.info("life: survival %g %%: %s", lv, w)
        out[f"{lv:g}"] = entry
    return out


def _rare_event(method: str, g, d: int, n: int, rng, confidence: float):
    # imported here: rare_events needs scipy.stats, which `frog life` without a rare-event
    # method must not load (tests/test_imports.py)
    from .rare_events import mixture_importance_sampling, subset_simulation

    if method == "is":
        return mixture_importance_sampling(g, d, n, seed=rng, confidence=confidence,
                                           form_kwargs=dict(SURROGATE_FORM))
    per_level = max(100, int(round(n / 100.0)) * 100)  # a multiple of 1/p0 chains
    return subset_simulation(g, d, per_level, seed=rng, confidence=confidence)


def _zero_bound(n: int, confidence: float) -> float:
    from .rare_events import zero_failure_upper_bound  # lazy: rare_events imports scipy.stats

    return zero_failure_upper_bound(n, confidence)


def _tiny(p: float, *, bound: bool) -> str:
    what = f"P < {p:.2g}" if bound else f"P = {p:.2g}"
    return (f"{what} < {TINY_PF:g} rests on the inputs' truncation at ±4σ and on the "
            "surrogate far outside its training data: read it as negligible, not as a number")


def _num(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None
