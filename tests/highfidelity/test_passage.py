"""The passage diagnostics' 20 Hz wheel load (issue 21)."""
import numpy as np
import pytest

from highfidelity.solver.passage import WHEEL_LOAD_CUTOFF_HZ, wheel_load_20hz


def amplitude_after_filter(freq_hz: float, fs: float = 1e4, seconds: float = 2.0) -> float:
    t = np.arange(int(seconds * fs)) / fs
    y = wheel_load_20hz(100.0 + np.sin(2 * np.pi * freq_hz * t), t)
    mid = slice(t.size // 4, 3 * t.size // 4)  # away from the ends
    return 0.5 * float(np.ptp(y[mid]))


@pytest.mark.parametrize("freq_hz", [2.0, 10.0, 20.0, 40.0, 100.0])
def test_wheel_load_filter_has_the_stated_response(freq_hz):
    """Reference: the analytic magnitude of the stated filter — a second-order
    Butterworth run forward and backward with its corner at 20/(√2 − 1)^¼ Hz has
    |H(f)| = 1/(1 + (f/f_c)^4), −3 dB (1/√2) at 20 Hz."""
    fc = WHEEL_LOAD_CUTOFF_HZ / (np.sqrt(2.0) - 1.0) ** 0.25
    expected = 1.0 / (1.0 + (freq_hz / fc) ** 4)
    assert amplitude_after_filter(freq_hz) == pytest.approx(expected, rel=2e-3, abs=1e-4)


def test_wheel_load_filter_is_zero_phase_and_keeps_a_constant():
    """Reference: a zero-phase filter does not move a symmetric pulse's peak in time, and
    a constant (the static load, padded by its own value at the ends) passes unchanged."""
    fs = 1e4
    t = np.arange(5000) / fs
    pulse = 50.0 + 30.0 * np.exp(-0.5 * ((t - 0.25) / 0.02) ** 2)
    y = wheel_load_20hz(pulse, t)
    assert abs(t[np.argmax(y)] - 0.25) <= 1.5 / fs
    assert np.allclose(wheel_load_20hz(np.full(t.size, 67.4), t), 67.4, rtol=1e-12)


def _scipy_20hz(x, t):
    """The filter as scipy.signal states it (solver 0.4.0's code before the cached
    designs): butter + sosfiltfilt with constant padding."""
    import math

    from scipy.signal import butter, sosfiltfilt

    fs = 1.0 / float(np.median(np.diff(t)))
    corner = WHEEL_LOAD_CUTOFF_HZ / (math.sqrt(2.0) - 1.0) ** 0.25
    sos = butter(2, corner, btype="low", fs=fs, output="sos")
    pad = min(x.size - 1, int(round(fs / WHEEL_LOAD_CUTOFF_HZ)) * 3)
    return sosfiltfilt(sos, x, padtype="constant", padlen=pad)


def test_cached_designs_are_scipys_to_the_last_bit(tmp_path, monkeypatch):
    """Reference: scipy.signal.butter and sosfilt_zi — a design stored in the disk cache
    and loaded by a process that has none (which spares it scipy.signal's import) equals
    scipy's bit for bit, so the 20 Hz factor is the one scipy's filter gives."""
    import math

    from scipy.signal import butter, sosfilt_zi

    from highfidelity.solver import passage

    monkeypatch.setenv("FROG_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(passage, "_DESIGNS", {})
    fs = 10000.0000000011
    passage._filter_design(fs)  # designed by scipy, stored
    assert list((tmp_path / "filter-designs").glob("*.npz"))
    monkeypatch.setattr(passage, "_DESIGNS", {})
    sos, zi = passage._filter_design(fs)  # loaded
    corner = WHEEL_LOAD_CUTOFF_HZ / (math.sqrt(2.0) - 1.0) ** 0.25
    ref = butter(2, corner, btype="low", fs=fs, output="sos")
    assert np.array_equal(sos, ref) and np.array_equal(zi, sosfilt_zi(ref))


@pytest.mark.parametrize("n,step_s", [(16, 1e-4), (300, 1e-4), (5041, 1e-4), (2000, 2e-4)])
def test_filter_is_scipys_sosfiltfilt_to_the_last_bit(n, step_s):
    """Reference: scipy.signal.sosfiltfilt on the same signal (t = step·Δt with three
    steps a sample, as the fast configuration records), equal bit for bit: the filter's
    passes are scipy's operations in scipy's order."""
    rng = np.random.default_rng(n)
    dt = step_s / 3.0
    t = np.array([3 * k * dt for k in range(n)])
    x = 80e3 + 30e3 * rng.standard_normal(n)
    assert np.array_equal(wheel_load_20hz(x, t), _scipy_20hz(x, t))
