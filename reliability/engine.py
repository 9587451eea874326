# Size: over 500 lines: the streaming life engine and its numba kernels, one algorithm (issue 12 owns it).
"""Streaming probabilistic life engine: millions of random operating conditions through a
stress predictor (the surrogate) and the S–N/Goodman/Miner life model, in bounded memory.

How it works
------------
For a passage stress S (per sample, per section) counted ``n = settings.passage_cycle_count``
times, Miner's damage per passage at survival level p is
``D_p = n · 10^((k S − a_p)/b)``, so

    lg(life_p in passages) = a_p/b − q,       q = lg n + (k/b) S.

Because the three P–S–N curves of Table 2 share the slope b, the *damage index* q does
not depend on the level: the engine streams q only, and every level is an exact shift of
it.  For a traffic mix, ``q = lg Σ_v share_v n 10^((k/b) S_v)`` (one independent sample
of each vehicle type's inputs per mix sample; life counted in mix passages), computed
as a chain of pairwise log-sum-exps in one pass with the statistics below
(:mod:`reliability.mix`).

Per batch the engine keeps, per section and for the *rail* (the per-sample minimum life
over the sections, i.e. the section that fails first under that sample's conditions):

* a fixed histogram of q with bins of 0.001 decade (life resolution 0.23 %) over
  q ∈ [−10, 40), plus under-/overflow bins — quantiles are read from it by linear
  interpolation inside the bin and clipped to the exact per-section extremes;
* exact minimum and maximum of q;
* exact counts of ``life < target`` (and of ``life < 1 passage``, beyond the S–N curve's
  validity) for every level;
* Σ 10^q, the mean damage per passage: ``1/mean damage`` is the *long-run* life when
  every passage draws its own conditions (the rail's long-run life is set by the section
  with the highest mean damage).

Memory is O(batch · sections + sections · bins), independent of the number of samples.

Interface of ``predict``
------------------------
``predict(x)`` gets inputs ``x`` of shape (n, 7) (float64, in the units of
``INPUT_NAMES``) and returns the passage stress in MPa, shape (n, n_sections), float32
or float64, as one of

* an array: the stress the settings' cycle definition counts — the section's peak
  stress of the passage for ``cycle_definition="peak"`` (counted ``cycles_per_passage``
  times) or the damage-equivalent stress of the passage's rainflow cycles
  (:func:`reliability.sn.equivalent_stress`, counted once) for ``"rainflow"``;
* a pair ``(peak_stress, equivalent_stress)``; or
* a mapping with keys ``"peak_stress_mpa"`` and/or ``"equivalent_stress_mpa"``;

the engine picks the one the settings' cycle definition needs.  NaN is an error;
stress below the omission level does no damage (life = inf).

Critical section
----------------
``critical_section`` is the section with the lowest **median** life (the typical
operating condition, which is also what a deterministic analysis at nominal values
finds); ``critical_section_p1`` the one with the lowest 1 % life; ``critical_frequency``
the fraction of samples in which each section is the first to fail.

Confidence intervals
--------------------
``P(life < target)`` comes with a Clopper–Pearson interval, exact for i.i.d. Monte
Carlo samples and conservative for LHS/Sobol (which have lower variance).  When the count
is 0, use :func:`life_limit_state` with :mod:`reliability.rare_events`.

References
----------
.. [1] Source study, Table 2, Goodman and Miner (DESIGN §5).
.. [2] Clopper, C. J., Pearson, E. S. (1934). *Biometrika* 26(4), 404–413.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np
from numba import get_num_threads, njit, prange

from highfidelity.kernel_cache import guard
from highfidelity.params import ParameterError, check_number

from .distributions import InputDistribution
from .mix import accumulate_mix, log10_sum_table, store_tally, tally_buffers, tally_row
from .sampling import SeedLike, UnitStream, _check_method
from .sn import LifeSettings, TrafficMix

guard(__file__, depends_on=("highfidelity",))  # numba's cache current (kernel_cache)

__all__ = [
    "LifeResult",
    "run_life_analysis",
    "life_limit_state",
    "log10_life_model",
    "QUANTILE_PROBS",
    "HIST_Q_LO",
    "HIST_Q_HI",
    "HIST_BIN_WIDTH",
]

log = logging.getLogger(__name__)

#: Life quantiles reported by default: p0.1, p1, p5, p50.
QUANTILE_PROBS = (0.001, 0.01, 0.05, 0.5)
#: Range and bin width of the damage-index histogram q = lg n + (k/b) S (decades).
HIST_Q_LO = -10.0
HIST_Q_HI = 40.0
HIST_BIN_WIDTH = 1.0e-3

_LN10 = math.log(10.0)
_PEAK_KEY = "peak_stress_mpa"
_EQ_KEY = "equivalent_stress_mpa"


# --- kernels ---------------------------------------------------------------------------
@njit(parallel=True, cache=True)
def _damage_index(s, c, logn, omit, out):
    """q = logn + c s where s ≥ omit, else −inf; returns the number of NaN stresses."""
    n, m = s.shape
    n_nan = 0
    for i in prange(n):
        for j in range(m):
            v = s[i, j]
            if v != v:
                n_nan += 1
                out[i, j] = -np.inf
            elif v >= omit:
                out[i, j] = logn + c * v
            else:
                out[i, j] = -np.inf
    return n_nan


@njit(cache=True)
def _column_stats(x, c, logn, omit, q_lo, inv_w, hrow, thr, cnt, ext):
    """One section's batch: q = logn + c·x (−inf where x < omit) into its histogram row
    ``hrow`` (bin 0 underflow incl. −inf, last bin overflow), extremes ``ext = [min, max]``
    and threshold counts ``cnt[k] += (q > thr[k])``.  Returns the number of NaN values.
    With c = 1, logn = 0, omit = −inf, ``x`` is q itself."""
    nb = hrow.shape[0]
    n_thr = thr.shape[0]
    lo = ext[0]
    hi = ext[1]
    bad = 0
    top = nb - 2.0
    for i in range(x.shape[0]):
        sv = x[i]
        if sv != sv:
            bad += 1
            continue
        if sv < omit:
            hrow[0] += 1
            lo = -np.inf
            continue
        v = logn + c * sv
        lo = min(lo, v)
        hi = max(hi, v)
        t = min(max((v - q_lo) * inv_w, -1.0), top)  # −1 → underflow, top → overflow
        hrow[int(t + 1.0)] += 1
        for k in range(n_thr):
            cnt[k] += np.int64(v > thr[k])
    ext[0] = lo
    ext[1] = hi
    return bad


@njit(cache=True)
def _section_rows(s, j0, j1, c, logn, omit, q_lo, inv_w, thr, hist, ext, cnt, pbest, parg, t):
    """Sections j0..j1 of every row of the batch ``s`` (n, m), row by row: q = logn + c·s
    (−inf where s < omit) into the histogram rows ``hist[j]`` (bin 0 underflow incl. −inf,
    last bin overflow), the extremes ``ext[j] = [min, max]`` and the threshold counts
    ``cnt[j, k] += (q > thr[k])``; the row's largest stress over these sections and its
    section (first of equals) into ``pbest[t]``, ``parg[t]`` (−1 when every s is NaN).
    Same arithmetic as :func:`_column_stats`, per element.  Returns the NaN count.

    A row's sections are a short contiguous run: the q and bin loops vectorise and the
    histogram increments of one row go to different sections (no store-to-load chain),
    with no transposed copy of the batch."""
    n = s.shape[0]
    w = j1 - j0
    n_thr = thr.shape[0]
    top = hist.shape[1] - 2.0
    v, b, lo, hi, ct = tally_buffers(ext, j0, j1, n_thr)
    bad = 0
    for i in range(n):
        best = -np.inf
        arg = -1
        for jj in range(w):
            sv = s[i, j0 + jj]
            bad += sv != sv
            if sv > best:
                best = sv
                arg = j0 + jj
            x = np.float64(sv)
            q = logn + c * x if x >= omit else -np.inf
            v[jj] = q
            u = min(max((q - q_lo) * inv_w, -1.0), top)  # −1 → underflow, top → overflow
            b[jj] = np.uint32(u + 1.0)
        tally_row(v, b, j0, hist, lo, hi, thr, ct)
        pbest[t, i] = best
        parg[t, i] = arg
    store_tally(j0, lo, hi, ct, ext, cnt)
    return bad


@njit(parallel=True, cache=True)
def _accumulate(s, c, logn, omit, q_lo, inv_w, hist, ext, thr, cnt, pbest, parg):
    """All sections of a batch ``s`` (n, m), split over ``pbest.shape[0]`` threads by
    sections (disjoint histogram rows: no private copies); each part's row maximum of
    the stress in ``pbest[t]``, ``parg[t]``.  Returns the number of NaN values."""
    m = s.shape[1]
    k = pbest.shape[0]
    bad = np.zeros(k, dtype=np.int64)
    for t in prange(k):
        bad[t] = _section_rows(s, t * m // k, (t + 1) * m // k, c, logn, omit, q_lo, inv_w, thr,
                               hist, ext, cnt, pbest, parg, t)
    return bad.sum()


@njit(cache=True)
def _rail_rows(i0, i1, c, logn, omit, q_lo, inv_w, thr, pbest, parg, rhist, rext, rcnt, crit,
               rq, rarg, t):
    """Rows i0..i1: the rail's damage index (q of the row's largest stress, the parts'
    maxima merged in section order, so the first of equal maxima wins; −inf and section
    −1 when every section is below ``omit``) into ``rq``, ``rarg`` and part t's rail
    histogram, extremes, threshold counts and first-failing-section counts (``crit[t, m]``
    counts the rows where no section does damage)."""
    n_thr = thr.shape[0]
    top = rhist.shape[1] - 2.0
    m = crit.shape[1] - 1
    lo = rext[t, 0]
    hi = rext[t, 1]
    for i in range(i0, i1):
        best = pbest[0, i]
        arg = parg[0, i]
        for p in range(1, pbest.shape[0]):
            if pbest[p, i] > best:
                best = pbest[p, i]
                arg = parg[p, i]
        if arg >= 0 and best >= omit:
            q = logn + c * best
        else:
            q = -np.inf
            arg = -1
        rq[i] = q
        rarg[i] = arg
        crit[t, arg if arg >= 0 else m] += 1
        lo = min(lo, q)
        hi = max(hi, q)
        u = min(max((q - q_lo) * inv_w, -1.0), top)
        rhist[t, np.uint32(u + 1.0)] += 1
        for k in range(n_thr):
            rcnt[t, k] += q > thr[k]
    rext[t, 0] = lo
    rext[t, 1] = hi


@njit(parallel=True, cache=True)
def _rail_stats(c, logn, omit, q_lo, inv_w, thr, pbest, parg, rhist, rext, rcnt, crit, rq, rarg):
    """The rail of a batch from :func:`_accumulate`'s part maxima, rows split over
    ``rhist.shape[0]`` parts, each with its own rail histogram row (summed at the end)."""
    n = rq.shape[0]
    k = rhist.shape[0]
    for t in prange(k):
        _rail_rows(t * n // k, (t + 1) * n // k, c, logn, omit, q_lo, inv_w, thr, pbest, parg,
                   rhist, rext, rcnt, crit, rq, rarg, t)


# --- result ----------------------------------------------------------------------------
@dataclass(frozen=True)
class LifeResult:
    """Life distribution per survival level and section (and for the whole rail).

    Arrays are indexed ``[level, section]`` (``levels`` order); "rail" values are the
    per-sample minimum over sections.  Lives are in vehicle passages (mix passages for a
    traffic mix); ``inf`` where every cycle lies below the omission level.
    """

    settings: LifeSettings
    levels: tuple[float, ...]
    samples: int
    method: str
    n_sections: int
    quantile_probs: tuple[float, ...]
    life_quantiles: np.ndarray          # (L, m, Q)
    rail_life_quantiles: np.ndarray     # (L, Q)
    min_life: np.ndarray                # (L, m) exact
    rail_min_life: np.ndarray           # (L,)
    mean_damage_per_passage: np.ndarray  # (L, m)
    critical_section: np.ndarray        # (L,) index: lowest median life
    critical_section_p1: np.ndarray     # (L,) index: lowest 1 % life
    critical_frequency: np.ndarray      # (m,) fraction of samples a section fails first
    n_beyond_curve: np.ndarray          # (L,) samples with rail life < 1 passage (N < 1)
    target_passages: float | None
    p_fail: np.ndarray | None           # (L, m) P(life < target)
    p_fail_ci: np.ndarray | None        # (L, m, 2)
    rail_p_fail: np.ndarray | None      # (L,)
    rail_p_fail_ci: np.ndarray | None   # (L, 2)
    confidence: float
    wall_s: float
    hist_counts: np.ndarray             # (m + 1, n_bins + 2) histogram of q; row m = rail
    sn_shift: np.ndarray                # (L,) a_p / b: lg life_p = a_p/b − q
    traffic: TrafficMix | None = None
    vehicles: tuple[str, ...] = ()
    sections_m: np.ndarray | None = None
    kept_inputs: np.ndarray | None = None       # (k, 7·V) first k samples' inputs
    kept_rail_q: np.ndarray | None = None       # (k,) their rail damage index
    meta: dict = field(default_factory=dict)

    # --- derived -----------------------------------------------------------------------
    @property
    def expected_life_passages(self) -> np.ndarray:
        """Long-run life (L, m) = 1 / mean damage per passage (every passage random)."""
        with np.errstate(divide="ignore"):
            return 1.0 / self.mean_damage_per_passage

    @property
    def rail_expected_life_passages(self) -> np.ndarray:
        """Long-run rail life (L,): the section with the highest mean damage fails first."""
        return self.expected_life_passages.min(axis=1)

    def level_index(self, level: float) -> int:
        for i, v in enumerate(self.levels):
            if abs(v - float(level)) <= 1e-9 * max(1.0, abs(v)):
                return i
        raise ParameterError(
            f"life: level {level!r} not in this result; levels: {', '.join(f'{v:g}' for v in self.levels)}"
        )

    def kept_rail_life(self, level: float) -> np.ndarray:
        """Rail life (passages) of the kept samples at ``level``."""
        if self.kept_rail_q is None:
            raise ParameterError("life: no samples kept (run with keep_samples > 0)")
        return np.power(10.0, self.sn_shift[self.level_index(level)] - self.kept_rail_q)

    def to_years(self, life_passages) -> np.ndarray:
        if self.traffic is None:
            raise ParameterError("life: no traffic given, so no life in years")
        return self.traffic.life_years(life_passages)

    def histogram(self, level: float, section: int | None = None, *, bins: int = 60):
        """Coarse histogram of lg(life) at ``level`` for a section (None: the rail).

        Returns (edges of lg life in passages, counts); samples below the omission level
        (infinite life) and outside the fine histogram's range are left out.
        """
        li = self.level_index(level)
        row = self.n_sections if section is None else int(section)
        c = self.hist_counts[row, 1:-1]
        nz = np.nonzero(c)[0]
        if nz.size == 0:
            return np.array([]), np.array([], dtype=np.int64)
        lo = nz[0]
        group = max(1, int(np.ceil((nz[-1] + 1 - lo) / int(bins))))
        n_out = int(np.ceil((nz[-1] + 1 - lo) / group))
        cc = np.zeros(n_out * group, dtype=np.int64)
        seg = c[lo:lo + n_out * group]
        cc[:seg.size] = seg
        counts = cc.reshape(n_out, group).sum(axis=1)
        q_edges = HIST_Q_LO + HIST_BIN_WIDTH * (lo + group * np.arange(n_out + 1))
        # lg life = shift − q: reverse so that the edges increase
        return (self.sn_shift[li] - q_edges)[::-1], counts[::-1]

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        def qd(arr):
            return {f"p{100 * p:g}": _num(v) for p, v in zip(self.quantile_probs, arr)}

        sec = (None if self.sections_m is None else [float(v) for v in self.sections_m])
        out: dict = {
            "samples": self.samples,
            "method": self.method,
            "vehicles": list(self.vehicles),
            "sections_m": sec,
            "settings": self.settings.to_dict(),
            "wall_s": self.wall_s,
            "confidence": self.confidence,
            "target_passages": self.target_passages,
            "levels": {},
        }
        if self.traffic is not None:
            out["traffic"] = self.traffic.to_dict()
        for li, lv in enumerate(self.levels):
            cs = int(self.critical_section[li])
            d: dict = {
                "critical_section": cs,
                "critical_section_m": None if sec is None else sec[cs],
                "critical_section_p1": int(self.critical_section_p1[li]),
                "life_passages_quantiles": qd(self.life_quantiles[li, cs]),
                "rail_life_passages_quantiles": qd(self.rail_life_quantiles[li]),
                "life_passages_quantiles_per_section": [qd(r) for r in self.life_quantiles[li]],
                "min_life_passages": _num(self.rail_min_life[li]),
                "expected_life_passages": _num(self.rail_expected_life_passages[li]),
                "n_beyond_curve": int(self.n_beyond_curve[li]),
            }
            if self.traffic is not None:
                d["life_years_quantiles"] = qd(self.to_years(self.life_quantiles[li, cs]))
                d["rail_life_years_quantiles"] = qd(self.to_years(self.rail_life_quantiles[li]))
                d["expected_life_years"] = _num(self.to_years(self.rail_expected_life_passages[li]))
                d["life_mgt_p50"] = _num(self.traffic.life_mgt(self.rail_life_quantiles[li, -1]))
            if self.p_fail is not None:
                d["p_fail_rail"] = _num(self.rail_p_fail[li])
                d["p_fail_rail_ci"] = [_num(v) for v in self.rail_p_fail_ci[li]]
                d["p_fail_critical_section"] = _num(self.p_fail[li, cs])
            out["levels"][f"{lv:g}"] = d
        return out


def _num(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


# --- helpers ---------------------------------------------------------------------------
def _pick_stress(out, settings: LifeSettings, n: int) -> np.ndarray:
    want_peak = settings.cycle_definition == "peak"
    if isinstance(out, Mapping):
        key = _PEAK_KEY if want_peak else _EQ_KEY
        if key not in out:
            raise ParameterError(
                f"life: predict returned keys {sorted(out)} but cycle_definition="
                f"{settings.cycle_definition!r} needs {key!r}"
            )
        arr = out[key]
    elif isinstance(out, tuple):
        if len(out) != 2:
            raise ParameterError("life: predict returned a tuple; expected (peak, equivalent)")
        arr = out[0] if want_peak else out[1]
    else:
        arr = out
    arr = np.asarray(arr)
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n:
        raise ParameterError(f"life: predict returned shape {arr.shape} for {n} samples; "
                             "expected (n, n_sections)")
    return arr


def _as_mapping(predict, distribution, traffic):
    if isinstance(predict, Mapping) or isinstance(distribution, Mapping):
        if not (isinstance(predict, Mapping) and isinstance(distribution, Mapping)):
            raise ParameterError("life: give predict and distribution both per vehicle (mappings) or both single")
        names = tuple(predict)
        if set(names) != set(distribution):
            raise ParameterError("life: predict and distribution name different vehicles")
        return names, dict(predict), dict(distribution)
    if traffic is not None and len(traffic.vehicles) == 1:
        name = traffic.vehicles[0]
    else:
        name = "vehicle"
    return (name,), {name: predict}, {name: distribution}


def _levels(settings: LifeSettings, levels) -> tuple[tuple[float, ...], np.ndarray]:
    lv = settings.survival_levels_pct if levels is None else tuple(float(v) for v in levels)
    if not lv:
        raise ParameterError("life: no survival level requested")
    idx = [settings.level_index(v) for v in lv]
    shift = np.array([settings.sn_a_mpa[i] / settings.sn_b_mpa for i in idx])
    return tuple(settings.survival_levels_pct[i] for i in idx), shift


def _hist_quantile(counts: np.ndarray, qmin: float, qmax: float, prob: float,
                   cum: np.ndarray | None = None) -> float:
    """prob-quantile of q from its histogram (linear inside the bin, clipped to extremes);
    ``cum`` = ``np.cumsum(counts)`` when the caller has it (one per row, not per quantile)."""
    cum = np.cumsum(counts) if cum is None else cum
    n = cum[-1]
    if n == 0:
        return float("nan")
    target = prob * n
    k = int(np.searchsorted(cum, target, side="left"))
    k = min(k, counts.size - 1)
    if k == 0:  # underflow bin: omitted (−inf) or q < HIST_Q_LO, i.e. life > 1e10·10^(a/b)
        return float(qmin)
    if k == counts.size - 1:
        return float(qmax)
    before = cum[k - 1]
    frac = (target - before) / counts[k]
    v = HIST_Q_LO + (k - 1 + frac) * HIST_BIN_WIDTH
    return float(min(max(v, qmin), qmax))


def _hist_sum10(hist: np.ndarray, qmax: np.ndarray) -> np.ndarray:
    """Σ 10^q per row from the histogram: bin centres (relative error ≤ 0.115 % for a
    0.001-decade bin), overflow at the exact maximum, underflow (< 1e-10) as 0."""
    n_bins = hist.shape[1] - 2
    # only the occupied bins (a few thousand of the 50,000): empty ones add exactly 0, and
    # converting the whole table to float64 was most of a default query's engine time
    occupied = np.flatnonzero(hist[:, 1:-1].any(axis=0))
    centres = HIST_Q_LO + HIST_BIN_WIDTH * (occupied + 0.5)
    with np.errstate(over="ignore"):
        tot = hist[:, 1 + occupied].astype(np.float64) @ np.power(10.0, centres)
        tot += hist[:, -1] * np.power(10.0, np.where(np.isfinite(qmax), qmax, 0.0))
    return tot


# --- the engine ----------------------------------------------------------------------------
def run_life_analysis(
    predict: Callable[[np.ndarray], object] | Mapping[str, Callable[[np.ndarray], object]],
    distribution: InputDistribution | Mapping[str, InputDistribution],
    settings: LifeSettings | None = None,
    *,
    samples: int = 1_000_000,
    batch_size: int = 1 << 16,
    levels: Sequence[float] | None = None,
    method: str = "mc",
    seed: SeedLike = None,
    target_passages: float | None = None,
    target_years: float | None = None,
    traffic: TrafficMix | None = None,
    quantile_probs: Sequence[float] = QUANTILE_PROBS,
    confidence: float = 0.95,
    keep_samples: int = 0,
    sections_m: Sequence[float] | None = None,
    progress: Callable[[int], object] | None = None,
) -> LifeResult:
    # Long: one streaming pass over the sample batches with its accumulators local (the engine's algorithm is issue 12's).
    """Distribution of fatigue life over random operating conditions, streamed.

    Parameters
    ----------
    predict : callable or mapping of callables
        Passage stress predictor (see the module notes); a mapping ``{vehicle: predict}``
        for a traffic mix.
    distribution : InputDistribution or mapping
        Input law (per vehicle for a mix, same keys as ``predict``).
    settings : LifeSettings, optional
        Life model (defaults: the source's).
    samples, batch_size : int
        Number of samples and how many go through ``predict`` at once.
    levels : sequence of float, optional
        Survival levels (%), default all of ``settings.survival_levels_pct``.
    method : {"mc", "lhs", "sobol"}
        Sampling method (LHS is stratified per batch).
    seed : int, Generator or None, keyword-only
    target_passages, target_years : float, optional
        Target life for ``P(life < target)``; years need ``traffic``.
    traffic : TrafficMix, optional
        Vehicles per day; required for a mix (its vehicles = the mapping's keys).
    keep_samples : int
        Keep the inputs and rail damage index of the first ``keep_samples`` samples
        (e.g. for sensitivity plots).
    sections_m : sequence of float, optional
        Positions of the sections along the point rail (recorded; used by ``to_dict``).
    progress : callable, optional
        Told the number of samples of each finished batch (a progress bar's ``update``).

    Returns
    -------
    LifeResult
    """
    t0 = time.perf_counter()
    st = settings or LifeSettings()
    n_total = int(check_number("life.samples", samples, 1, integer=True))
    bs = int(check_number("life.batch_size", batch_size, 1, integer=True))
    method = _check_method(method)
    conf = float(check_number("life.confidence", confidence, 0, 1, lo_open=True, hi_open=True))
    keep = int(check_number("life.keep_samples", keep_samples, 0, integer=True))
    probs = tuple(float(check_number("life.quantile_probs", p, 0, 1, lo_open=True, hi_open=True))
                  for p in quantile_probs)
    lv, shift = _levels(st, levels)
    names, predicts, dists = _as_mapping(predict, distribution, traffic)
    if len(names) > 1 and traffic is None:
        raise ParameterError("life: a traffic mix of several vehicles needs traffic=TrafficMix(...)")
    if traffic is not None and len(names) > 1 and set(traffic.vehicles) != set(names):
        raise ParameterError(
            f"life: traffic names {', '.join(traffic.vehicles)} but predict names {', '.join(names)}"
        )
    if traffic is not None and len(names) == 1 and len(traffic.vehicles) != 1:
        raise ParameterError("life: a single-vehicle analysis needs a single-vehicle traffic "
                             "(or pass predict and distribution per vehicle)")
    if target_years is not None:
        if traffic is None:
            raise ParameterError("life: target_years needs traffic")
        if target_passages is not None:
            raise ParameterError("life: give target_passages or target_years, not both")
        target_passages = float(check_number("life.target_years", target_years, 0, lo_open=True)) \
            * traffic.passages_per_year
    if target_passages is not None:
        target_passages = float(check_number("life.target_passages", target_passages, 0, lo_open=True))
    shares = (traffic.shares if (traffic is not None and len(names) > 1) else {names[0]: 1.0})

    c = st.goodman_factor / st.sn_b_mpa
    logn = {v: math.log10(st.passage_cycle_count * shares[v]) if shares[v] > 0 else -np.inf
            for v in names}
    ds = [dists[v].d for v in names]
    stream = UnitStream(sum(ds), method=method, seed=seed)

    # thresholds on q: life_l < target ⟺ q > a_l/b − lg target;  N < 1 ⟺ q > a_l/b
    thr = list(shift)  # life < 1 passage
    if target_passages is not None:
        thr += list(shift - math.log10(target_passages))
    thr_arr = np.array(thr, dtype=np.float64)

    n_bins = int(round((HIST_Q_HI - HIST_Q_LO) / HIST_BIN_WIDTH))
    hist = ext = cnt = crit_count = None
    lse_table = log10_sum_table() if len(names) > 1 else None
    omit = st.omission_level_mpa
    nthr = get_num_threads()
    n_rail = max(1, nthr)
    m = None
    kept_x: list[np.ndarray] = []
    kept_q: list[np.ndarray] = []
    done = 0
    inv_w = 1.0 / HIST_BIN_WIDTH
    while done < n_total:
        nb = min(bs, n_total - done)
        u = stream.take(nb)
        col = 0
        xs, ss = [], []
        for v, dv in zip(names, ds):
            x = dists[v].ppf(u[:, col:col + dv])
            col += dv
            xs.append(x)
            s = np.ascontiguousarray(_pick_stress(predicts[v](x), st, nb))
            if m is None:
                m = s.shape[1]
                hist = np.zeros((m + 1, n_bins + 2), dtype=np.int64)
                ext = np.empty((m + 1, 2))  # exact [min, max] of q per section (+ rail)
                ext[:, 0], ext[:, 1] = np.inf, -np.inf
                cnt = np.zeros((m + 1, thr_arr.shape[0]), dtype=np.int64)
                crit_count = np.zeros(m + 1, dtype=np.int64)
                # the rail's accumulators per part of the rows (summed after the loop)
                rhist = np.zeros((n_rail, n_bins + 2), dtype=np.int64)
                rext = np.empty((n_rail, 2))
                rext[:, 0], rext[:, 1] = np.inf, -np.inf
                rcnt = np.zeros((n_rail, thr_arr.shape[0]), dtype=np.int64)
                rcrit = np.zeros((n_rail, m + 1), dtype=np.int64)
                n_parts = max(1, min(m, nthr))
            elif s.shape[1] != m:
                raise ParameterError(f"life: predict returned {s.shape[1]} sections, earlier {m}")
            ss.append(s)
        rq = np.empty(nb)
        rarg = np.empty(nb, dtype=np.int64)
        if len(names) == 1:
            v = names[0]
            pbest = np.empty((n_parts, nb))
            parg = np.empty((n_parts, nb), dtype=np.int64)
            if _accumulate(ss[0], c, logn[v], omit, HIST_Q_LO, inv_w, hist[:m], ext[:m], thr_arr,
                           cnt[:m], pbest, parg):
                raise ParameterError("life: predict returned NaN stress")
            _rail_stats(c, logn[v], omit, HIST_Q_LO, inv_w, thr_arr, pbest, parg, rhist, rext, rcnt,
                        rcrit, rq, rarg)
        else:
            # mix: q = lg Σ_v 10^(q_v), q_v = lg(share_v n) + c S_v, computed and counted in
            # one pass (reliability.mix), then the rail from the parts' row maxima of q
            dt = np.result_type(*ss)  # one dtype: the kernel takes a homogeneous tuple
            pbest = np.empty((n_parts, nb))
            parg = np.empty((n_parts, nb), dtype=np.int64)
            if accumulate_mix(tuple(np.ascontiguousarray(a, dtype=dt) for a in ss),
                              np.array([logn[v] for v in names]), c, omit, HIST_Q_LO, inv_w,
                              hist[:m], ext[:m], thr_arr, cnt[:m], pbest, parg, lse_table):
                raise ParameterError("life: predict returned NaN stress")
            _rail_stats(1.0, 0.0, -np.inf, HIST_Q_LO, inv_w, thr_arr, pbest, parg, rhist, rext,
                        rcnt, rcrit, rq, rarg)
        have = sum(a.shape[0] for a in kept_q)
        if have < keep:
            take = min(keep - have, nb)
            kept_x.append(np.hstack(xs)[:take].copy())
            kept_q.append(rq[:take].copy())
        done += nb
        log.debug("life: %d / %d samples", done, n_total)
        if progress is not None:
            progress(nb)

    hist[m] += rhist.sum(axis=0)
    ext[m, 0] = min(ext[m, 0], rext[:, 0].min())
    ext[m, 1] = max(ext[m, 1], rext[:, 1].max())
    cnt[m] += rcnt.sum(axis=0)
    crit_count += rcrit.sum(axis=0)
    L = len(lv)
    Q = len(probs)
    qmin, qmax, exceed = ext[:, 0], ext[:, 1], cnt.T
    # per-level quantities from q (lg life = shift − q)
    qq = np.empty((m + 1, Q))
    for j in range(m + 1):
        cum = np.cumsum(hist[j])
        for k, p in enumerate(probs):
            qq[j, k] = _hist_quantile(hist[j], qmin[j], qmax[j], 1.0 - p, cum)
    with np.errstate(over="ignore"):
        lq = np.power(10.0, shift[:, None, None] - qq[None, :, :])  # (L, m+1, Q)
        min_life = np.power(10.0, shift[:, None] - qmax[None, :])
        mean_dmg = np.power(10.0, -shift[:, None]) * (_hist_sum10(hist[:m], qmax[:m]) / n_total)
    i50 = int(np.argmin(np.abs(np.array(probs) - 0.5)))
    i1 = int(np.argmin(np.abs(np.array(probs) - 0.01)))
    crit = np.argmin(lq[:, :m, i50], axis=1)
    crit1 = np.argmin(lq[:, :m, i1], axis=1)
    n_beyond = exceed[:L, m].copy()
    p_fail = p_ci = r_p = r_ci = None
    if target_passages is not None:
        cnt = exceed[L:2 * L]
        pf_all = cnt / n_total
        from .rare_events import clopper_pearson  # lazy: it imports scipy.stats (≈ 1 s)

        ci = np.array([[clopper_pearson(int(k), n_total, conf) for k in row] for row in cnt])
        p_fail, p_ci = pf_all[:, :m], ci[:, :m]
        r_p, r_ci = pf_all[:, m], ci[:, m]
    sec = None
    if sections_m is not None:
        sec = np.asarray(sections_m, dtype=np.float64)
        if sec.shape != (m,):
            raise ParameterError(f"life: {sec.size} sections_m for {m} sections")
    wall = time.perf_counter() - t0
    log.info("life: %d samples x %d sections in %.2f s", n_total, m, wall)
    return LifeResult(
        settings=st,
        levels=lv,
        samples=n_total,
        method=method,
        n_sections=m,
        quantile_probs=probs,
        life_quantiles=lq[:, :m],
        rail_life_quantiles=lq[:, m],
        min_life=min_life[:, :m],
        rail_min_life=min_life[:, m],
        mean_damage_per_passage=mean_dmg,
        critical_section=crit,
        critical_section_p1=crit1,
        critical_frequency=crit_count[:m] / n_total,
        n_beyond_curve=n_beyond,
        target_passages=target_passages,
        p_fail=p_fail,
        p_fail_ci=p_ci,
        rail_p_fail=r_p,
        rail_p_fail_ci=r_ci,
        confidence=conf,
        wall_s=wall,
        hist_counts=hist,
        sn_shift=shift,
        traffic=traffic,
        vehicles=names,
        sections_m=sec,
        kept_inputs=np.concatenate(kept_x) if kept_x else None,
        kept_rail_q=np.concatenate(kept_q) if kept_q else None,
        meta={"distributions": {v: dists[v].to_dict() for v in names},
              "batch_size": bs, "seed": seed if isinstance(seed, int) else None},
    )


# --- adaptors for rare events and sensitivity ------------------------------------------------
def _log10_life(predict, settings: LifeSettings, level: float, section: int | None):
    a, b = settings.sn_constants(level)
    c = settings.goodman_factor / b
    logn = math.log10(settings.passage_cycle_count)

    def f(x: np.ndarray) -> np.ndarray:
        s = _pick_stress(predict(x), settings, x.shape[0])
        q = np.empty(s.shape)
        if _damage_index(np.ascontiguousarray(s), c, logn, settings.omission_level_mpa, q):
            raise ParameterError("life: predict returned NaN stress")
        qs = q.max(axis=1) if section is None else q[:, int(section)]
        return a / b - qs

    return f


def log10_life_model(predict, distribution: InputDistribution, settings: LifeSettings | None = None,
                     *, level: float, section: int | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """``u ∈ [0,1)^7 → lg(life in passages)`` at a section (None: the rail, i.e. the
    minimum over sections) — the model for :func:`reliability.sensitivity.sobol_indices`.
    Lives below the omission level are +inf; clip before a variance-based analysis."""
    f = _log10_life(predict, settings or LifeSettings(), level, section)
    return lambda u: f(distribution.ppf(u))


def life_limit_state(predict, distribution: InputDistribution, settings: LifeSettings | None = None,
                     *, level: float, target_passages: float,
                     section: int | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """Limit state in standard normal space for :mod:`reliability.rare_events`:
    ``g(u) = lg life(x(u)) − lg target`` (failure: life < target)."""
    t = float(check_number("life.target_passages", target_passages, 0, lo_open=True))
    f = _log10_life(predict, settings or LifeSettings(), level, section)
    lt = math.log10(t)
    return lambda u: f(distribution.from_standard_normal(u)) - lt
