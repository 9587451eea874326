"""Hertz normal contact: the load-independent constants of a contact point (vectorised set-up,
:func:`hertz_constants`) and the scalar numba kernels the integrator calls every step
(:func:`hertz_force`, :func:`hertz_stiffness`, :func:`hertz_semi_axes`).

See :mod:`highfidelity.contact` for the frames, signs and references every law here uses.
May import: :mod:`highfidelity.params`, numpy, numba, scipy.special.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from ..kernel_cache import guard
from scipy.special import elliprd, elliprf

from highfidelity.params import ParameterError, check_number

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = ["HertzConstants", "hertz_constants", "hertz_force", "hertz_stiffness",
           "hertz_semi_axes", "YOUNG_MODULUS_PA", "POISSON"]

#: Default elastic constants of wheel and rail steel (both bodies the same material).
YOUNG_MODULUS_PA = 2.1e11
POISSON = 0.3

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

    Vectorised bisection on ln k, once per distinct ratio (a contact table repeats many:
    the same head shape and wheel curvature at many x; every operation is elementwise, so
    an entry's value does not depend on the others).  Returns (k, K, D).
    """
    distinct, back = np.unique(ratio.ravel(), return_inverse=True)
    back = back.ravel()
    return tuple(a[back].reshape(ratio.shape) for a in _hertz_shape_distinct(distinct))


def _hertz_shape_distinct(ratio: np.ndarray):
    """:func:`_hertz_shape` for a 1-D array (of distinct ratios)."""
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
    # Long: half of it is the numpydoc docstring; the body is one vectorised computation.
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
