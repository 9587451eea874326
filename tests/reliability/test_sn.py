"""S–N / Goodman / Miner life model against closed forms of DESIGN §5 and properties."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from highfidelity.params import ParameterError
from highfidelity.track.rainflow import rainflow_sections
from reliability.sn import (
    LifeSettings,
    TrafficMix,
    cycle_stress,
    cycles_to_failure,
    damage,
    equivalent_stress,
    equivalent_stress_sections,
    life_passages,
    passage_stress,
)

S = LifeSettings()


def test_thermal_stress_and_goodman_factor():
    """σ_t = E α ΔT = 210e3 MPa · 11.5e-6 · 30 = 72.45 MPa; k = 1180/(1180 − 72.45)."""
    assert S.thermal_stress_mpa == pytest.approx(72.45, abs=1e-9)
    assert S.goodman_factor == pytest.approx(1180.0 / (1180.0 - 72.45), rel=1e-12)
    s2 = S.replace(residual_stress_mpa=-100.0)
    assert s2.goodman_factor == pytest.approx(1180.0 / (1180.0 - 72.45 + 100.0), rel=1e-12)


def test_table2_constants_and_formula():
    """N from N = 10^((a − S σ_b/(σ_b − σ_t − σ_c))/b) with Table 2's a, b, by hand."""
    for level, a in [(99, 472.01), (99.9, 455.46), (99.99, 441.75)]:
        assert S.sn_constants(level) == (a, 48.08)
        for s in (60.0, 150.0, 300.0):
            want = 10 ** ((a - s * 1180.0 / (1180.0 - 72.45)) / 48.08)
            assert cycles_to_failure(s, level, S) == pytest.approx(want, rel=1e-12)
    # without mean stress the curve is S = a − b lg N itself
    s0 = S.replace(temperature_drop_degc=0.0)
    n = cycles_to_failure(472.01 - 48.08 * 6.0, 99, s0)
    assert n == pytest.approx(1e6, rel=1e-12)


def test_constant_amplitude_life_equals_curve():
    """Miner on a constant-amplitude spectrum of n cycles: D = n/N(S), life = N(S)/n."""
    s = 180.0
    n_ref = cycles_to_failure(s, 99.9, S)
    assert damage(np.full(1000, s), 1.0, 99.9, S) == pytest.approx(1000 / n_ref, rel=1e-12)
    assert life_passages(s, 99.9, S) == pytest.approx(n_ref / 4.0, rel=1e-12)
    assert life_passages(s, 99.9, S.replace(cycles_per_passage=1)) == pytest.approx(n_ref)


def test_miner_sum_of_known_spectrum_and_omission():
    """Two-block spectrum: D = n1/N1 + n2/N2; cycles below the omission level add 0."""
    s = np.array([120.0, 200.0, 5.0])
    n = np.array([1e4, 1e2, 1e9])
    n1, n2 = cycles_to_failure(120.0, 99, S), cycles_to_failure(200.0, 99, S)
    assert damage(s, n, 99, S) == pytest.approx(1e4 / n1 + 1e2 / n2, rel=1e-12)
    assert np.isinf(cycles_to_failure(5.0, 99, S))
    with_small = damage(s, n, 99, S.replace(omission_level_mpa=0.0))
    assert with_small > damage(s, n, 99, S)


def test_equivalent_stress_reproduces_damage_all_levels():
    """One cycle at S_eq has the Miner damage of the spectrum, at every level (common b)."""
    rng = np.random.default_rng(0)
    s = rng.uniform(20, 250, 50)
    n = rng.choice([0.5, 1.0], 50)
    s_eq = equivalent_stress(s, n, S)
    for level in S.survival_levels_pct:
        assert 1.0 / cycles_to_failure(s_eq, level, S) == pytest.approx(damage(s, n, level, S), rel=1e-10)
    assert equivalent_stress([150.0], [1.0], S) == pytest.approx(150.0)
    assert equivalent_stress([1.0, 2.0], [1.0, 1.0], S) == -np.inf


def test_rainflow_passage_stress():
    """Rainflow S_eq per section equals S_eq of rainflow cycles; the peak definition takes
    the passage maximum (or max − min)."""
    t = np.linspace(0, 1, 2001)
    h = np.stack([150 * np.exp(-((t - 0.3) / 0.02) ** 2) + 150 * np.exp(-((t - 0.6) / 0.02) ** 2)
                  - 20 * np.exp(-((t - 0.45) / 0.05) ** 2),
                  np.zeros_like(t)], axis=1)
    assert passage_stress(h, S)[0] == pytest.approx(h[:, 0].max())
    assert passage_stress(h, S.replace(amplitude="range"))[0] == pytest.approx(np.ptp(h[:, 0]))
    rf = S.replace(cycle_definition="rainflow")
    got = passage_stress(h, rf)
    c = rainflow_sections(h).section(0)
    assert got[0] == pytest.approx(equivalent_stress(cycle_stress(c.ranges, c.means, rf), c.counts, rf))
    assert got[1] == -np.inf  # no damaging cycle in an unloaded section
    sc = rainflow_sections(h)
    np.testing.assert_allclose(equivalent_stress_sections(sc, rf), got)
    assert rf.passage_cycle_count == 1.0 and S.passage_cycle_count == 4.0


@settings(max_examples=50, deadline=None)
@given(st.floats(20, 400), st.floats(0.1, 100))
def test_higher_stress_shorter_life(s, ds):
    for level in (99, 99.9, 99.99):
        assert life_passages(s + ds, level, S) < life_passages(s, level, S)


@settings(max_examples=50, deadline=None)
@given(st.floats(11, 500))
def test_higher_survival_shorter_life(s):
    lives = [life_passages(s, lv, S) for lv in (99, 99.9, 99.99)]
    assert lives[0] > lives[1] > lives[2]


def test_traffic_mix_years_and_tonnage():
    """Years = passages/(365 Σ n/day); T_f = T₀/D_T with T₀ the daily tonnage."""
    tm = TrafficMix.from_counts({"passenger": 100, "freight": 50}, {"passenger": 60, "freight": 90})
    d = {"passenger": np.array([1e-7]), "freight": np.array([4e-7])}
    d_day = 100 * 1e-7 + 50 * 4e-7
    assert tm.life_years_from_damage(d)[0] == pytest.approx(1 / d_day / 365.0, rel=1e-12)
    life = 1 / tm.damage_per_passage(d)
    assert tm.life_mgt(life)[0] == pytest.approx((100 * 60 + 50 * 90) / d_day / 1e6, rel=1e-12)
    tm2 = TrafficMix.parse("passenger=120, freight=40")
    assert tm2.vehicles == ("passenger", "freight") and tm2.total_per_day == 160
    assert all(t > 0 for t in tm2.gross_tonnes)


def test_bad_input():
    with pytest.raises(ParameterError, match=r"allowed: 99, 99.9, 99.99"):
        cycles_to_failure(100.0, 95, S)
    with pytest.raises(ParameterError, match="cycle_definition"):
        LifeSettings(cycle_definition="peaks")
    with pytest.raises(ParameterError, match="traffic.freight"):
        TrafficMix.parse("passenger=10,freight=-3")
    with pytest.raises(ParameterError, match="unknown vehicle"):
        TrafficMix.parse("tram=10")
    with pytest.raises(ParameterError, match="same"):
        LifeSettings(sn_a_mpa=(1.0, 2.0))
    with pytest.raises(ParameterError, match="mean stress"):
        LifeSettings(residual_stress_mpa=1000, temperature_drop_degc=100)
    with pytest.raises(ParameterError, match="unknown key"):
        LifeSettings.from_dict({"omission_mpa": 3})
    assert not math.isnan(S.goodman_factor)


def test_toml_roundtrip(tmp_path):
    s = S.replace(survival_levels_pct=(99.0, 99.9), sn_a_mpa=(472.01, 455.46))
    p = s.to_toml(tmp_path / "life.toml")
    assert LifeSettings.from_toml(p) == s
