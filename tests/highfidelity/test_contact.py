"""Tests of highfidelity.contact.hertz, .kalker and .fastsim: Hertz normal contact, Kalker's coefficients, FASTSIM.

Every physics test names its independent reference in its docstring.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import brentq

from highfidelity.contact.fastsim import FASTSIM_NX, FASTSIM_NY, CreepForces, creep_forces, fastsim
from highfidelity.contact.hertz import hertz_constants, hertz_force, hertz_semi_axes, hertz_stiffness
from highfidelity.contact.kalker import kalker_coefficients, kalker_linear
from highfidelity.params import ParameterError

E = 2.1e11
NU = 0.3
E_STAR = E / (2.0 * (1.0 - NU**2))
G = E / (2.0 * (1.0 + NU))


# =========================================================================================
# Hertz
# =========================================================================================
def boussinesq_uz(a, b, p0, x0, y0, e_star, n_theta=2048):
    """Combined normal surface displacement at (x0, y0) under the Hertz pressure.

    Independent oracle: superposition of Boussinesq's point-load solution
    u_z = P / (π E* r) (Johnson 1985, eq. 3.22 for both bodies) over the elliptic
    pressure p0 √(1 − x²/a² − y²/b²), in polar coordinates about (x0, y0).  Along each ray
    the pressure is p0 √(c2 (ρ − ρ1)(ρ2 − ρ)), integrated in closed form; the θ integral
    (smooth and periodic) by the trapezoidal rule.
    """
    th = np.linspace(0.0, 2.0 * np.pi, n_theta, endpoint=False)
    c, s = np.cos(th), np.sin(th)
    c2 = c**2 / a**2 + s**2 / b**2
    c1 = -2.0 * (x0 * c / a**2 + y0 * s / b**2)
    c0 = 1.0 - x0**2 / a**2 - y0**2 / b**2
    disc = np.sqrt(c1**2 + 4.0 * c2 * c0)
    r1 = (c1 - disc) / (2.0 * c2)
    r2 = (c1 + disc) / (2.0 * c2)
    mid, half = 0.5 * (r1 + r2), 0.5 * (r2 - r1)
    phi0 = np.arcsin(-mid / half)
    ray = np.sqrt(c2) * half**2 * (np.pi / 4.0 - phi0 / 2.0 - np.sin(2.0 * phi0) / 4.0)
    return p0 / (np.pi * e_star) * ray.mean() * 2.0 * np.pi


def test_sphere_on_plane_closed_form():
    """Sphere R on a plane: a = (3NR/4E*)^(1/3), δ = a²/R, p0 = 3N/(2πa²) (Johnson 1985 §4.2)."""
    radius = 0.5
    hc = hertz_constants(radius, radius, math.inf)
    assert hc.a_over_b == pytest.approx(1.0, abs=1e-12)
    for n in (1e3, 1e4, 1e5):
        a_ref = (3.0 * n * radius / (4.0 * E_STAR)) ** (1.0 / 3.0)
        a, b = hc.semi_axes(n)
        assert a == pytest.approx(a_ref, rel=1e-12)
        assert b == pytest.approx(a_ref, rel=1e-12)
        assert hc.approach(n) == pytest.approx(a_ref**2 / radius, rel=1e-12)
        assert hc.max_pressure(n) == pytest.approx(3.0 * n / (2.0 * np.pi * a_ref**2), rel=1e-12)
        assert hertz_force(a_ref**2 / radius, hc.c_hertz) == pytest.approx(n, rel=1e-12)


def test_wheel_on_rail_docstring_numbers():
    """Wheel R 0.43 m on rail crown R 0.30 m at N = 100 kN: the numbers in the docstring."""
    hc = hertz_constants(0.43, math.inf, 0.30)
    n = 1e5
    a, b = hc.semi_axes(n)
    assert hc.longitudinal_major
    assert a == pytest.approx(6.930e-3, rel=1e-3)
    assert b == pytest.approx(5.452e-3, rel=1e-3)
    assert hc.max_pressure(n) == pytest.approx(1.264e9, rel=1e-3)
    assert hc.approach(n) == pytest.approx(105.4e-6, rel=1e-3)
    assert hc.c_hertz == pytest.approx(9.2450e10, rel=1e-4)


@pytest.mark.parametrize(
    "radii",
    [
        (0.43, math.inf, 0.30, math.inf),  # design case: major axis longitudinal
        (0.43, math.inf, 2.0, math.inf),  # flat rail: major axis lateral
        (0.42, -0.5, 0.30, math.inf),  # concave (worn) tread: major axis lateral
        (0.43, 0.02, 0.01, math.inf),  # flange root on a gauge corner: narrow, a ≫ b
    ],
)
def test_hertz_against_boussinesq(radii):
    """Hertz pressure reproduces the gap: δ − u_z(x, y) = A x² + B y² inside the ellipse.

    Independent reference: Boussinesq superposition (Johnson 1985 §3.4) of the computed
    pressure field, evaluated at interior points; also the load ∫p dA = (2/3)π a b p0 = N.
    """
    hc = hertz_constants(*radii[:3], radii[3])
    n = 8e4
    a, b = hc.semi_axes(n)
    p0 = hc.max_pressure(n)
    delta = hc.approach(n)
    assert 2.0 / 3.0 * np.pi * a * b * p0 == pytest.approx(n, rel=1e-12)
    assert hc.longitudinal_major == (a >= b)
    for fx, fy in [(0.0, 0.0), (0.5, 0.0), (0.0, 0.6), (0.4, -0.5), (-0.7, 0.3)]:
        x0, y0 = fx * a, fy * b
        uz = boussinesq_uz(a, b, p0, x0, y0, hc.e_star_pa)
        gap = hc.curvature_long_per_m * x0**2 + hc.curvature_lat_per_m * y0**2
        assert delta - uz == pytest.approx(gap, rel=1e-8, abs=1e-10 * delta)


def _naive_hertz(r_w, r_wt, r_rc):
    """Naive twin: elliptic integrals by quadrature of their definitions, e by brentq."""
    A = 0.5 / r_w
    B = 0.5 * (1.0 / r_wt + 1.0 / r_rc)
    cmin, cmax = min(A, B), max(A, B)

    def ke(e2):
        K = quad(lambda t: 1.0 / math.sqrt(1.0 - e2 * math.sin(t) ** 2), 0, math.pi / 2,
                 epsabs=0, epsrel=1e-12)[0]
        Ee = quad(lambda t: math.sqrt(1.0 - e2 * math.sin(t) ** 2), 0, math.pi / 2,
                  epsabs=0, epsrel=1e-12)[0]
        return K, Ee

    def f(e2):  # Johnson (4.39): B/A = [(a/b)² E − K] / (K − E)
        K, Ee = ke(e2)
        return (Ee / (1.0 - e2) - K) / (K - Ee) - cmax / cmin

    e2 = brentq(f, 1e-4, 0.999, xtol=1e-15, rtol=1e-13) if cmax > cmin * (1 + 1e-9) else 0.0
    K, Ee = ke(e2)
    n = 1.0
    # a³ = 3N (K − E) / (2π E* e² C_min)
    major = (3.0 * n * (K - Ee) / (2.0 * math.pi * E_STAR * e2 * cmin)) ** (1.0 / 3.0)
    minor = major * math.sqrt(1.0 - e2)
    delta = 3.0 * n / (2.0 * math.pi * major * minor) * minor * K / E_STAR
    return major, minor, n / delta**1.5


@pytest.mark.parametrize("r_rc", [0.30, 0.08, 0.9, 2.0])
def test_hertz_naive_twin(r_rc):
    """Carlson-form bisection equals quadrature of K(e), E(e) with a bracketing root finder."""
    hc = hertz_constants(0.43, math.inf, r_rc)
    major, minor, c = _naive_hertz(0.43, math.inf, r_rc)
    assert max(hc.a1, hc.b1) == pytest.approx(major, rel=1e-9)
    assert min(hc.a1, hc.b1) == pytest.approx(minor, rel=1e-9)
    assert hc.c_hertz == pytest.approx(c, rel=1e-9)


def test_hertz_vectorised():
    """1000 stations in one call match scalar calls (the call's time, budget 0.1 s, is
    measured by benchmarks/components.py)."""
    crown = np.linspace(0.01, 0.5, 1000)
    hc = hertz_constants(np.full(1000, 0.43), math.inf, crown)
    assert hc.a1.shape == (1000,)
    for i in (0, 417, 999):
        s = hertz_constants(0.43, math.inf, crown[i])
        np.testing.assert_allclose([hc.a1[i], hc.b1[i], hc.c_hertz[i]], [s.a1, s.b1, s.c_hertz],
                                   rtol=1e-13)



def test_hertz_repeated_geometries_equal_each_one_alone():
    """A 2-D array of geometries with many repeats (as a contact table has: the shape is
    solved once per distinct curvature ratio) gives, entry by entry, bit for bit what a
    scalar call for that entry alone gives (reference: the scalar calls)."""
    rng = np.random.default_rng(3)
    crown = rng.choice([0.08, 0.3, 0.5, 2.0], size=(7, 9))
    wheel = rng.choice([math.inf, 0.4, -3.0], size=(7, 9))
    hc = hertz_constants(np.full((7, 9), 0.43), wheel, crown)
    assert hc.a1.shape == (7, 9)
    for i, j in np.ndindex(7, 9):
        s = hertz_constants(0.43, wheel[i, j], crown[i, j])
        assert (hc.a1[i, j], hc.b1[i, j], hc.c_hertz[i, j]) == (s.a1, s.b1, s.c_hertz)

def test_hertz_kernels():
    """Kernels: zero force when contact is lost; stiffness is dN/dδ (central difference)."""
    c = 9.2e10
    assert hertz_force(0.0, c) == 0.0
    assert hertz_force(-1e-5, c) == 0.0
    assert hertz_stiffness(-1e-5, c) == 0.0
    d, h = 1e-4, 1e-9
    fd = (hertz_force(d + h, c) - hertz_force(d - h, c)) / (2 * h)
    assert hertz_stiffness(d, c) == pytest.approx(fd, rel=1e-7)
    assert hertz_semi_axes(0.0, 1e-4, 2e-4) == (0.0, 0.0)
    a, b = hertz_semi_axes(8.0, 1e-4, 2e-4)
    assert (a, b) == (pytest.approx(2e-4), pytest.approx(4e-4))


@pytest.mark.parametrize(
    "args, match",
    [
        ((0.0, math.inf, 0.3), "wheel_rolling_radius_m"),
        ((math.inf, math.inf, 0.3), "wheel_rolling_radius_m"),
        ((0.43, math.nan, 0.3), "wheel_transverse_radius_m"),
        ((0.43, math.inf, -0.3), "rail_crown_radius_m"),
        ((0.43, -0.2, 0.3), "wheel_transverse_radius_m"),  # concave tighter than the crown
        ((0.43, math.inf, math.inf), "wheel_transverse_radius_m"),  # line contact
    ],
)
def test_hertz_rejects_bad_geometry(args, match):
    with pytest.raises(ParameterError, match=match):
        hertz_constants(*args)
    with pytest.raises(ParameterError, match="poisson"):
        hertz_constants(0.43, math.inf, 0.3, poisson=0.5)


# =========================================================================================
# Kalker's coefficients
# =========================================================================================
@pytest.mark.parametrize(
    "nu, ref",
    [(0.0, (3.40, 3.40, 1.33)), (0.25, (4.12, 3.67, 1.47)), (0.5, (5.20, 3.98, 1.63))],
)
def test_kalker_circle_published(nu, ref):
    """a/b = 1: Kalker (1990) Table E.3 values (C11, C22, C23) at ν = 0, 1/4, 1/2."""
    c = kalker_coefficients(1.0, nu)
    assert (c.c11, c.c22, c.c23) == pytest.approx(ref, rel=1e-12)


def test_kalker_circle_nu_03():
    """a/b = 1, ν = 0.3: quadratic interpolation of 1/C in ν through Table E.3 (CONTACT linrol).

    Reference value by hand: Lagrange weights at ν = 0.3 are (−0.08, 0.96, 0.12), giving
    C11 = 1/(−0.08/3.40 + 0.96/4.12 + 0.12/5.20) = 4.3000, C22 = 3.7285, C23 = 1.5003;
    bracketed by the ν = 0.25 and 0.5 values.
    """
    c = kalker_coefficients(1.0, 0.3)
    assert c.c11 == pytest.approx(4.3000, abs=1e-4)
    assert c.c22 == pytest.approx(3.7285, abs=1e-4)
    assert c.c23 == pytest.approx(1.5003, abs=1e-4)
    lo, hi = kalker_coefficients(1.0, 0.25), kalker_coefficients(1.0, 0.5)
    for v, l, h in zip(c, lo, hi):
        assert l < v < h


def test_kalker_branch_convention():
    """g = a/b for a < b, g = b/a for a > b (a longitudinal), Table E.3 rows at g = 0.5."""
    wide = kalker_coefficients(0.5, 0.25)  # a < b: contact wide across the track
    long = kalker_coefficients(2.0, 0.25)  # a > b: long in the rolling direction
    assert (wide.c11, wide.c22, wide.c23) == pytest.approx((3.62, 3.01, 0.929))
    assert (long.c11, long.c22, long.c23) == pytest.approx((5.10, 4.90, 2.62))
    # linear interpolation inside a branch
    mid = kalker_coefficients(1.0 / 0.55, 0.0)
    assert mid.c11 == pytest.approx(0.5 * (4.37 + 4.06))


def test_kalker_nu0_longitudinal_equals_lateral():
    """Theory: at ν = 0 the tangential half-space response is isotropic, so C11 = C22."""
    aob = np.geomspace(0.05, 20.0, 41)
    c = kalker_coefficients(aob, 0.0)
    np.testing.assert_allclose(c.c11, c.c22, rtol=1e-12)


@pytest.mark.parametrize("aob", [0.1, 10.0])
@pytest.mark.parametrize("nu", [0.0, 0.25, 0.5])
def test_kalker_table_edge_vs_asymptotes(aob, nu):
    """Table E.3 at g = 0.1 within 5 % of Kalker's independent g → 0 asymptotic formulas.

    a ≪ b: C11 = π²/(4(1−ν)), C22 = π²/4 (2-D rolling, Kalker 1990 App. E); a ≫ b: the
    log forms with Λ = ln(16/g²).  Outside the table the code continues the asymptotes
    continuously.
    """
    g = 0.1
    if aob < 1:
        ref11 = np.pi**2 / 4 / (1 - nu)
        ref22 = np.pi**2 / 4
    else:
        al = math.log(16 / g**2)
        ref11 = 2 * np.pi / (al - 2 * nu) / g * (1 + (3 - math.log(4)) / (al - 2 * nu))
        den = (1 - nu) * al + 2 * nu
        ref22 = 2 * np.pi / g * (1 + (1 - nu) * (3 - math.log(4)) / den) / den
    c = kalker_coefficients(aob, nu)
    assert c.c11 == pytest.approx(ref11, rel=0.05)
    assert c.c22 == pytest.approx(ref22, rel=0.05)
    # continuity across the table edge
    for eps in (1e-9,):
        inner = kalker_coefficients(aob * (1 + eps) if aob > 1 else aob / (1 + eps), nu)
        outer = kalker_coefficients(aob / (1 + eps) if aob > 1 else aob * (1 + eps), nu)
        np.testing.assert_allclose(inner, outer, rtol=1e-6)
    # far outside the table: finite and monotone
    far = kalker_coefficients(aob * 0.1 if aob < 1 else aob * 10, nu)
    assert all(np.isfinite(far)) and all(v > 0 for v in far)


def test_kalker_vectorised_and_validated():
    c = kalker_coefficients(np.array([[0.5, 1.0], [2.0, 15.0]]), 0.3)
    assert c.c11.shape == (2, 2)
    assert c.c11[0, 1] == kalker_coefficients(1.0, 0.3).c11
    with pytest.raises(ParameterError, match="a_over_b"):
        kalker_coefficients(0.0)
    with pytest.raises(ParameterError, match="poisson"):
        kalker_coefficients(1.0, 0.6)


# =========================================================================================
# FASTSIM
# =========================================================================================
A_M, B_M = 6.93e-3, 5.45e-3  # the design wheel/rail ellipse at 100 kN
MU_N = 0.3 * 1e5
C_K = tuple(kalker_coefficients(A_M / B_M, NU))


def _fs(xi, eta, phi, nx=FASTSIM_NX, ny=FASTSIM_NY, a=A_M, b=B_M, mu_n=MU_N):
    return np.array(fastsim(a, b, xi, eta, phi, mu_n, G, *C_K, nx, ny))


def _naive_fastsim(a, b, xi, eta, phi, mu_n, g_mod, c11, c22, c23, nx, ny):
    """Naive numpy twin of the kernel: strips vectorised, cells looped, slow and plain."""
    kx = xi / (8 * a / (3 * c11 * g_mod))
    ky = eta / (8 * a / (3 * c22 * g_mod))
    ks = phi / (np.pi * a * np.sqrt(a / b) / (4 * c23 * g_mod))
    theta = -np.pi / 2 + (np.arange(ny) + 0.5) * np.pi / ny
    y = b * np.sin(theta)
    ay = a * np.cos(theta)
    dy = b * np.cos(theta) * np.pi / ny
    edges = ay[:, None] * np.cos(np.arange(nx + 1) * np.pi / nx)[None, :]
    p = np.zeros((ny, 2))
    avg_old = np.zeros((ny, 2))
    f = np.zeros(3)
    for i in range(nx):
        xl, xr = edges[:, i], edges[:, i + 1]
        xc = 0.5 * (xl + xr)
        m2 = (xl**2 + xl * xr + xr**2) / 3
        avg = np.stack([-(kx - ks * y) * (ay - xc), -ky * (ay - xc) - 0.5 * ks * (ay**2 - m2)], 1)
        u = avg - avg_old
        avg_old = avg
        bound = 2 * mu_n / (np.pi * a * b) * (1 - y**2 / b**2 - m2 / a**2)
        trial = p + u
        for j in range(ny):
            if trial[j] @ trial[j] <= bound[j] ** 2:
                p[j] = trial[j]
                continue
            # smallest m >= 0 with |p (1 - m) + u| = bound (1 + m): scan-free quadratic
            qa = p[j] @ p[j] - bound[j] ** 2
            qb = -2 * (p[j] @ u[j] + p[j] @ p[j] + bound[j] ** 2)
            qc = trial[j] @ trial[j] - bound[j] ** 2
            roots = np.roots([qa, qb, qc]) if abs(qa) > 0 else np.array([-qc / qb])
            roots = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and r.real >= 0]
            if qb < 0 and roots:
                m = min(roots)
                p[j] = (p[j] * (1 - m) + u[j]) / (1 + m)
            else:
                p[j] = trial[j] * bound[j] / np.sqrt(trial[j] @ trial[j])
        h = xl - xr
        f[0] += np.sum(p[:, 0] * h * dy)
        f[1] += np.sum(p[:, 1] * h * dy)
        f[2] += np.sum((xc * p[:, 1] - y * p[:, 0]) * h * dy)
    return f


@pytest.mark.parametrize(
    "xi, eta, phi, nx, ny",
    [
        (1e-4, 0.0, 0.0, 12, 10),
        (1e-3, -4e-4, 0.3, 12, 10),
        (-2e-3, 1e-3, -1.5, 9, 7),  # odd strip count: the centre strip
        (5e-5, 2e-4, 2.0, 5, 4),
        (0.0, 0.0, 0.0, 3, 3),
        (3e-3, 0.0, 0.5, 1, 3),
    ],
)
def test_fastsim_naive_twin(xi, eta, phi, nx, ny):
    """The kernel equals a plain numpy transcription of the same scheme to round-off."""
    ref = _naive_fastsim(A_M, B_M, xi, eta, phi, MU_N, G, *C_K, nx, ny)
    got = _fs(xi, eta, phi, nx, ny)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * MU_N * A_M)


def test_fastsim_linear_limit_rate():
    """Vanishing creepage → Kalker's linear theory (Kalker 1990 §1.4).

    In full adhesion the cell averages are exact, so only the strip quadrature errs: the
    spin force ∝ ∫a(y)³dy is integrated exactly, the creepage forces ∝ ∫a(y)²dy with an
    error whose fitted rate is O(n_y⁻⁴).
    """
    xi = eta = 1e-8
    phi = 1e-6
    lin_x, _ = kalker_linear(A_M, B_M, xi, 0, 0, G, *C_K)
    _, lin_y = kalker_linear(A_M, B_M, 0, eta, 0, G, *C_K)
    _, lin_s = kalker_linear(A_M, B_M, 0, 0, phi, G, *C_K)
    ns = np.array([4, 8, 16, 32])
    err_x = np.array([abs(_fs(xi, 0, 0, 12, n)[0] / lin_x - 1) for n in ns])
    err_y = np.array([abs(_fs(0, eta, 0, 12, n)[1] / lin_y - 1) for n in ns])
    slope = np.polyfit(np.log(ns), np.log(err_x), 1)[0]
    assert slope < -3.5
    np.testing.assert_allclose(err_x, err_y, rtol=1e-6)  # same quadrature, same error
    assert err_x[-1] < 2e-6
    assert abs(_fs(xi, 0, 0)[0] / lin_x - 1) < 2e-4  # default grid
    for n in (3, 8, 16):
        assert _fs(0, 0, phi, 12, n)[1] == pytest.approx(lin_s, rel=1e-10)


def _exact_pure_creepage(xi, a=A_M, b=B_M, mu_n=MU_N):
    """Continuous simplified theory for pure longitudinal creepage, strip by strip exactly.

    On a strip of half-length a_y the adhesion traction (ξ/L1)(a_y − x) meets the
    parabolic bound at a slip length u = ξ a² /(L1 g0) from the trailing edge, giving the
    strip force (g0/a²)(2 a_y² u − a_y u² + u³/6) (u < 2a_y) or (4/3)(g0/a²) a_y³; the
    strips are integrated across y by adaptive quadrature.  Derived here from Kalker's
    (1982) strip equations; independent of the kernel's discretisation.
    """
    l1 = 8 * a / (3 * C_K[0] * G)
    g0 = 2 * mu_n / (np.pi * a * b)
    u = xi * a * a / (l1 * g0)

    def strip(y):
        ay = a * math.sqrt(max(0.0, 1 - y * y / b / b))
        if u >= 2 * ay:
            return g0 / a**2 * 4 / 3 * ay**3
        return g0 / a**2 * (2 * ay * ay * u - ay * u * u + u**3 / 6)

    pts = None
    if u < 2 * a:
        yk = b * math.sqrt(1 - (u / 2 / a) ** 2)
        pts = [-yk, yk]
    return -quad(strip, -b, b, points=pts, limit=200, epsabs=0, epsrel=1e-12)[0]


def test_fastsim_converges_to_exact_pure_creepage():
    """Grid refinement converges to the exact continuous solution; fitted rate ≥ 1.5.

    Reference: :func:`_exact_pure_creepage`.  Error measured as the maximum over the creep
    curve (ξ from 1e-5 to 1e-2), relative to μN.  Also pins the default grid's accuracy.
    """
    xis = np.geomspace(1e-5, 1e-2, 12)
    exact = np.array([_exact_pure_creepage(x) for x in xis])
    ns = np.array([8, 16, 32, 64])
    errs = np.array([max(abs(_fs(x, 0, 0, n, n)[0] - r) for x, r in zip(xis, exact)) / MU_N
                     for n in ns])
    rate = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert rate > 1.5
    assert errs[-1] < 2e-4
    default = max(abs(_fs(x, 0, 0)[0] - r) for x, r in zip(xis, exact)) / MU_N
    assert default < 4e-3


def test_fastsim_spin_self_convergence():
    """With spin (turning traction) the error against a 400×200 solution falls ≥ 1.5 per doubling.

    Reference: Richardson-style self-convergence; the measured order documents the
    second-order slip step (Kalker's projection gives order 1 here).
    """
    cases = [(0.0, 0.0, 2.0), (3e-4, 1e-3, 1.0), (1e-3, 3e-3, 0.5)]
    refs = [_fs(*c, 400, 200) for c in cases]
    ns = np.array([10, 20, 40, 80])
    errs = np.array([
        max(np.hypot(*(_fs(*c, n, n) - r)[:2]) for c, r in zip(cases, refs)) / MU_N for n in ns
    ])
    rate = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert rate > 1.5
    assert errs[0] < 3e-2
    default = max(np.hypot(*(_fs(*c) - r)[:2]) for c, r in zip(cases, refs)) / MU_N
    assert default < 1.2e-2


def test_fastsim_saturation():
    """Large creepage: |F| = μN (full slip, Kalker 1982), directed against the creepage.

    In FASTSIM the slip direction is that of the adhesion increment (ξ/L1, η/L2), so in
    full slip F ∥ −(C11 ξ, C22 η): exactly opposite the creepage for pure ξ or η, a few
    degrees off it for combined creepage with C11 ≠ C22 (a property of the simplified
    theory with three flexibilities, not of the discretisation).
    """
    for xi, eta in [(0.2, 0.0), (0.0, -0.2), (0.15, 0.1)]:
        f = _fs(xi, eta, 0.0)
        assert np.hypot(f[0], f[1]) == pytest.approx(MU_N, rel=1e-3)
        d = np.array([C_K[0] * xi, C_K[1] * eta])
        cosang = -(f[:2] @ d) / (np.hypot(f[0], f[1]) * np.hypot(*d))
        assert cosang == pytest.approx(1.0, abs=1e-9)
    f = _fs(10.0, 0.0, 0.0)
    assert -f[0] == pytest.approx(MU_N, rel=1e-10)  # bound integrated exactly
    # creep curve is monotone and below μN
    fx = np.array([-_fs(x, 0, 0)[0] for x in np.geomspace(1e-6, 1, 40)])
    assert np.all(np.diff(fx) > -1e-12 * MU_N) and np.all(fx <= MU_N * (1 + 1e-12))


def test_fastsim_symmetries():
    """Fx odd in ξ; Fy odd in η at φ = 0; (ξ,η,φ) → −(ξ,η,φ) flips all; mirror y → −y."""
    for xi in (1e-4, 2e-3):
        f, g = _fs(xi, 0, 0), _fs(-xi, 0, 0)
        assert g[0] == pytest.approx(-f[0], rel=1e-13)
        assert f[1] == 0.0 and f[2] == pytest.approx(0.0, abs=1e-12 * MU_N * A_M)
    for eta in (1e-4, 2e-3):
        f, g = _fs(0, eta, 0), _fs(0, -eta, 0)
        assert g[1] == pytest.approx(-f[1], rel=1e-13)
        assert abs(f[0]) < 1e-12 * MU_N
    c = (7e-4, -3e-4, 0.8)
    f, g = _fs(*c), _fs(*(-v for v in c))
    np.testing.assert_allclose(g, -f, rtol=1e-12, atol=1e-9)
    # mirror about the x axis: η → −η, φ → −φ keeps Fx, flips Fy and Mz
    m = _fs(c[0], -c[1], -c[2])
    np.testing.assert_allclose(m, [f[0], -f[1], -f[2]], rtol=1e-12, atol=1e-9)


def test_fastsim_contact_lost_and_grid_guard():
    assert tuple(fastsim(0.0, B_M, 1e-3, 0, 0, MU_N, G, *C_K, 12, 10)) == (0.0, 0.0, 0.0)
    assert tuple(fastsim(A_M, B_M, 1e-3, 0, 0, 0.0, G, *C_K, 12, 10)) == (0.0, 0.0, 0.0)
    # grids below the minimum (1 cell, 3 strips) are raised to it
    np.testing.assert_array_equal(_fs(1e-3, 2e-4, 0.1, 0, 1), _fs(1e-3, 2e-4, 0.1, 1, 3))


@settings(max_examples=200, deadline=None)
@given(
    a=st.floats(1e-4, 2e-2),
    aob=st.floats(0.08, 12.0),
    xi=st.floats(-0.05, 0.05),
    eta=st.floats(-0.05, 0.05),
    phi=st.floats(-20.0, 20.0),
    mu_n=st.floats(1.0, 1e5),
    nx=st.integers(1, 30),
    ny=st.integers(1, 30),
)
def test_fastsim_bounded_by_friction(a, aob, xi, eta, phi, mu_n, nx, ny):
    """Property: |F| ≤ μN for any input and grid (Coulomb bound, integrated exactly)."""
    b = a / aob
    c = kalker_coefficients(aob, NU)
    f = np.array(fastsim(a, b, xi, eta, phi, mu_n, G, *c, nx, ny))
    assert np.all(np.isfinite(f))
    assert np.hypot(f[0], f[1]) <= mu_n * (1 + 1e-9)
    assert abs(f[2]) <= mu_n * max(a, b) * (1 + 1e-9)


def test_creep_forces_wrapper():
    """Wrapper: looks up Kalker's coefficients, defaults G = E/(2(1+ν)), validates inputs."""
    r = creep_forces(A_M, B_M, 1e-3, 2e-4, 0.2, MU_N)
    assert isinstance(r, CreepForces)
    np.testing.assert_allclose(r, _fs(1e-3, 2e-4, 0.2), rtol=1e-13)
    r2 = creep_forces(A_M, B_M, 1e-3, 2e-4, 0.2, MU_N, coefficients=C_K, shear_modulus_pa=G,
                      n_x=12, n_y=10)
    np.testing.assert_allclose(r2, r, rtol=1e-13)
    with pytest.raises(ParameterError, match="a_m"):
        creep_forces(-1e-3, B_M, 0, 0, 0, MU_N)
    with pytest.raises(ParameterError, match="xi"):
        creep_forces(A_M, B_M, math.nan, 0, 0, MU_N)
    with pytest.raises(ParameterError, match="n_x"):
        creep_forces(A_M, B_M, 0, 0, 0, MU_N, n_x=2.5)
    with pytest.raises(ParameterError, match="n_y"):
        creep_forces(A_M, B_M, 0, 0, 0, MU_N, n_y=2)
    with pytest.raises(ParameterError, match="coefficients"):
        creep_forces(A_M, B_M, 0, 0, 0, MU_N, coefficients=(1.0, 2.0))


def test_kalker_linear_arrays():
    """Linear theory on arrays; signs oppose the creepage (forces on the wheel)."""
    fx, fy = kalker_linear(A_M, B_M, np.array([1e-4, -1e-4]), np.array([1e-4, 0.0]), 0.0, G, *C_K)
    assert fx[0] < 0 < fx[1] and fy[0] < 0 and fy[1] == 0
    assert fx[0] == pytest.approx(-G * A_M * B_M * C_K[0] * 1e-4)
