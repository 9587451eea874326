"""Rainflow cycle counting (ASTM E1049-85 §5.4.4) of stress histories.

Two stages, as in pyLife's detector/recorder split:

1. :func:`turning_points` reduces a history to its reversals (peaks and valleys), with an
   optional hysteresis gate that drops reversals smaller than the gate.
2. The three-point algorithm of ASTM E1049-85 §5.4.4 extracts closed cycles from the
   reversals; what is left at the end (the *residue*) is counted as half cycles.

What to keep (omission of tiny cycles, range vs peak, Goodman...) is decided by the life
model (:mod:`reliability.sn`), not here: this module returns every cycle.

The per-section version :func:`rainflow_sections` counts every column of an
``(n_time, n_sections)`` history and returns a compact ragged representation (flat
arrays plus offsets) that maps directly onto Parquet list columns.

Conservation laws that hold exactly (used by the tests):

* ``2 Σ count = n_turning_points − 1`` — every half cycle of the reversal sequence is
  counted exactly once;
* ``2 Σ count · range = Σ |Δ turning points|`` — the total variation of the history
  (ungated) is distributed over the cycles without loss.

References
----------
.. [1] ASTM E1049-85 (reapproved 2017), *Standard Practices for Cycle Counting in Fatigue
   Analysis*, §5.4.4 "Rainflow counting", Fig. 6 and Table 4 (worked example).
.. [2] Downing, S. D., Socie, D. F. (1982). Simple rainflow counting algorithms.
   *Int. J. Fatigue* 4(1), 31–40.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..kernel_cache import guard
from ..params import ParameterError, check_number

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = ["Cycles", "SectionCycles", "turning_points", "rainflow", "rainflow_sections",
           "damage_equivalent_stress"]


class Cycles(NamedTuple):
    """Rainflow cycles of one history (same unit as the history, e.g. MPa).

    ``ranges`` are max − min of each cycle (≥ 0), ``means`` (max + min)/2, ``counts`` 1.0
    for a closed cycle and 0.5 for a half cycle from the residue.
    """

    ranges: np.ndarray
    means: np.ndarray
    counts: np.ndarray


class SectionCycles(NamedTuple):
    """Rainflow cycles of many sections, ragged: section ``j`` owns the flat slice
    ``offsets[j]:offsets[j + 1]`` of ``ranges``, ``means`` and ``counts``."""

    ranges: np.ndarray
    means: np.ndarray
    counts: np.ndarray
    offsets: np.ndarray

    @property
    def n_sections(self) -> int:
        return int(self.offsets.shape[0] - 1)

    def section(self, j: int) -> Cycles:
        """The cycles of section ``j``."""
        lo, hi = int(self.offsets[j]), int(self.offsets[j + 1])
        return Cycles(self.ranges[lo:hi], self.means[lo:hi], self.counts[lo:hi])


# --- kernels ---------------------------------------------------------------------------
@njit(cache=True)
def _turning_points_kernel(x, gate, values, index):
    """Reversals of ``x`` into ``values``/``index`` (len ≥ len(x)); returns their number.

    A reversal is accepted only when the history has moved back by more than ``gate``
    from the running extremum (``gate = 0``: any strict reversal).  Plateaus keep their
    first sample.  The first sample is always kept; the last extremum is always kept.
    """
    n = x.shape[0]
    if n == 0:
        return 0
    values[0] = x[0]
    index[0] = 0
    k = 1
    direction = 0  # 0 undecided, +1 rising, -1 falling
    cand = x[0]
    cand_i = 0
    for i in range(1, n):
        v = x[i]
        if direction == 0:
            if v - x[0] > gate:
                direction = 1
                cand = v
                cand_i = i
            elif x[0] - v > gate:
                direction = -1
                cand = v
                cand_i = i
        elif direction == 1:
            if v > cand:
                cand = v
                cand_i = i
            elif cand - v > gate:
                values[k] = cand
                index[k] = cand_i
                k += 1
                direction = -1
                cand = v
                cand_i = i
        else:
            if v < cand:
                cand = v
                cand_i = i
            elif v - cand > gate:
                values[k] = cand
                index[k] = cand_i
                k += 1
                direction = 1
                cand = v
                cand_i = i
    if direction != 0:
        values[k] = cand
        index[k] = cand_i
        k += 1
    return k


@njit(cache=True)
def _rainflow_kernel(tp, stack, ranges, means, counts):
    """ASTM E1049-85 §5.4.4 on reversals ``tp``; writes cycles, returns their number.

    ``stack`` is scratch of len(tp).  The starting point S of the standard is always the
    bottom of the stack, so "range Y contains S" is "the stack holds exactly 3 points".
    """
    sp = 0
    nc = 0
    for i in range(tp.shape[0]):
        stack[sp] = tp[i]
        sp += 1
        while sp >= 3:
            x = abs(stack[sp - 1] - stack[sp - 2])
            y = abs(stack[sp - 2] - stack[sp - 3])
            if x < y:
                break
            if sp == 3:
                # Y contains S: half cycle, discard its first point, S moves on.
                ranges[nc] = y
                means[nc] = 0.5 * (stack[0] + stack[1])
                counts[nc] = 0.5
                nc += 1
                stack[0] = stack[1]
                stack[1] = stack[2]
                sp = 2
            else:
                # full cycle Y; discard its two points, keep the latest.
                ranges[nc] = y
                means[nc] = 0.5 * (stack[sp - 2] + stack[sp - 3])
                counts[nc] = 1.0
                nc += 1
                stack[sp - 3] = stack[sp - 1]
                sp -= 2
    # residue: every remaining range is a half cycle (step 6)
    for j in range(sp - 1):
        ranges[nc] = abs(stack[j + 1] - stack[j])
        means[nc] = 0.5 * (stack[j + 1] + stack[j])
        counts[nc] = 0.5
        nc += 1
    return nc


@njit(cache=True)
def _sections_kernel(history, gate, offsets_out, ranges, means, counts, fill):
    """Count every column of ``history``.

    With ``fill = False`` only the number of cycles per section is written to
    ``offsets_out[1:]`` (cumulative); with ``fill = True`` the cycles are written into
    the flat arrays at those offsets.  Two passes keep the output exactly sized.
    """
    n_time, n_sec = history.shape
    col = np.empty(n_time)
    tpv = np.empty(n_time)
    tpi = np.empty(n_time, dtype=np.int64)
    stack = np.empty(n_time)
    r = np.empty(n_time)
    m = np.empty(n_time)
    c = np.empty(n_time)
    if not fill:
        offsets_out[0] = 0
    for j in range(n_sec):
        for i in range(n_time):
            col[i] = history[i, j]
        k = _turning_points_kernel(col, gate, tpv, tpi)
        nc = _rainflow_kernel(tpv[:k], stack, r, m, c)
        if fill:
            o = offsets_out[j]
            for q in range(nc):
                ranges[o + q] = r[q]
                means[o + q] = m[q]
                counts[o + q] = c[q]
        else:
            offsets_out[j + 1] = offsets_out[j] + nc
    return 0


# --- public wrappers -------------------------------------------------------------------
def _as_history_1d(signal) -> np.ndarray:
    x = np.ascontiguousarray(signal, dtype=np.float64)
    if x.ndim != 1:
        raise ParameterError(f"rainflow: expected a 1-D signal, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ParameterError("rainflow: the signal contains NaN or inf")
    return x


def turning_points(signal, *, gate: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Peaks and valleys of a 1-D history.

    Parameters
    ----------
    signal : array_like, shape (n,)
        The history (e.g. stress in MPa).
    gate : float, optional
        Hysteresis gate in the signal's unit (≥ 0): a reversal smaller than or equal to
        ``gate`` is ignored (filtering of small vibration ripple).  0 keeps every strict
        reversal.

    Returns
    -------
    values, index : ndarray
        Values of the turning points and their sample indices; the first sample and the
        last extremum are always included.
    """
    x = _as_history_1d(signal)
    g = check_number("rainflow.gate", gate, 0.0)
    values = np.empty(x.shape[0])
    index = np.empty(x.shape[0], dtype=np.int64)
    k = _turning_points_kernel(x, g, values, index)
    return values[:k].copy(), index[:k].copy()


def rainflow(signal, *, gate: float = 0.0) -> Cycles:
    """Rainflow cycles (ASTM E1049-85 §5.4.4) of a 1-D history.

    Parameters
    ----------
    signal : array_like, shape (n,)
        The history (e.g. rail-bottom stress in MPa).
    gate : float, optional
        Hysteresis gate for :func:`turning_points` (same unit as ``signal``).

    Returns
    -------
    Cycles
        ``(ranges, means, counts)``, counts 1.0 for closed cycles and 0.5 for the
        residue's half cycles, in the order they are extracted.

    References
    ----------
    .. [1] ASTM E1049-85 (2017), §5.4.4.
    """
    tp, _ = turning_points(signal, gate=gate)
    n = tp.shape[0]
    ranges = np.empty(n)
    means = np.empty(n)
    counts = np.empty(n)
    nc = _rainflow_kernel(tp, np.empty(n), ranges, means, counts)
    return Cycles(ranges[:nc].copy(), means[:nc].copy(), counts[:nc].copy())


def rainflow_sections(history, *, gate: float = 0.0) -> SectionCycles:
    """Rainflow cycles of every section of a history.

    Parameters
    ----------
    history : array_like, shape (n_time, n_sections)
        E.g. rail-bottom stress σ(t, section) in MPa.
    gate : float, optional
        Hysteresis gate, as for :func:`turning_points`.

    Returns
    -------
    SectionCycles
        Flat ``ranges``, ``means``, ``counts`` and ``offsets`` (int64, n_sections + 1);
        section ``j``'s cycles are the slice ``offsets[j]:offsets[j+1]``.
    """
    h = np.asarray(history, dtype=np.float64)
    if h.ndim != 2:
        raise ParameterError(
            f"rainflow: expected a (n_time, n_sections) history, got shape {h.shape}"
        )
    if not np.all(np.isfinite(h)):
        raise ParameterError("rainflow: the history contains NaN or inf")
    g = check_number("rainflow.gate", gate, 0.0)
    n_sec = h.shape[1]
    offsets = np.zeros(n_sec + 1, dtype=np.int64)
    empty = np.empty(0)
    _sections_kernel(h, g, offsets, empty, empty, empty, False)
    total = int(offsets[-1])
    ranges = np.empty(total)
    means = np.empty(total)
    counts = np.empty(total)
    _sections_kernel(h, g, offsets, ranges, means, counts, True)
    return SectionCycles(ranges, means, counts, offsets)


def damage_equivalent_stress(stress_mpa, counts, *, sn_b_mpa: float, goodman_factor: float,
                             omission_level_mpa: float, offsets=None, axis: int = -1) -> np.ndarray:
    """Damage-equivalent stress of a cycle spectrum on a semi-log S–N curve.

    ``S_eq = (b/k) lg Σ nᵢ 10^(k Sᵢ/b)`` over the cycles with ``Sᵢ ≥ omission_level_mpa``
    and ``nᵢ > 0``: the stress of **one** cycle with the same Miner damage on
    ``S = a − b lg N`` with the Goodman factor ``k`` (``N = 10^((a − k S)/b)``), for any
    intercept a.  ``-inf`` where no cycle reaches the omission level.  Evaluated as a
    base-10 log-sum-exp, so large ``k S/b`` does not overflow.

    Parameters
    ----------
    stress_mpa : array_like
        Cycle stress Sᵢ (MPa): the cycle's peak (mean + range/2) or its range — the caller
        decides.
    counts : array_like
        Cycle counts nᵢ (1 closed cycle, 0.5 half cycle); broadcast against ``stress_mpa``.
    sn_b_mpa : float
        Slope b of the S–N curve (MPa per decade), > 0.
    goodman_factor : float
        k = σ_b/(σ_b − σ_t − σ_c), > 0.
    omission_level_mpa : float
        Cycles with Sᵢ below it do no damage (≥ 0).
    offsets : array_like of int, optional
        Ragged mode (the :class:`SectionCycles` layout): 1-D ``stress_mpa``/``counts``,
        segment ``j`` is ``offsets[j]:offsets[j+1]``; returns one value per segment.
    axis : int, optional
        Without ``offsets``: the axis summed over.

    Returns
    -------
    ndarray
        S_eq in MPa.

    References
    ----------
    .. [1] Miner, M. A. (1945). Cumulative damage in fatigue. *J. Appl. Mech.* 12,
       A159–A164.
    .. [2] Source study, Table 2 and its Goodman correction (DESIGN §5).
    """
    b = check_number("damage_equivalent_stress.sn_b_mpa", sn_b_mpa, 0.0, lo_open=True)
    k = check_number("damage_equivalent_stress.goodman_factor", goodman_factor, 0.0, lo_open=True)
    omit = check_number("damage_equivalent_stress.omission_level_mpa", omission_level_mpa, 0.0)
    s = np.asarray(stress_mpa, dtype=np.float64)
    if np.isnan(s).any():
        raise ParameterError("damage_equivalent_stress: stress contains NaN")
    n = np.broadcast_to(np.asarray(counts, dtype=np.float64), s.shape)
    if np.any(n < 0):
        raise ParameterError("damage_equivalent_stress: cycle counts must be ≥ 0")
    c = k / b
    keep = (s >= omit) & (n > 0)
    if offsets is None:
        e = np.where(keep, c * s, -np.inf)
        m = np.max(e, axis=axis, keepdims=True, initial=-np.inf)
        m_safe = np.where(np.isfinite(m), m, 0.0)
        tot = np.sum(np.where(keep, n * np.power(10.0, e - m_safe), 0.0), axis=axis,
                     keepdims=True)
        with np.errstate(divide="ignore"):
            out = (m_safe + np.log10(tot)) / c
        return np.squeeze(out, axis=axis)
    off = np.asarray(offsets, dtype=np.int64)
    if s.ndim != 1 or off.ndim != 1 or off.size < 1 or off[0] != 0 or off[-1] != s.size \
            or np.any(np.diff(off) < 0):
        raise ParameterError("damage_equivalent_stress: offsets must rise from 0 to the number "
                             "of cycles of a 1-D spectrum")
    n_seg = off.size - 1
    ids = np.repeat(np.arange(n_seg), np.diff(off))
    m = np.full(n_seg, -np.inf)
    np.maximum.at(m, ids[keep], c * s[keep])
    m_safe = np.where(np.isfinite(m), m, 0.0)
    w = np.where(keep, n * np.power(10.0, np.where(keep, c * s - m_safe[ids], 0.0)), 0.0)
    tot = np.bincount(ids, weights=w, minlength=n_seg)
    with np.errstate(divide="ignore"):
        return (m_safe + np.log10(tot)) / c
