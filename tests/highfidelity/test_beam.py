"""Timoshenko beam element against closed-form Timoshenko-beam solutions, mesh-convergence
rates and the Euler–Bernoulli limit."""
import numpy as np
import pytest
import scipy.linalg as sl

from highfidelity.track.beam import (
    consistent_mass_matrix,
    hermite_shape,
    hermite_shape_dx,
    lumped_mass,
    shear_parameter,
    stiffness_matrix,
)

# A rail-like section (CHN60 published values; shear area an assumed 0.45 A).
E = 214e9
G = E / (2 * 1.3)
RHO = 7850.0
A = 77.45e-4
I = 3217e-8
AS = 0.45 * A


def assemble(n, length, *, shear_area=AS, mass="consistent"):
    """Prismatic beam of ``n`` equal elements: dense K, M with DOFs [w0, θ0, w1, θ1 …]."""
    h = length / n
    phi = shear_parameter(E, I, G, shear_area, h)
    ke = stiffness_matrix(E, I, phi, h)
    if mass == "consistent":
        me = consistent_mass_matrix(RHO, A, I, phi, h)
    else:
        me = np.diag(lumped_mass(RHO, A, I, phi, h))
    N = 2 * (n + 1)
    K = np.zeros((N, N))
    M = np.zeros((N, N))
    for e in range(n):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    return K, M


def solve(K, f, fixed):
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    u = np.zeros(K.shape[0])
    u[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
    return u


def ss_timoshenko_frequency(length, mode=1, shear_area=AS):
    """Exact simply supported Timoshenko-beam frequency (rad/s), shear + rotary inertia.

    Timoshenko (1921): with w = W sin(kx), k = nπ/L, the two field equations give
    (ρAρI/κGA) ω⁴ − (ρA + ρI k² + ρA EI k²/κGA) ω² + EI k⁴ = 0; take the lower root.
    """
    k = mode * np.pi / length
    a = RHO * A * RHO * I / (G * shear_area)
    b = -(RHO * A + RHO * I * k * k + RHO * A * E * I * k * k / (G * shear_area))
    c = E * I * k**4
    return np.sqrt((-b - np.sqrt(b * b - 4 * a * c)) / (2 * a))


@pytest.mark.parametrize("n", [1, 3, 10])
def test_cantilever_tip_deflection_closed_form(n):
    """Cantilever with a tip load: δ = PL³/3EI + PL/κGA and θ_tip = PL²/2EI (Timoshenko
    beam, e.g. Timoshenko & Gere, *Mechanics of Materials*).  The element is exact for
    end loads, so any mesh reproduces it to round-off."""
    L, P = 0.6, 1.0e5
    K, _ = assemble(n, L)
    f = np.zeros(K.shape[0])
    f[-2] = P
    u = solve(K, f, [0, 1])
    assert u[-2] == pytest.approx(P * L**3 / (3 * E * I) + P * L / (G * AS), rel=1e-10)
    assert u[-1] == pytest.approx(P * L**2 / (2 * E * I), rel=1e-10)
    # shear really matters for this short beam (else the test could not tell)
    assert P * L / (G * AS) > 0.1 * P * L**3 / (3 * E * I)


@pytest.mark.parametrize("n", [2, 6])
def test_simply_supported_central_load_closed_form(n):
    """Simply supported beam, central load: δ_mid = PL³/48EI + PL/4κGA (Timoshenko beam)."""
    L, P = 0.9, 2.0e5
    K, _ = assemble(n, L)
    f = np.zeros(K.shape[0])
    f[2 * (n // 2)] = P
    u = solve(K, f, [0, 2 * n])
    assert u[2 * (n // 2)] == pytest.approx(P * L**3 / (48 * E * I) + P * L / (4 * G * AS), rel=1e-10)
    # end slope: PL²/16EI (shear adds no rotation at the supports)
    assert u[1] == pytest.approx(P * L**2 / (16 * E * I), rel=1e-10)


@pytest.mark.parametrize("xi", [0.2, 0.5, 0.83])
def test_point_load_inside_element_work_equivalent_is_exact(xi):
    """A point load at a from the clamp of a one-element cantilever, distributed with the
    interdependent shape functions, gives the exact Timoshenko tip deflection
    δ = Pa³/3EI + Pa²(L−a)/2EI + Pa/κGA and tip rotation Pa²/2EI (superposition)."""
    L, P = 0.6, 1.0e5
    a = xi * L
    phi = shear_parameter(E, I, G, AS, L)
    k = stiffness_matrix(E, I, phi, L)
    f = P * hermite_shape(xi, L, phi)
    u = np.linalg.solve(k[2:, 2:], f[2:])
    assert u[0] == pytest.approx(P * a**3 / (3 * E * I) + P * a**2 * (L - a) / (2 * E * I) + P * a / (G * AS), rel=1e-10)
    assert u[1] == pytest.approx(P * a**2 / (2 * E * I), rel=1e-10)


def test_shape_functions_partition_nodality_and_derivative():
    """Nodality, partition of unity, rigid rotation reproduced, and dN/dx equal to a
    central finite difference of N."""
    L = 0.15
    for phi in (0.0, 3.0):
        np.testing.assert_allclose(hermite_shape(0.0, L, phi), [1, 0, 0, 0], atol=1e-15)
        np.testing.assert_allclose(hermite_shape(1.0, L, phi), [0, 0, 1, 0], atol=1e-15)
        for xi in (0.1, 0.4, 0.77):
            n = hermite_shape(xi, L, phi)
            assert n[0] + n[2] == pytest.approx(1.0)
            # rigid rotation w = x, θ = 1 is in the interpolation space
            assert n @ np.array([0.0, 1.0, L, 1.0]) == pytest.approx(xi * L)
            d = 1e-6
            fd = (hermite_shape(xi + d, L, phi) - hermite_shape(xi - d, L, phi)) / (2 * d * L)
            np.testing.assert_allclose(hermite_shape_dx(xi, L, phi), fd, rtol=1e-6, atol=1e-8)


def test_slender_limit_is_euler_bernoulli():
    """Φ → 0 (huge shear area): the stiffness tends to the Euler–Bernoulli (Hermite) matrix
    EI/L³·[[12, 6L, −12, 6L], …] and a cantilever tip deflection to PL³/3EI."""
    L = 2.0
    euler = E * I / L**3 * np.array(
        [[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
         [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]]
    )
    errs = []
    for scale in (1.0, 10.0, 100.0, 1000.0):
        phi = shear_parameter(E, I, G, AS * scale, L)
        errs.append(np.max(np.abs(stiffness_matrix(E, I, phi, L) - euler)) / np.max(np.abs(euler)))
    assert errs[-1] < 1e-4
    # error proportional to Φ ∝ 1/shear area
    assert np.polyfit(np.log([1, 10, 100, 1000]), np.log(errs), 1)[0] == pytest.approx(-1.0, abs=0.05)
    K, _ = assemble(4, L, shear_area=AS * 1e6)
    f = np.zeros(K.shape[0])
    f[-2] = 1.0
    assert solve(K, f, [0, 1])[-2] == pytest.approx(L**3 / (3 * E * I), rel=1e-5)


def test_mass_matrices_rigid_body_and_symmetry():
    """Rigid translation carries the element mass ρAL (consistent and lumped); rotation
    about the mid-point has inertia ρA L³/12 + ρI L (consistent, exact for a rigid
    rotation which the interpolation reproduces); matrices are symmetric."""
    L = 0.15
    phi = shear_parameter(E, I, G, AS, L)
    m = consistent_mass_matrix(RHO, A, I, phi, L)
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-14)
    t = np.array([1.0, 0.0, 1.0, 0.0])
    assert t @ m @ t == pytest.approx(RHO * A * L)
    r = np.array([-L / 2, 1.0, L / 2, 1.0])
    assert r @ m @ r == pytest.approx(RHO * A * L**3 / 12 + RHO * I * L)
    ml = lumped_mass(RHO, A, I, phi, L)
    assert ml[0] + ml[2] == pytest.approx(RHO * A * L)
    assert np.all(ml > 0)


def _fitted_rate(mass, shear_area):
    L = 2.0
    exact = ss_timoshenko_frequency(L, shear_area=shear_area)
    hs, errs = [], []
    for n in (4, 8, 16, 32):
        K, M = assemble(n, L, shear_area=shear_area, mass=mass)
        keep = np.setdiff1d(np.arange(K.shape[0]), [0, 2 * n])
        w2 = sl.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)[0]
        hs.append(L / n)
        errs.append(abs(np.sqrt(w2) - exact) / exact)
    return np.polyfit(np.log(hs), np.log(errs), 1)[0], errs[-1]


def test_frequency_convergence_rates():
    """First frequency of a simply supported beam against Timoshenko's exact frequency
    equation, rates fitted with np.polyfit on log–log: consistent mass O(h²) with shear
    (the element's shear strain is constant per element), O(h⁴) in the Euler limit;
    lumped mass O(h²)."""
    rate, err = _fitted_rate("consistent", AS)
    assert 1.8 < rate < 2.5 and err < 1e-4
    rate, err = _fitted_rate("consistent", AS * 1e6)
    assert rate > 3.7 and err < 1e-6
    rate, err = _fitted_rate("lumped", AS)
    assert 1.8 < rate < 2.3 and err < 1e-3
