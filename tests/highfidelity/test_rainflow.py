"""Rainflow counting against ASTM E1049-85's worked example, a naive twin and the
conservation laws of the three-point algorithm."""
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from highfidelity.params import ParameterError
from highfidelity.track.rainflow import rainflow, rainflow_sections, turning_points


# --- naive pure-Python twins ------------------------------------------------------------
def naive_turning_points(x):
    """Drop repeated values, keep the ends and every sign change of the slope."""
    x = list(x)
    dedup = [x[0]]
    for v in x[1:]:
        if v != dedup[-1]:
            dedup.append(v)
    if len(dedup) <= 2:
        return dedup
    out = [dedup[0]]
    for a, b, c in zip(dedup, dedup[1:], dedup[2:]):
        if (b - a) * (c - b) < 0:
            out.append(b)
    out.append(dedup[-1])
    return out


def naive_rainflow(x):
    """ASTM E1049-85 §5.4.4 steps 1–6, literally, with an explicit starting point S."""
    points = naive_turning_points(x)
    kept = []  # indices into points, not discarded
    start = 0
    cycles = []
    for i in range(len(points)):
        kept.append(i)
        while len(kept) >= 3:
            p1, p2, p3 = kept[-3], kept[-2], kept[-1]
            X = abs(points[p3] - points[p2])
            Y = abs(points[p2] - points[p1])
            if X < Y:
                break
            mean = 0.5 * (points[p1] + points[p2])
            if start in (p1, p2):
                cycles.append((Y, mean, 0.5))
                kept.remove(p1)
                start = p2
            else:
                cycles.append((Y, mean, 1.0))
                kept.remove(p1)
                kept.remove(p2)
    for a, b in zip(kept, kept[1:]):
        cycles.append((abs(points[b] - points[a]), 0.5 * (points[a] + points[b]), 0.5))
    return cycles


def test_astm_e1049_worked_example():
    """ASTM E1049-85 §5.4.4, Fig. 6 / Table 4: history -2,1,-3,5,-1,3,-4,4,-2 gives
    range 3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5 (and 10, 7, 5: none)."""
    c = rainflow([-2, 1, -3, 5, -1, 3, -4, 4, -2])
    table = Counter()
    for r, n in zip(c.ranges, c.counts):
        table[float(r)] += float(n)
    assert dict(table) == {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}
    # the only closed cycle is E–F (-1 → 3, mean 1); range 8 is two half cycles C–D, G–H
    closed = c.counts == 1.0
    assert list(zip(c.ranges[closed], c.means[closed])) == [(4.0, 1.0)]


def test_turning_points_simple_and_gate():
    """Reversals of a hand-made history; a gate of 1.5 removes the 1-unit ripple."""
    x = [0, 1, 1, 3, 2, 4, 4, 0, 0.5, -2]
    v, i = turning_points(x)
    assert v.tolist() == [0, 3, 2, 4, 0, 0.5, -2]
    assert i.tolist() == [0, 3, 4, 5, 7, 8, 9]
    v, _ = turning_points(x, gate=1.5)
    assert v.tolist() == [0, 4, -2]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-50, 50), min_size=0, max_size=80))
def test_matches_naive_twin_on_random_histories(values):
    """Same cycles (as a multiset of range, mean, count) as the literal ASTM twin."""
    if not values:
        c = rainflow(np.array([], dtype=float))
        assert c.ranges.size == 0
        return
    c = rainflow(np.array(values, dtype=float))
    got = sorted(zip(c.ranges.tolist(), c.means.tolist(), c.counts.tolist()))
    want = sorted(naive_rainflow(values))
    assert got == want


def test_conservation_laws_random_signal():
    """Exact invariants of the three-point algorithm: 2·Σcount = n_reversals − 1 and
    2·Σ(count·range) = total variation of the history."""
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.standard_normal(20_000)) + 5 * np.sin(np.arange(20_000) / 7.0)
    tp, _ = turning_points(x)
    c = rainflow(x)
    assert 2 * c.counts.sum() == tp.size - 1
    np.testing.assert_allclose(2 * np.sum(c.counts * c.ranges), np.abs(np.diff(x)).sum(),
                               rtol=1e-12)


def test_sections_match_per_column():
    """The per-section ragged output equals rainflow() of each column."""
    rng = np.random.default_rng(2)
    h = rng.standard_normal((500, 7)).cumsum(axis=0)
    h[:, 3] = 1.0  # a constant section has no cycle
    sc = rainflow_sections(h)
    assert sc.offsets.shape == (8,) and sc.n_sections == 7
    for j in range(7):
        ref = rainflow(h[:, j])
        got = sc.section(j)
        np.testing.assert_array_equal(got.ranges, ref.ranges)
        np.testing.assert_array_equal(got.means, ref.means)
        np.testing.assert_array_equal(got.counts, ref.counts)
    assert sc.section(3).ranges.size == 0


def test_bad_input():
    with pytest.raises(ParameterError, match="1-D"):
        rainflow(np.zeros((3, 3)))
    with pytest.raises(ParameterError, match="NaN"):
        rainflow([0.0, np.nan, 1.0])
    with pytest.raises(ParameterError, match="gate"):
        rainflow([0.0, 1.0], gate=-1)
    with pytest.raises(ParameterError, match="n_time"):
        rainflow_sections(np.zeros(4))
