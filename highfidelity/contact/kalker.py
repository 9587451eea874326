"""Kalker's creep coefficients of linear rolling-contact theory (Table E.3 of [K90], with its
asymptotes) and the linear theory's forces (:func:`kalker_linear`).

See :mod:`highfidelity.contact` for the frames, signs and references every law here uses.
May import: :mod:`.hertz` (the default Poisson ratio), :mod:`highfidelity.params`, numpy.
"""
from __future__ import annotations

import csv
import functools
from importlib import resources
from typing import NamedTuple

import numpy as np

from highfidelity.params import ParameterError, check_number

from .hertz import POISSON

__all__ = ["KalkerCoefficients", "kalker_coefficients", "kalker_linear"]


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
