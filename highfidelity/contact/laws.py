"""Wheel–rail contact mechanics: Hertz normal contact and Kalker's FASTSIM tangential contact.

Two layers (DESIGN §3.3):

* **Setup, in Python, vectorised** — :func:`hertz_constants` turns the principal radii of
  wheel and rail at a contact point into the load-independent Hertz constants (semi-axes
  per N^(1/3), the contact stiffness coefficient, the ellipse's aspect ratio), and
  :func:`kalker_coefficients` gives Kalker's creep coefficients for that aspect ratio.
  The solver tabulates both once per turnout along the frog (~1000 stations per rail).
* **Kernels, numba, scalar** — :func:`hertz_force`, :func:`hertz_stiffness`,
  :func:`hertz_semi_axes` and :func:`fastsim` are called inside the time loop for every
  wheel on every rail it touches (up to 16 contacts every 1e-5 s).  They carry no
  validation; a lost contact (δ ≤ 0, N ≤ 0, a or b ≤ 0) gives zero force.

Frames and signs (used by every function here)
----------------------------------------------
Contact frame: ``x`` longitudinal (rolling direction), ``y`` lateral, ``z`` the common
normal with ``z = x × y``.  ``a`` is the ellipse semi-axis along ``x``, ``b`` along ``y``.
Creepages are those of the **wheel relative to the rail**: the rigid slip velocity of the
wheel surface at the contact point divided by the rolling speed, ``ξ`` (longitudinal),
``η`` (lateral), and the spin ``φ`` (relative angular velocity about ``z`` over the
rolling speed, 1/m), so the rigid slip at ``(x, y)`` is ``(ξ − φ y, η + φ x)`` (Kalker
1990, §1.2).  Returned forces and moments are those **acting on the wheel**; they oppose
the creepage: ``Fx ≈ −G a b C11 ξ`` at small creepage.  The rail receives the opposite.

References
----------
.. [J85] K.L. Johnson, *Contact Mechanics*, Cambridge University Press, 1985, ch. 3–4
   (Boussinesq point load; Hertz theory of elliptical contact, eq. 4.39) and ch. 8.
.. [K67] J.J. Kalker, *On the rolling contact of two elastic bodies in the presence of
   dry friction*, PhD thesis, TH Delft, 1967.
.. [K82] J.J. Kalker, "A fast algorithm for the simplified theory of rolling contact",
   *Vehicle System Dynamics* 11 (1982) 1–13.
.. [K90] J.J. Kalker, *Three-dimensional elastic bodies in rolling contact*, Kluwer, 1990,
   Appendix E (Table E.3 of the creep coefficients and their asymptotes).
.. [CONTACT] E.A.H. Vollebregt, CONTACT, Vtech CMCC (Apache-2.0), ``src/m_hertz.f90``
   subroutines ``linrol`` (table lookup and interpolation) and ``simpflex`` (FASTSIM
   flexibilities), https://github.com/eve70a/CONTACT.
"""
from __future__ import annotations

import csv
import functools
import math
from dataclasses import dataclass
from importlib import resources
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy.special import elliprd, elliprf

from highfidelity.params import ParameterError, check_number

__all__ = [
    "HertzConstants",
    "hertz_constants",
    "hertz_force",
    "hertz_stiffness",
    "hertz_semi_axes",
    "KalkerCoefficients",
    "kalker_coefficients",
    "kalker_linear",
    "fastsim",
    "CreepForces",
    "creep_forces",
    "FASTSIM_NX",
    "FASTSIM_NY",
    "YOUNG_MODULUS_PA",
    "POISSON",
]

#: Default elastic constants of wheel and rail steel (both bodies the same material).
YOUNG_MODULUS_PA = 2.1e11
POISSON = 0.3

#: Default FASTSIM grid: cells per strip (x) and strips (y), from the measured
#: accuracy/cost trade-off (see :func:`fastsim`): |ΔF| ≤ 0.35 % of μN against the
#: converged simplified theory for pure creepage, ≤ 0.9 % with spin up to 2 /m
#: (flange-like contact angles), at about 1.2 µs per call on one core.
FASTSIM_NX = 12
FASTSIM_NY = 10

# Bisection in ln(b/a) for the Hertz eccentricity: 60 halvings of [ln 1e-9, 0] pin
# k = b/a to a relative 2e-17, i.e. to machine precision.
_LNK_MIN = math.log(1e-9)
_BISECTION_STEPS = 60
# Largest ratio of principal relative curvatures accepted (k ≈ 1e-6 there).
_MAX_CURVATURE_RATIO = 1e11


# =========================================================================================
# Hertz normal contact
# =========================================================================================
@dataclass(frozen=True)
class HertzConstants:
    """Load-independent Hertz constants of one (or an array of) contact point(s).

    For a normal force ``N`` (newton): longitudinal semi-axis ``a = a1·N^(1/3)``, lateral
    semi-axis ``b = b1·N^(1/3)``, maximum pressure ``p0 = p0_coef·N^(1/3)``, approach
    ``δ = (N / c_hertz)^(2/3)``.  Every attribute is a float for scalar input, else an
    array of the broadcast input shape.

    Attributes
    ----------
    a1 : semi-axis along the rolling direction x per N^(1/3) [m/N^(1/3)].
    b1 : semi-axis along the lateral direction y per N^(1/3) [m/N^(1/3)].
    c_hertz : contact stiffness coefficient, ``N = c_hertz·δ^(3/2)`` [N/m^(3/2)].
    longitudinal_major : True where the major axis of the ellipse is longitudinal
        (``a ≥ b``, i.e. the longitudinal relative curvature is the smaller one).
    a_over_b : aspect ratio a/b of the ellipse (what Kalker's coefficients depend on).
    p0_coef : maximum pressure per N^(1/3) [Pa/N^(1/3)].
    curvature_long_per_m, curvature_lat_per_m : relative curvatures A, B of the gap
        ``h = A x² + B y²`` [1/m].
    eccentricity2 : e² = 1 − (minor/major)², scipy's elliptic parameter m.
    e_star_pa : contact modulus E* with 1/E* = (1−ν₁²)/E₁ + (1−ν₂²)/E₂ [Pa].
    """

    a1: np.ndarray | float
    b1: np.ndarray | float
    c_hertz: np.ndarray | float
    longitudinal_major: np.ndarray | bool
    a_over_b: np.ndarray | float
    p0_coef: np.ndarray | float
    curvature_long_per_m: np.ndarray | float
    curvature_lat_per_m: np.ndarray | float
    eccentricity2: np.ndarray | float
    e_star_pa: float

    def semi_axes(self, normal_force_n):
        """(a, b) in metres for the normal force(s) ``normal_force_n`` (0 where N ≤ 0)."""
        n13 = np.cbrt(np.maximum(np.asarray(normal_force_n, dtype=float), 0.0))
        return self.a1 * n13, self.b1 * n13

    def max_pressure(self, normal_force_n):
        """Maximum contact pressure p0 = 3N/(2πab) [Pa]."""
        return self.p0_coef * np.cbrt(np.maximum(np.asarray(normal_force_n, dtype=float), 0.0))

    def approach(self, normal_force_n):
        """Approach δ = (N/c_hertz)^(2/3) [m] (mutual approach of distant points)."""
        n = np.maximum(np.asarray(normal_force_n, dtype=float), 0.0)
        return (n / self.c_hertz) ** (2.0 / 3.0)


def _radius_array(name: str, value, *, allow_negative: bool) -> np.ndarray:
    """Radii as a float array: positive (or +inf); negative allowed for concave profiles."""
    arr = np.asarray(value, dtype=float)
    bad = np.isnan(arr) | (arr == 0.0)
    if not allow_negative:
        bad |= arr < 0.0
    else:
        bad |= np.isneginf(arr)
    if np.any(bad):
        v = arr.flat[int(np.flatnonzero(bad.ravel())[0])]
        rule = "non-zero (negative = concave, inf = straight)" if allow_negative else "in (0, inf]"
        where = "" if arr.ndim == 0 else " (first bad entry)"
        raise ParameterError(f"{name}: radius must be {rule}, got {v!r}{where}")
    return arr


def _hertz_shape(ratio: np.ndarray):
    """Solve Hertz's eccentricity equation for k = minor/major semi-axis.

    Johnson (1985) eq. 4.39a,b give, for an ellipse with major axis along the direction of
    the smaller relative curvature ``C_min`` and eccentricity ``e² = 1 − k²``,

        C_max / C_min = [E(e)/k² − K(e)] / [K(e) − E(e)],

    a function falling monotonically from +inf (k → 0) to 1 (k = 1).  Evaluated with the
    Carlson forms K = R_F(0, k², 1) and K − E = (e²/3)·R_D(0, k², 1), which stay accurate
    as e → 0 (no cancellation in K − E) and as k → 0 (no loss in 1 − e²):

        C_max / C_min = (K − D) / (k² D),   D = (K − E)/e² = R_D(0, k², 1)/3.

    Vectorised bisection on ln k.  Returns (k, K, D).
    """
    lo = np.full(ratio.shape, _LNK_MIN)
    hi = np.zeros(ratio.shape)
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        k2 = np.exp(2.0 * mid)
        kk = elliprf(0.0, k2, 1.0)
        dd = elliprd(0.0, k2, 1.0) / 3.0
        f = (kk - dd) / (k2 * dd)
        # f decreases with k: too large a curvature ratio means k is still too small.
        too_small = f > ratio
        lo = np.where(too_small, mid, lo)
        hi = np.where(too_small, hi, mid)
    k = np.exp(0.5 * (lo + hi))
    k2 = k * k
    return k, elliprf(0.0, k2, 1.0), elliprd(0.0, k2, 1.0) / 3.0


def hertz_constants(
    wheel_rolling_radius_m,
    wheel_transverse_radius_m,
    rail_crown_radius_m,
    rail_longitudinal_radius_m=math.inf,
    *,
    young_modulus_pa: float = YOUNG_MODULUS_PA,
    poisson: float = POISSON,
) -> HertzConstants:
    """Hertz constants of wheel–rail contact points (exact elliptic-integral solution).

    The wheel and rail surfaces near the contact point are second-order surfaces with
    principal axes along x (rolling) and y (lateral) — the usual wheel–rail assumption, no
    relative rotation of principal planes.  The gap is ``h = A x² + B y²`` with

        A = ½ (1/R_wheel_rolling + 1/R_rail_longitudinal),
        B = ½ (1/R_wheel_transverse + 1/R_rail_crown),

    and Hertz theory (Johnson 1985, §4.2, eq. 4.39) gives an elliptic contact whose major
    axis lies along the smaller curvature, with eccentricity from the curvature ratio (see
    ``_hertz_shape``), semi-axes

        α³ = 3 N D / (2π E* C_min),  β = k α,  D = (K − E)/e²,

    maximum pressure ``p0 = 3N/(2π α β)`` and approach ``δ = p0 β K / E*``, i.e.
    ``N = c_hertz δ^(3/2)`` with ``c_hertz = (2π α₁ E*/(3K))^(3/2)``.  Both bodies are
    linear elastic half-spaces of the same steel, so E* = E / (2(1 − ν²)) and there is no
    coupling between normal and tangential problems (quasi-identical bodies, Kalker 1990).

    Parameters
    ----------
    wheel_rolling_radius_m : float or array
        Wheel rolling radius (> 0) [m].
    wheel_transverse_radius_m : float or array
        Radius of the wheel profile in the lateral plane [m]: ``inf`` for a conical tread,
        positive where the profile is convex, negative where it is concave (throat, hollow
        worn tread).  A concave wheel needs ``|R| > rail crown radius``.
    rail_crown_radius_m : float or array
        Radius of the rail head profile (crown) at the contact point (> 0, inf = flat) [m].
    rail_longitudinal_radius_m : float or array, default inf
        Radius of the rail in the rolling direction (inf = straight) [m].
    young_modulus_pa, poisson : float
        Elastic constants of wheel and rail steel.

    Returns
    -------
    HertzConstants
        Floats for scalar input, arrays of the broadcast shape otherwise.

    Raises
    ------
    ParameterError
        For a zero/NaN radius, a negative radius where none is allowed, or a geometry with
        a non-positive relative curvature (no point contact: the surfaces conform or touch
        along a line).

    Notes
    -----
    Wheel R = 0.43 m (conical tread) on a rail crown R = 0.30 m, straight rail, E = 210 GPa,
    ν = 0.3 (E* = 115.38 GPa): A = 1.1628 /m, B = 1.6667 /m, e² = 0.3810, a/b = 1.2711
    (major axis longitudinal), a1 = 1.4929e-4 m/N^(1/3), b1 = 1.1746e-4 m/N^(1/3),
    c_hertz = 9.2450e10 N/m^1.5.  At N = 100 kN: a = 6.930 mm, b = 5.452 mm,
    p0 = 1.264 GPa, δ = 105.4 µm, contact stiffness dN/dδ = 1.424 GN/m.  The test suite
    checks these against an independent Boussinesq superposition of the Hertz pressure.

    References
    ----------
    .. [1] K.L. Johnson, *Contact Mechanics*, CUP 1985, §4.2, eqs. (4.39)–(4.40).
    .. [2] B.C. Carlson, "Numerical computation of real or complex elliptic integrals",
       *Numerical Algorithms* 10 (1995) 13–26 (the R_F, R_D forms of K and E).
    """
    e_mod = check_number("young_modulus_pa", young_modulus_pa, 0.0, None, lo_open=True)
    nu = check_number("poisson", poisson, -1.0, 0.5, lo_open=True, hi_open=True)
    r_w = _radius_array("wheel_rolling_radius_m", wheel_rolling_radius_m, allow_negative=False)
    if np.any(np.isinf(r_w)):
        raise ParameterError("wheel_rolling_radius_m: radius must be finite, got inf")
    r_wt = _radius_array("wheel_transverse_radius_m", wheel_transverse_radius_m, allow_negative=True)
    r_rc = _radius_array("rail_crown_radius_m", rail_crown_radius_m, allow_negative=False)
    r_rl = _radius_array("rail_longitudinal_radius_m", rail_longitudinal_radius_m, allow_negative=False)
    try:
        r_w, r_wt, r_rc, r_rl = np.broadcast_arrays(r_w, r_wt, r_rc, r_rl)
    except ValueError:
        raise ParameterError("hertz_constants: radius arrays have incompatible shapes") from None
    scalar = r_w.ndim == 0

    curv_a = 0.5 * (1.0 / r_w + 1.0 / r_rl)
    curv_b = 0.5 * (1.0 / r_wt + 1.0 / r_rc)
    if np.any(curv_b <= 0.0):
        i = int(np.flatnonzero((curv_b <= 0.0).ravel())[0])
        raise ParameterError(
            "wheel_transverse_radius_m: lateral relative curvature 1/R_wheel + 1/R_rail = "
            f"{2.0 * curv_b.flat[i]:.6g} 1/m must be > 0 (concave wheel needs |R| > rail crown "
            "radius; no point contact otherwise)"
        )
    c_min = np.minimum(curv_a, curv_b)
    c_max = np.maximum(curv_a, curv_b)
    ratio = c_max / c_min
    if np.any(ratio > _MAX_CURVATURE_RATIO):
        raise ParameterError(
            f"hertz_constants: curvature ratio {ratio.max():.3g} exceeds "
            f"{_MAX_CURVATURE_RATIO:g} (contact is effectively a line, not an ellipse)"
        )

    e_star = e_mod / (2.0 * (1.0 - nu * nu))
    k, kk, dd = _hertz_shape(np.atleast_1d(ratio).astype(float))
    k = k.reshape(ratio.shape)
    kk = kk.reshape(ratio.shape)
    dd = dd.reshape(ratio.shape)
    major1 = np.cbrt(3.0 * dd / (2.0 * math.pi * e_star * c_min))
    minor1 = k * major1
    long_major = curv_a <= curv_b
    a1 = np.where(long_major, major1, minor1)
    b1 = np.where(long_major, minor1, major1)
    c_hertz = (2.0 * math.pi * major1 * e_star / (3.0 * kk)) ** 1.5
    p0_coef = 3.0 / (2.0 * math.pi * major1 * minor1)

    def out(x):
        return x.item() if scalar else x

    return HertzConstants(
        a1=out(a1),
        b1=out(b1),
        c_hertz=out(c_hertz),
        longitudinal_major=out(long_major),
        a_over_b=out(a1 / b1),
        p0_coef=out(p0_coef),
        curvature_long_per_m=out(curv_a),
        curvature_lat_per_m=out(curv_b),
        eccentricity2=out(1.0 - k * k),
        e_star_pa=e_star,
    )


@njit(cache=True)
def hertz_force(delta, c_hertz):
    """Hertz normal force N = c_hertz·δ^(3/2) [N]; 0 for δ ≤ 0 (contact lost).

    ``delta`` is the approach (interpenetration of the undeformed profiles) [m].
    """
    if delta <= 0.0:
        return 0.0
    return c_hertz * delta * math.sqrt(delta)


@njit(cache=True)
def hertz_stiffness(delta, c_hertz):
    """Tangent contact stiffness dN/dδ = 1.5·c_hertz·δ^(1/2) [N/m]; 0 for δ ≤ 0."""
    if delta <= 0.0:
        return 0.0
    return 1.5 * c_hertz * math.sqrt(delta)


@njit(cache=True)
def hertz_semi_axes(normal_force, a1, b1):
    """Semi-axes (a, b) = (a1, b1)·N^(1/3) [m]; (0, 0) for N ≤ 0."""
    if normal_force <= 0.0:
        return 0.0, 0.0
    n13 = normal_force ** (1.0 / 3.0)
    return a1 * n13, b1 * n13


# =========================================================================================
# Kalker's creep coefficients
# =========================================================================================
class KalkerCoefficients(NamedTuple):
    """Kalker's linear-theory coefficients (floats or arrays of the input shape)."""

    c11: np.ndarray | float
    c22: np.ndarray | float
    c23: np.ndarray | float


@functools.cache
def _kalker_table():
    """Table E.3 of Kalker (1990): g (10,) and coefficients (branch, coef, nu, g)."""
    path = resources.files("highfidelity.data").joinpath("kalker_coefficients.csv")
    with path.open("r", encoding="utf-8") as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    header, body = rows[0], rows[1:]
    g = {"a<b": [], "a>b": []}
    vals = {"a<b": [], "a>b": []}
    for r in body:
        g[r[0]].append(float(r[1]))
        vals[r[0]].append([float(v) for v in r[2:]])
    assert header[2:] == [f"c{c}_nu{n}" for c in ("11", "22", "23") for n in ("0", "025", "05")]
    gg = np.asarray(g["a<b"])
    table = np.empty((2, 3, 3, gg.size))
    for ib, br in enumerate(("a<b", "a>b")):
        assert np.array_equal(np.asarray(g[br]), gg)
        v = np.asarray(vals[br])  # (g, 9)
        table[ib] = v.T.reshape(3, 3, gg.size)
    table.setflags(write=False)
    gg.setflags(write=False)
    return gg, table


def _kalker_asymptotes(g, nu, long_major):
    """Kalker's asymptotes of C11, C22, C23 for g = min(a/b, b/a) → 0 ([K90] App. E).

    As transcribed in CONTACT's ``linrol``: for a ≪ b (strip-like contact across the
    track) the 2-D values C11 = π²/(4(1−ν)), C22 = π²/4; for a ≫ b the log forms.
    """
    g = np.asarray(g, dtype=float)
    c11_s = np.pi**2 / 4.0 / (1.0 - nu) + 0.0 * g
    c22_s = np.pi**2 / 4.0 + 0.0 * g
    c23_s = np.pi * np.sqrt(g) / 3.0 / (1.0 - nu) * (1.0 + nu * (np.log(16.0 / g) - 5.0))
    al = np.log(16.0 / g**2)
    c11_l = 2.0 * np.pi / (al - 2.0 * nu) / g * (1.0 + (3.0 - np.log(4.0)) / (al - 2.0 * nu))
    den = (1.0 - nu) * al + 2.0 * nu
    c22_l = 2.0 * np.pi / g * (1.0 + (1.0 - nu) * (3.0 - np.log(4.0)) / den) / den
    c23_l = 2.0 * np.pi / 3.0 / g**1.5 / ((1.0 - nu) * al - 2.0 + 4.0 * nu)
    return (
        np.where(long_major, c11_l, c11_s),
        np.where(long_major, c22_l, c22_s),
        np.where(long_major, c23_l, c23_s),
    )


def _interp_nu(c_nu, nu):
    """Quadratic interpolation in ν of 1/C through ν = 0, 1/4, 1/2 (as CONTACT's linrol)."""
    inv = (
        (nu - 0.25) * (nu - 0.5) * 8.0 / c_nu[0]
        - (nu - 0.5) * nu * 16.0 / c_nu[1]
        + nu * (nu - 0.25) * 8.0 / c_nu[2]
    )
    return 1.0 / inv


def kalker_coefficients(a_over_b, poisson: float = POISSON) -> KalkerCoefficients:
    """Kalker's creep coefficients C11, C22, C23 for an ellipse of aspect ratio a/b.

    ``a`` is the semi-axis in the rolling direction.  Kalker's Table E.3 ([K90]) is entered
    with g = a/b where a ≤ b and g = b/a where a > b (two branches that meet at the circle,
    g = 1), g = 0.1, 0.2 … 1.0, at ν = 0, 1/4, 1/2.  Interpolation: linear in g within the
    branch, then quadratic in ν through the three tabulated ν of 1/C — both as in the
    CONTACT program's ``linrol``.  Outside the table (g < 0.1, i.e. a/b < 0.1 or > 10)
    Kalker's asymptotic forms for g → 0 are used, scaled by the ratio table/asymptote at
    g = 0.1 so that the coefficients stay continuous (a modelling choice made here; the
    unscaled asymptotes differ from the table by 2–3 % at g = 0.1).

    Parameters
    ----------
    a_over_b : float or array
        Aspect ratio of the contact ellipse, longitudinal over lateral semi-axis (> 0).
    poisson : float
        Poisson's ratio ν in [0, 0.5] (the table's range).

    Returns
    -------
    KalkerCoefficients
        (c11, c22, c23): floats for scalar input, else arrays of the input shape.

    References
    ----------
    .. [1] J.J. Kalker, *Three-dimensional elastic bodies in rolling contact*, Kluwer 1990,
       Table E.3 and Appendix E; first published in Kalker's thesis (Delft 1967).
    .. [2] CONTACT, Vtech CMCC, ``src/m_hertz.f90`` subroutine ``linrol`` (Apache-2.0),
       https://github.com/eve70a/CONTACT.
    """
    nu = check_number("poisson", poisson, 0.0, 0.5)
    aob = np.asarray(a_over_b, dtype=float)
    if np.any(~np.isfinite(aob) | (aob <= 0.0)):
        v = aob.flat[int(np.flatnonzero((~np.isfinite(aob) | (aob <= 0.0)).ravel())[0])]
        raise ParameterError(f"a_over_b: expected a finite number in (0, inf), got {v!r}")
    g_tab, table = _kalker_table()
    long_major = aob > 1.0
    g = np.where(long_major, 1.0 / aob, aob)
    g_in = np.clip(g, g_tab[0], 1.0)
    out = []
    for ic in range(3):
        c_nu = np.stack([
            np.where(
                long_major,
                np.interp(g_in, g_tab, table[1, ic, inu]),
                np.interp(g_in, g_tab, table[0, ic, inu]),
            )
            for inu in range(3)
        ])
        out.append(_interp_nu(c_nu, nu))
    small = g < g_tab[0]
    if np.any(small):
        asym = _kalker_asymptotes(np.where(small, g, g_tab[0]), nu, long_major)
        asym_edge = _kalker_asymptotes(np.full(g.shape, g_tab[0]), nu, long_major)
        out = [np.where(small, c * s / e, c) for c, s, e in zip(out, asym, asym_edge)]
    if aob.ndim == 0:
        out = [float(c) for c in out]
    return KalkerCoefficients(*out)


def kalker_linear(a, b, xi, eta, phi, G, c11, c22, c23):
    """Kalker's linear theory of rolling contact (no slip): forces on the wheel [N].

        Fx = −G a b C11 ξ,    Fy = −G a b (C22 η + √(ab) C23 φ)

    Valid for vanishing creepage (the adhesion limit of every exact and simplified theory).
    Works on floats and numpy arrays.

    Parameters
    ----------
    a, b : semi-axes, longitudinal and lateral [m].
    xi, eta : longitudinal and lateral creepage [-].
    phi : spin creepage [1/m].
    G : shear modulus [Pa].
    c11, c22, c23 : Kalker's coefficients (:func:`kalker_coefficients`).

    Returns
    -------
    (Fx, Fy) : forces on the wheel [N].

    References
    ----------
    .. [1] J.J. Kalker, *Three-dimensional elastic bodies in rolling contact*, 1990, §1.4.
    """
    c2 = a * b
    return -G * c2 * c11 * xi, -G * c2 * (c22 * eta + np.sqrt(c2) * c23 * phi)


# =========================================================================================
# FASTSIM
# =========================================================================================
@njit(cache=True)
def fastsim(a, b, xi, eta, phi, mu_n, G, c11, c22, c23, n_x, n_y):
    """Kalker's simplified theory (FASTSIM): tangential forces and spin moment on the wheel.

    Simplified theory ([K82]): the surface displacement difference is ``u = L p`` with the
    three flexibilities of Kalker, chosen so that the theory reproduces the linear theory
    for vanishing creepage,

        L1 = 8a/(3 C11 G),  L2 = 8a/(3 C22 G),  L3 = π a √(a/b)/(4 C23 G),

    and the traction bound is the *parabolic* FASTSIM bound
    ``μ p_z = (2 μN/(π a b))(1 − x²/a² − y²/b²)`` (same total μN as the Hertz ellipsoid,
    [K82]).  Steady rolling: along each strip y = const from the leading edge x = a(y)
    (where p = 0) backwards, ``∂p/∂x = (ξ/L1 − φy/L3, η/L2 + φx/L3)`` in adhesion, and
    ``|p| ≤ μ p_z`` with the traction scaled back onto the bound where it would exceed it
    (slip).  Forces on the wheel oppose the creepage (module docstring).

    Discretisation (an economical variant of [K82] chosen here, each step exact where
    the solution is polynomial):

    * strips at the midpoints of a uniform grid in θ with y = b sin θ — a cosine spacing
      that packs strips towards the lateral edges and integrates the strip forces of full
      adhesion (∝ a(y)²) to O(n_y⁻⁴) and of full slip and spin (∝ a(y)³) exactly;
    * per strip n_x cells with edges x = a(y) cos(kπ/n_x), a cosine spacing that
      resolves the thin slip zone at the trailing edge at small creepage (3× smaller
      relative error there than equal cells at the same cost); the unknown is the
      cell-*average* traction.  The adhesion increments and the bound are the exact cell
      averages of the continuous ones, so full adhesion (the linear theory) and full
      slip (|F| = μN) are reproduced without x-discretisation error;
    * in slip, a trapezoidal step of the slip law instead of Kalker's radial projection
      (``_fastsim_cell``): the projection is first order in the cell size once spin turns
      the traction along the strip, the trapezoidal step second order (measured: the
      error for φ = 2 /m falls 4× per halving of the cell size, against 2× with the
      projection).  For unidirectional slip (no spin) both steps are identical.

    In full slip the traction is directed against (C11 ξ, C22 η), the FASTSIM slip
    direction, which differs by a few degrees from −(ξ, η) when C11 ≠ C22 (CONTACT blends
    towards one flexibility at large creepage for this reason; not done here).

    Strip pairs ±y are marched together (they share length, cells and bound), which
    gives the CPU two independent recurrences.  Cost: ≈ 1.2 µs per call at 12 × 10 cells
    (one core, numba 0.68).  Measured error at 12 × 10 against the converged theory:
    |ΔF| ≤ 0.35 % of μN (≤ 1.1 % of |F|) for pure creepage, ≤ 0.9 % of μN with spin up
    to 2 /m; it falls about as O(n⁻²) with refinement (``tests/highfidelity/test_contact.py``).

    Parameters
    ----------
    a, b : float
        Longitudinal and lateral semi-axes of the contact ellipse [m].
    xi, eta : float
        Longitudinal and lateral creepage of the wheel relative to the rail [-].
    phi : float
        Spin creepage [1/m].
    mu_n : float
        Friction bound μ·N [N].
    G : float
        Shear modulus [Pa].
    c11, c22, c23 : float
        Kalker's coefficients for a/b (:func:`kalker_coefficients`).
    n_x, n_y : int
        Cells per strip and number of strips (defaults :data:`FASTSIM_NX`,
        :data:`FASTSIM_NY` in :func:`creep_forces`); at least 1 and 3 are used.

    Returns
    -------
    (Fx, Fy, Mz) : float
        Tangential forces [N] and spin moment about the contact normal [N·m] acting on the
        wheel.  Zero when there is no contact (a, b or μN ≤ 0).

    References
    ----------
    .. [1] J.J. Kalker, "A fast algorithm for the simplified theory of rolling contact",
       *Vehicle System Dynamics* 11 (1982) 1–13.
    .. [2] J.J. Kalker, *Three-dimensional elastic bodies in rolling contact*, 1990, ch. 3.
    """
    if a <= 0.0 or b <= 0.0 or mu_n <= 0.0:
        return 0.0, 0.0, 0.0
    # the strip rule integrates the bound (∝ cos⁴θ) exactly only from 3 strips on, which
    # is what keeps |F| ≤ μN; smaller grids are raised to the minimum
    n_x = max(n_x, 1)
    n_y = max(n_y, 3)
    # flexibilities of the simplified theory, as creepage rates: kx = ξ/L1 etc. [Pa/m]
    kx = xi * 3.0 * c11 * G / (8.0 * a)
    ky = eta * 3.0 * c22 * G / (8.0 * a)
    ks = phi * 4.0 * c23 * G / (math.pi * a * math.sqrt(a / b))
    g0 = 2.0 * mu_n / (math.pi * a * b) / (a * a)  # bound = g0 (a_y² − x²)
    dth = math.pi / n_y
    cd = math.cos(dth)
    sd = math.sin(dth)
    dps = math.pi / n_x
    cpd = math.cos(dps)
    spd = math.sin(dps)
    # strip pairs ±y share length, cells and bound: two independent recurrences per loop.
    # θ_j = −π/2 + (j + ½) dθ (y < 0 side), advanced by rotation (no trig in the loop)
    ct = math.sin(0.5 * dth)
    st = -math.cos(0.5 * dth)
    fx = 0.0
    fy = 0.0
    mz = 0.0
    n_pairs = n_y // 2
    for j in range(n_pairs + (n_y - 2 * n_pairs)):
        if j == n_pairs:  # odd n_y: the centre strip y = 0, counted once
            ct = 1.0
            st = 0.0
        y = b * st
        ay = a * ct
        w = b * ct * dth  # strip width dy
        if j == n_pairs:
            w *= 0.5  # the pair update below adds the (identical) mirror strip as well
        vxm = -(kx - ks * y)  # adhesion slope of p_x on the strip at y (< 0) ...
        vxp = -(kx + ks * y)  # ... and on its mirror at −y; p_y is the same on both
        pxm = 0.0
        pym = 0.0
        pxp = 0.0
        pyp = 0.0
        sxm = 0.0
        sym = 0.0
        smm = 0.0
        sxp = 0.0
        syp = 0.0
        smp = 0.0
        axm_old = 0.0  # adhesion cell averages of the previous cell (0 at the leading edge)
        axp_old = 0.0
        ay_old = 0.0
        # cell edges x_k = a_y cos(kπ/n_x), k = 0 … n_x, from the leading edge backwards
        ck = 1.0
        sk = 0.0
        xl = ay
        for i in range(n_x):
            ck, sk = ck * cpd - sk * spd, sk * cpd + ck * spd
            xr = -ay if i == n_x - 1 else ay * ck
            h = xl - xr
            xc = 0.5 * (xl + xr)
            m2 = (xl * xl + xl * xr + xr * xr) / 3.0  # cell average of x²
            # exact cell averages of the adhesion traction and of the bound
            axm = vxm * (ay - xc)
            axp = vxp * (ay - xc)
            ayy = -ky * (ay - xc) - 0.5 * ks * (ay * ay - m2)
            bound = g0 * (ay * ay - m2)
            pxm, pym = _fastsim_cell(pxm, pym, axm - axm_old, ayy - ay_old, bound)
            pxp, pyp = _fastsim_cell(pxp, pyp, axp - axp_old, ayy - ay_old, bound)
            axm_old = axm
            axp_old = axp
            ay_old = ayy
            sxm += pxm * h
            sym += pym * h
            smm += xc * pym * h
            sxp += pxp * h
            syp += pyp * h
            smp += xc * pyp * h
            xl = xr
        fx += (sxm + sxp) * w
        fy += (sym + syp) * w
        mz += (smm + smp - y * (sxm - sxp)) * w
        ct, st = ct * cd - st * sd, st * cd + ct * sd
    return fx, fy, mz


@njit(cache=True, inline="always")
def _fastsim_cell(px, py, ux, uy, bound):
    """One FASTSIM cell: adhesion increment ``u`` on traction ``p``, then the bound.

    Adhesion where the trial traction p + u lies inside the bound.  Otherwise slip, with a
    trapezoidal (second-order) step of the slip law dp = u − λ p dt, |p_new| = bound:
    ``p_new = (p (1 − m) + u)/(1 + m)``, ``m = λ dt/2 ≥ 0`` the smallest root of
    ``|p (1 − m) + u|² = bound² (1 + m)²``.  Kalker's own step (radial projection of the
    trial traction, first order) is the fallback where no admissible root exists (the
    bound collapsing near the trailing edge).
    """
    tx = px + ux
    ty = py + uy
    t2 = tx * tx + ty * ty
    b2 = bound * bound
    if t2 <= b2:
        return tx, ty
    pp = px * px + py * py
    qa = pp - b2
    qb = -2.0 * (px * ux + py * uy + pp + b2)
    qc = t2 - b2
    disc = qb * qb - 4.0 * qa * qc
    if qb < 0.0 and disc >= 0.0:
        m = 2.0 * qc / (-qb + math.sqrt(disc))
        r = 1.0 / (1.0 + m)
        return (px * (1.0 - m) + ux) * r, (py * (1.0 - m) + uy) * r
    s = bound / math.sqrt(t2)
    return tx * s, ty * s


class CreepForces(NamedTuple):
    """Creep forces and spin moment on the wheel, in the contact frame."""

    fx_n: float
    fy_n: float
    mz_nm: float


def creep_forces(
    a_m: float,
    b_m: float,
    xi: float,
    eta: float,
    spin_per_m: float,
    mu_n_n: float,
    *,
    shear_modulus_pa: float | None = None,
    poisson: float = POISSON,
    coefficients: KalkerCoefficients | tuple[float, float, float] | None = None,
    n_x: int = FASTSIM_NX,
    n_y: int = FASTSIM_NY,
) -> CreepForces:
    """FASTSIM creep forces for one contact, with validated inputs (Python use).

    Parameters
    ----------
    a_m, b_m : float
        Longitudinal and lateral semi-axes of the contact ellipse (> 0) [m].
    xi, eta : float
        Longitudinal and lateral creepage [-] (wheel relative to rail).
    spin_per_m : float
        Spin creepage [1/m].
    mu_n_n : float
        Friction bound μ·N (≥ 0) [N].
    shear_modulus_pa : float, optional
        Default E/(2(1+ν)) with E = :data:`YOUNG_MODULUS_PA`.
    poisson : float
        Poisson's ratio (for the Kalker coefficients and the default G).
    coefficients : (c11, c22, c23), optional
        Kalker's coefficients; looked up from a/b and ν when not given.
    n_x, n_y : int
        FASTSIM grid (cells per strip 1…1000, strips 3…1000).

    Returns
    -------
    CreepForces
        ``(fx_n, fy_n, mz_nm)`` on the wheel; see :func:`fastsim`.
    """
    a = check_number("a_m", a_m, 0.0, None, lo_open=True)
    b = check_number("b_m", b_m, 0.0, None, lo_open=True)
    x = check_number("xi", xi)
    e = check_number("eta", eta)
    p = check_number("spin_per_m", spin_per_m)
    mn = check_number("mu_n_n", mu_n_n, 0.0, None)
    nu = check_number("poisson", poisson, 0.0, 0.5)
    if shear_modulus_pa is None:
        g_mod = YOUNG_MODULUS_PA / (2.0 * (1.0 + nu))
    else:
        g_mod = check_number("shear_modulus_pa", shear_modulus_pa, 0.0, None, lo_open=True)
    nx = check_number("n_x", n_x, 1, 1000, integer=True)
    ny = check_number("n_y", n_y, 3, 1000, integer=True)
    if coefficients is None:
        c11, c22, c23 = kalker_coefficients(a / b, nu)
    else:
        if len(coefficients) != 3:
            raise ParameterError(
                f"coefficients: expected (c11, c22, c23), got {len(coefficients)} values"
            )
        c11, c22, c23 = (
            check_number(f"coefficients.{n}", v, 0.0, None, lo_open=True)
            for n, v in zip(("c11", "c22", "c23"), coefficients)
        )
    fx, fy, mz = fastsim(a, b, x, e, p, mn, g_mod, c11, c22, c23, nx, ny)
    return CreepForces(fx, fy, mz)
