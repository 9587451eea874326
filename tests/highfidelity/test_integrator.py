"""Zhai's explicit two-step method on oscillators with known solutions."""
import numpy as np
import pytest

from highfidelity.solver.integrator import ZHAI_PHI, ZHAI_PSI, integrate_linear


def amplification_matrix(omega_dt, psi=ZHAI_PSI, phi=ZHAI_PHI):
    """Amplification matrix of Zhai's method for x'' = -ω² x, state (x_n, h v_n, x_{n-1}).

    Derived by hand from the update formulas of Zhai (1996), eqs. (1)–(2), independent of
    the kernel.
    """
    o2 = omega_dt**2
    return np.array([
        [1 - (0.5 + psi) * o2, 1.0, psi * o2],
        [-(1 + phi) * o2, 1.0, phi * o2],
        [1.0, 0.0, 0.0],
    ])


def critical_omega_dt():
    """Largest ω·Δt with spectral radius ≤ 1 (bisection on the amplification matrix)."""
    lo, hi = 0.1, 3.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if max(abs(np.linalg.eigvals(amplification_matrix(mid)))) <= 1 + 1e-12:
            lo = mid
        else:
            hi = mid
    return lo


def sdof(omega, dt, t_end, x0=1.0, zeta=0.0):
    m = np.array([1.0])
    K = np.array([[float(omega) ** 2]])
    C = np.array([[2.0 * zeta * omega]])
    n = int(round(t_end / dt))
    h = integrate_linear(1 / m, K, C, np.zeros(1), np.array([x0]), np.zeros(1), dt, n,
                         ZHAI_PSI, ZHAI_PHI)
    return h[:, 0]


def test_stability_limit_matches_amplification_matrix():
    """Reference: spectral radius of the hand-derived amplification matrix.

    Just below the critical ω·Δt the kernel's response stays bounded for 20,000 steps;
    just above it grows without bound.
    """
    oc = critical_omega_dt()
    # ψ = φ = 1/2: no numerical dissipation below the limit, which is ω·Δt = 2 (as for
    # central differences)
    assert abs(oc - 2.0) < 1e-6
    omega = 100.0
    stable = sdof(omega, 0.98 * oc / omega, 20000 * 0.98 * oc / omega)
    unstable = sdof(omega, 1.05 * oc / omega, 20000 * 1.05 * oc / omega)
    assert np.max(np.abs(stable)) < 10
    assert not np.all(np.isfinite(unstable)) or np.max(np.abs(unstable)) > 1e6


def test_observed_order_of_accuracy():
    """Reference: closed form x = cos ωt; the fitted log–log slope of the error at
    t = 1 s against Δt is the method's observed order (second order expected)."""
    omega = 2 * np.pi
    dts = np.array([1e-2, 5e-3, 2.5e-3, 1.25e-3])
    errs = []
    for dt in dts:
        x = sdof(omega, dt, 1.0)
        t = np.arange(x.size) * dt
        errs.append(np.max(np.abs(x - np.cos(omega * t))))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 1.8 < slope < 2.3, slope


def test_energy_of_undamped_oscillator_is_conserved_at_small_steps():
    """Reference: energy conservation of x'' + ω²x = 0; at ω·Δt = 0.01 the method's
    numerical dissipation over 100 periods stays below 0.5 %."""
    omega = 10.0
    dt = 0.01 / omega
    x = sdof(omega, dt, 100 * 2 * np.pi / omega)
    v = np.gradient(x, dt)
    e = 0.5 * v[10:-10] ** 2 + 0.5 * omega**2 * x[10:-10] ** 2
    assert abs(e[-1] / e[0] - 1) < 5e-3


def test_damped_oscillator_decay_rate():
    """Reference: x = e^{-ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t) for ζ = 0.05."""
    omega, zeta, dt = 20.0, 0.05, 1e-4
    t = np.arange(int(round(2.0 / dt)) + 1) * dt
    x = sdof(omega, dt, 2.0, zeta=zeta)
    wd = omega * np.sqrt(1 - zeta**2)
    exact = np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    assert np.max(np.abs(x - exact)) < 1e-3
