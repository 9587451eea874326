"""The traffic mix's damage index, in one pass with the engine's per-section statistics.

For a mix of V vehicle types the damage index of a sample at a section is
``q = lg Σ_v 10^(t_v)``, ``t_v = lg(share_v n) + c S_v`` (the life engine's notes:
:mod:`reliability.engine`).  It is computed as a chain of pairwise log-sum-exps,
``q = t_1 ⊕ t_2 ⊕ … ⊕ t_V`` with ``a ⊕ b = max(a, b) + G(|a − b|)``,
``G(u) = lg(1 + 10^(−u))``, and ``G`` read from a table: cubic Hermite interpolation
between nodes 1/1024 decade apart with the exact values and slopes (interpolation error
≤ h⁴/384 · max|G''''| ≈ 4e-15 decades; beyond u = 18, G < 4.4e-19 is below the
resolution of q and taken as 0).  Per element that is arithmetic and four table reads in
place of two ``exp`` and a ``log10`` (issue 23 item 11: those three libm calls made a mix
query cost more than its vehicles alone: 0.33 CPU-s per 65,536 samples × 75 sections,
against 0.11 for one vehicle's whole statistics pass), and it never overflows (no
``10^(c S)`` is formed).

The statistics of q — the histogram rows, the exact extremes, the threshold counts and
each part's row maximum — are accumulated in the same pass, element by element with the
arithmetic of :func:`reliability.engine._section_rows`, so no (n, m) array of q is written
and read back.  The rail of the batch is then :func:`reliability.engine._rail_stats` on
those row maxima (with ``c = 1, logn = 0, omit = −inf``: the maxima are q already).

Kernels: small, typed, ``cache=True``; the table is an argument (no hidden global).
"""
from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, prange

from highfidelity.kernel_cache import guard

guard(__file__, depends_on=("highfidelity",))  # numba's cache current (kernel_cache)

__all__ = ["LSE_NODES_PER_DECADE", "LSE_MAX_DECADES", "log10_sum_table", "accumulate_mix",
           "log10_sum_pairs"]

#: Nodes of the table of G per decade of |a − b|, and the |a − b| beyond which G = 0.
LSE_NODES_PER_DECADE = 1024
LSE_MAX_DECADES = 18.0


@functools.lru_cache(maxsize=1)
def log10_sum_table() -> np.ndarray:
    """(K, 2): per node u_k = k / 1024, ``G(u_k) = lg(1 + 10^(−u_k))`` and the slope
    ``dG/du`` times the node spacing (exact to rounding, numpy's log1p)."""
    u = np.arange(int(LSE_MAX_DECADES * LSE_NODES_PER_DECADE) + 2) / LSE_NODES_PER_DECADE
    e = 10.0 ** -u
    g = np.log1p(e) / math.log(10.0)
    slope = -e / (1.0 + e) / LSE_NODES_PER_DECADE
    return np.ascontiguousarray(np.stack([g, slope], axis=1))


@njit(cache=True, inline="always")
def _lse10(a, b, tab):
    """``lg(10^a + 10^b)`` for finite a, b (cubic Hermite on the table of G)."""
    hi = a if a >= b else b
    u = abs(a - b) * 1024.0
    if u >= 18.0 * 1024.0:
        return hi
    k = int(u)
    f = u - k
    f2 = f * f
    f3 = f2 * f
    return hi + ((2.0 * f3 - 3.0 * f2 + 1.0) * tab[k, 0] + (f3 - 2.0 * f2 + f) * tab[k, 1]
                 + (3.0 * f2 - 2.0 * f3) * tab[k + 1, 0] + (f3 - f2) * tab[k + 1, 1])


@njit(cache=True)
def log10_sum_pairs(a, b, tab, out):
    """``out = lg(10^a + 10^b)`` elementwise (1-D arrays; the test's window on _lse10)."""
    for i in range(a.shape[0]):
        out[i] = _lse10(a[i], b[i], tab)


@njit(cache=True)
def tally_buffers(ext, j0, j1, n_thr):
    """The per-part buffers of :func:`tally_row` for sections j0 … j1 − 1: a row's q and
    bins (w,), the running extremes started from ``ext`` and the threshold counts
    (n_thr, w)."""
    w = j1 - j0
    return (np.empty(w), np.empty(w, dtype=np.uint32), ext[j0:j1, 0].copy(), ext[j0:j1, 1].copy(),
            np.zeros((n_thr, w), dtype=np.int64))


@njit(cache=True)
def tally_row(v, b, j0, hist, lo, hi, thr, ct):
    """One row's damage indices ``v`` (w,) of sections j0 … j0 + w − 1 and their bins
    ``b``: into the histogram rows ``hist[j0 + jj]``, the running extremes ``lo``, ``hi``
    (w,) and the threshold counts ``ct[k, jj] += (v[jj] > thr[k])``.  The tail shared
    by :func:`_mix_rows` and :func:`reliability.engine._section_rows`; the loops run over
    a row's sections, so they vectorise and one row's histogram increments go to
    different sections (no store-to-load chain)."""
    w = v.shape[0]
    for jj in range(w):
        hist[j0 + jj, b[jj]] += 1
    for jj in range(w):
        lo[jj] = min(lo[jj], v[jj])
        hi[jj] = max(hi[jj], v[jj])
    for k in range(thr.shape[0]):
        tk = thr[k]
        for jj in range(w):
            ct[k, jj] += v[jj] > tk


@njit(cache=True)
def store_tally(j0, lo, hi, ct, ext, cnt):
    """The batch's extremes ``lo``, ``hi`` and threshold counts ``ct`` from
    :func:`tally_row` into the sections' ``ext[j0 + jj] = [min, max]`` and ``cnt``."""
    for jj in range(lo.shape[0]):
        ext[j0 + jj, 0] = lo[jj]
        ext[j0 + jj, 1] = hi[jj]
        for k in range(ct.shape[0]):
            cnt[j0 + jj, k] += ct[k, jj]


@njit(cache=True)
def _mix_rows(s, j0, j1, logn, c, omit, q_lo, inv_w, thr, hist, ext, cnt, pbest, parg, t, tab):
    """Sections j0..j1 of every row of the vehicles' stresses ``s`` (a tuple of V arrays
    (n, m)): the mix's q (−inf where no vehicle's stress reaches ``omit``) into the
    histogram rows, extremes and threshold counts as :func:`reliability.engine._section_rows`
    does for one vehicle; each row's largest q over these sections and its section (first
    of equals; −1 when every q is −inf) into ``pbest[t]``, ``parg[t]``.  Returns the
    number of NaN stresses."""
    n = s[0].shape[0]
    n_v = len(s)
    w = j1 - j0
    n_thr = thr.shape[0]
    top = hist.shape[1] - 2.0
    v, b, lo, hi, ct = tally_buffers(ext, j0, j1, n_thr)
    bad = 0
    for i in range(n):
        best = -np.inf
        arg = -1
        for jj in range(w):
            q = -np.inf
            for k in range(n_v):
                x = np.float64(s[k][i, j0 + jj])
                if x != x:
                    bad += 1
                elif x >= omit:
                    tk = logn[k] + c * x
                    q = tk if q == -np.inf else _lse10(q, tk, tab)
            if q > best:
                best = q
                arg = j0 + jj
            v[jj] = q
            u = min(max((q - q_lo) * inv_w, -1.0), top)  # −1 → underflow, top → overflow
            b[jj] = np.uint32(u + 1.0)
        tally_row(v, b, j0, hist, lo, hi, thr, ct)
        pbest[t, i] = best
        parg[t, i] = arg
    store_tally(j0, lo, hi, ct, ext, cnt)
    return bad


@njit(parallel=True, cache=True)
def accumulate_mix(s, logn, c, omit, q_lo, inv_w, hist, ext, thr, cnt, pbest, parg, tab):
    """A mix's batch: the vehicles' stresses ``s`` (a tuple of V arrays (n, m), one dtype),
    ``logn`` (V,) = lg(share_v · cycles per passage); sections split over
    ``pbest.shape[0]`` threads (disjoint histogram rows).  Returns the NaN count."""
    m = s[0].shape[1]
    k = pbest.shape[0]
    bad = np.zeros(k, dtype=np.int64)
    for t in prange(k):
        bad[t] = _mix_rows(s, t * m // k, (t + 1) * m // k, logn, c, omit, q_lo, inv_w, thr,
                           hist, ext, cnt, pbest, parg, t, tab)
    return bad.sum()
