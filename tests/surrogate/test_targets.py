"""Training targets: the damage-equivalent stress kernel and the per-section targets.

Oracle: Miner's rule on the semi-log S–N curve written out here, N = 10^((a − k S)/b) —
one cycle at S_eq must do the damage of the whole spectrum, for any intercept a.
"""
import numpy as np
import pytest

from highfidelity.params import ParameterError
from highfidelity.track.rainflow import damage_equivalent_stress
from surrogate.targets import (DEFAULT_GOODMAN_FACTOR, DEFAULT_SN_B_MPA, TargetSettings,
                               equivalent_stress_targets)

B, K, OMIT = 48.08, 1.07, 10.0


def miner_damage(s, n, a=472.01, b=B, k=K, omit=OMIT):
    s, n = np.asarray(s, float), np.asarray(n, float)
    keep = s >= omit
    return float(np.sum(n[keep] / 10.0 ** ((a - k * s[keep]) / b)))


def test_equivalent_stress_has_spectrum_damage():
    """1/N(S_eq) = Σ nᵢ/N(Sᵢ) (Miner), for two intercepts a; below-omission cycles drop out."""
    rng = np.random.default_rng(3)
    s = rng.uniform(0, 300, 40)
    n = rng.choice([0.5, 1.0, 3.0], 40)
    seq = damage_equivalent_stress(s, n, sn_b_mpa=B, goodman_factor=K, omission_level_mpa=OMIT)
    for a in (472.01, 441.75):
        assert 1.0 / 10.0 ** ((a - K * seq) / B) == pytest.approx(miner_damage(s, n, a), rel=1e-10)
    assert damage_equivalent_stress([150.0], [1.0], sn_b_mpa=B, goodman_factor=K,
                                    omission_level_mpa=OMIT) == pytest.approx(150.0)
    assert damage_equivalent_stress([5.0], [1.0], sn_b_mpa=B, goodman_factor=K,
                                    omission_level_mpa=OMIT) == -np.inf


def test_ragged_mode_equals_axis_mode_and_overflow_safe():
    """Segments of a ragged spectrum give the same S_eq as each segment alone; stresses
    whose 10^(kS/b) overflows float64 still give a finite answer (log-sum-exp)."""
    rng = np.random.default_rng(4)
    segs = [rng.uniform(0, 200, m) for m in (3, 0, 7, 1)]
    counts = [np.full(s.size, 0.5) for s in segs]
    off = np.concatenate([[0], np.cumsum([s.size for s in segs])])
    got = damage_equivalent_stress(np.concatenate(segs), np.concatenate(counts), sn_b_mpa=B,
                                   goodman_factor=K, omission_level_mpa=OMIT, offsets=off)
    for g, s, c in zip(got, segs, counts):
        want = damage_equivalent_stress(s, c, sn_b_mpa=B, goodman_factor=K, omission_level_mpa=OMIT)
        assert g == pytest.approx(want, rel=1e-12) or (g == want == -np.inf)
    big = damage_equivalent_stress([20000.0, 20000.0], [1.0, 1.0], sn_b_mpa=B, goodman_factor=K,
                                   omission_level_mpa=OMIT)
    assert big == pytest.approx(20000.0 + B / K * np.log10(2.0))
    with pytest.raises(ParameterError):
        damage_equivalent_stress([1.0, 2.0], [1.0, 1.0], sn_b_mpa=B, goodman_factor=K,
                                 omission_level_mpa=OMIT, offsets=[0, 3])


def test_reliability_layer_uses_the_same_kernel_and_defaults():
    """reliability.sn's S_eq is this kernel with LifeSettings' b, k, omission level, and the
    surrogate's default target parameters equal LifeSettings' defaults (DESIGN §5)."""
    from reliability.sn import LifeSettings, equivalent_stress

    st = LifeSettings()
    s = np.array([30.0, 120.0, 5.0, 200.0])
    n = np.array([1.0, 0.5, 1.0, 2.0])
    assert equivalent_stress(s, n, st) == damage_equivalent_stress(
        s, n, sn_b_mpa=st.sn_b_mpa, goodman_factor=st.goodman_factor,
        omission_level_mpa=st.omission_level_mpa)
    t = TargetSettings()
    assert t.matches(sn_b_mpa=st.sn_b_mpa, goodman_factor=st.goodman_factor,
                     amplitude=st.amplitude, omission_level_mpa=st.omission_level_mpa)
    assert DEFAULT_SN_B_MPA == 48.08
    assert DEFAULT_GOODMAN_FACTOR == pytest.approx(1180.0 / (1180.0 - 72.45), rel=1e-12)


def test_dataset_targets_amplitude_and_floor():
    """Per-case, per-section S_eq from (ranges, means, counts): peak amplitude uses
    mean + range/2, range amplitude the range; a section without damaging cycles sits at
    the floor (= omission level)."""
    cyc = [[(np.array([100.0, 40.0]), np.array([50.0, 0.0]), np.array([0.5, 1.0])),
            (np.array([4.0]), np.array([1.0]), np.array([1.0]))]]
    peak = equivalent_stress_targets(cyc, TargetSettings())
    rng = equivalent_stress_targets(cyc, TargetSettings(amplitude="range"))
    k, b = DEFAULT_GOODMAN_FACTOR, DEFAULT_SN_B_MPA
    want_peak = b / k * np.log10(0.5 * 10 ** (k * 100 / b) + 10 ** (k * 20 / b))
    want_rng = b / k * np.log10(0.5 * 10 ** (k * 100 / b) + 10 ** (k * 40 / b))
    assert peak[0, 0] == pytest.approx(want_peak, rel=1e-12)
    assert rng[0, 0] == pytest.approx(want_rng, rel=1e-12)
    assert peak[0, 1] == TargetSettings().equivalent_floor_mpa == 10.0
    with pytest.raises(ParameterError, match="amplitude"):
        TargetSettings(amplitude="peaks")
