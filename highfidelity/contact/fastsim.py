"""Kalker's simplified theory of rolling contact (FASTSIM): the numba kernel the integrator calls
for every contact (:func:`fastsim`) and its validated Python twin (:func:`creep_forces`).

See :mod:`highfidelity.contact` for the frames, signs and references every law here uses.
May import: :mod:`.hertz`, :mod:`.kalker`, :mod:`highfidelity.params`, numpy, numba.
"""
from __future__ import annotations

from typing import NamedTuple

import math
from numba import njit

from highfidelity.params import ParameterError, check_number

from ..kernel_cache import guard
from .hertz import POISSON, YOUNG_MODULUS_PA
from .kalker import KalkerCoefficients, kalker_coefficients

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = ["fastsim", "CreepForces", "creep_forces", "FASTSIM_NX", "FASTSIM_NY"]

#: Default FASTSIM grid: cells per strip (x) and strips (y), from the measured
#: accuracy/cost trade-off (see :func:`fastsim`): |ΔF| ≤ 0.35 % of μN against the
#: converged simplified theory for pure creepage, ≤ 0.9 % with spin up to 2 /m
#: (flange-like contact angles), at about 1.2 µs per call on one core.
FASTSIM_NX = 12
FASTSIM_NY = 10


# =========================================================================================
# FASTSIM
# =========================================================================================
@njit(cache=True)
def fastsim(a, b, xi, eta, phi, mu_n, G, c11, c22, c23, n_x, n_y):
    # Long: a numba kernel, one pass over the grid: split, it would add calls in the integrator's hot path.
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
