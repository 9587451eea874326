"""Two-node Timoshenko beam element in one bending plane (DESIGN §3.2).

Conventions (used by every rail and baseplate of the track model)
-----------------------------------------------------------------
* ``x`` along the beam; the deflection ``w`` is positive **downward** for vertical
  bending (Zhai's convention, the same as the vehicle's z-down frame) and positive to
  the right (+y) for lateral bending.
* Each node carries ``(w, θ)`` where θ is the rotation of the cross-section, signed so
  that ``θ ≈ dw/dx`` in the slender (Euler–Bernoulli) limit.  For vertical bending this
  is minus the right-handed rotation about +y of the x-forward/y-right/z-down frame; for
  lateral bending it equals the right-handed rotation about +z (yaw).
* Element DOF order is ``[w_1, θ_1, w_2, θ_2]``.

Stiffness uses Przemieniecki's shear parameter ``Φ = 12 E I / (κ G A L²)`` with the
shear area ``κA``; the matrix is exact for a prismatic Timoshenko beam loaded at its
ends (the interdependent-interpolation element), so nodal displacements of statically
determinate beams under nodal loads are exact for any mesh.  The consistent mass adds
rotary inertia ``ρ I`` (Przemieniecki 1968, §11.3; Friedman & Kosmatka 1993).

References
----------
.. [1] J. S. Przemieniecki, *Theory of Matrix Structural Analysis*, McGraw-Hill, 1968,
   §5.4 (stiffness with shear deformation) and §11.3 (mass with shear and rotary inertia).
.. [2] Z. Friedman, J. B. Kosmatka, "An improved two-node Timoshenko beam finite element",
   *Computers & Structures* 47 (1993) 473–481.
.. [3] E. Hinton, T. Rock, O. C. Zienkiewicz, "A note on mass lumping and related
   processes in the finite element method", *Earthquake Eng. Struct. Dyn.* 4 (1976)
   245–249 (the HRZ diagonal lumping used for :func:`lumped_mass`).
"""
from __future__ import annotations

import numpy as np
from numba import njit
from ..kernel_cache import guard

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = [
    "shear_parameter",
    "stiffness_matrix",
    "consistent_mass_matrix",
    "lumped_mass",
    "hermite_shape",
    "hermite_shape_values",
    "hermite_shape_dx",
]


def shear_parameter(e_pa, i_m4, g_pa, shear_area_m2, length_m):
    """Przemieniecki's shear parameter ``Φ = 12 E I / (G A_s L²)`` (array-friendly).

    ``A_s = κ A`` is the shear area.  Φ → 0 is the Euler–Bernoulli limit.
    """
    return 12.0 * np.asarray(e_pa) * np.asarray(i_m4) / (
        np.asarray(g_pa) * np.asarray(shear_area_m2) * np.asarray(length_m) ** 2
    )


def stiffness_matrix(e_pa, i_m4, phi, length_m) -> np.ndarray:
    """Element stiffness ``K`` (…, 4, 4) for DOFs ``[w1, θ1, w2, θ2]``.

    Parameters
    ----------
    e_pa, i_m4 : float or ndarray
        Young's modulus and second moment of area about the bending axis.
    phi : float or ndarray
        Shear parameter from :func:`shear_parameter`.
    length_m : float or ndarray
        Element length.  Arguments broadcast; the result has shape ``(*broadcast, 4, 4)``.

    References
    ----------
    Przemieniecki (1968), eq. (5.115).
    """
    e, i, p, L = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (e_pa, i_m4, phi, length_m)))
    c = e * i / ((1.0 + p) * L**3)
    k = np.empty(e.shape + (4, 4))
    L2 = L * L
    k[..., 0, 0] = 12.0
    k[..., 0, 1] = 6.0 * L
    k[..., 0, 2] = -12.0
    k[..., 0, 3] = 6.0 * L
    k[..., 1, 1] = (4.0 + p) * L2
    k[..., 1, 2] = -6.0 * L
    k[..., 1, 3] = (2.0 - p) * L2
    k[..., 2, 2] = 12.0
    k[..., 2, 3] = -6.0 * L
    k[..., 3, 3] = (4.0 + p) * L2
    for a in range(4):
        for b in range(a):
            k[..., a, b] = k[..., b, a]
    return k * c[..., None, None]


def consistent_mass_matrix(rho_kg_m3, area_m2, i_m4, phi, length_m) -> np.ndarray:
    """Consistent element mass (…, 4, 4): translational plus rotary inertia.

    The translational part integrates ``ρA w²`` and the rotary part ``ρI θ²`` with
    the interdependent (Φ-dependent) shape functions of the Timoshenko element.

    References
    ----------
    Przemieniecki (1968), eqs. (11.41)–(11.42); Friedman & Kosmatka (1993).
    """
    mt, mr = _mass_parts(rho_kg_m3, area_m2, i_m4, phi, length_m)
    return mt + mr


def _mass_parts(rho_kg_m3, area_m2, i_m4, phi, length_m):
    """(translational, rotary) parts of the consistent mass, each (…, 4, 4)."""
    r, a, i, p, L = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (rho_kg_m3, area_m2, i_m4, phi, length_m))
    )
    p2 = p * p
    d = (1.0 + p) ** 2
    mt = r * a * L / d
    t = np.empty(r.shape + (4, 4))
    t[..., 0, 0] = 13.0 / 35 + 7.0 * p / 10 + p2 / 3
    t[..., 0, 1] = (11.0 / 210 + 11.0 * p / 120 + p2 / 24) * L
    t[..., 0, 2] = 9.0 / 70 + 3.0 * p / 10 + p2 / 6
    t[..., 0, 3] = -(13.0 / 420 + 3.0 * p / 40 + p2 / 24) * L
    t[..., 1, 1] = (1.0 / 105 + p / 60 + p2 / 120) * L * L
    t[..., 1, 2] = (13.0 / 420 + 3.0 * p / 40 + p2 / 24) * L
    t[..., 1, 3] = -(1.0 / 140 + p / 60 + p2 / 120) * L * L
    t[..., 2, 2] = t[..., 0, 0]
    t[..., 2, 3] = -t[..., 0, 1]
    t[..., 3, 3] = t[..., 1, 1]
    mr = r * i / (d * L)
    q = np.empty(r.shape + (4, 4))
    q[..., 0, 0] = 6.0 / 5
    q[..., 0, 1] = (1.0 / 10 - p / 2) * L
    q[..., 0, 2] = -6.0 / 5
    q[..., 0, 3] = (1.0 / 10 - p / 2) * L
    q[..., 1, 1] = (2.0 / 15 + p / 6 + p2 / 3) * L * L
    q[..., 1, 2] = (-1.0 / 10 + p / 2) * L
    q[..., 1, 3] = (-1.0 / 30 - p / 6 + p2 / 6) * L * L
    q[..., 2, 2] = 6.0 / 5
    q[..., 2, 3] = (-1.0 / 10 + p / 2) * L
    q[..., 3, 3] = q[..., 1, 1]
    for m in (t, q):
        for aa in range(4):
            for bb in range(aa):
                m[..., aa, bb] = m[..., bb, aa]
    return mt[..., None, None] * t, mr[..., None, None] * q


def lumped_mass(rho_kg_m3, area_m2, i_m4, phi, length_m) -> np.ndarray:
    """Diagonal lumped element mass ``[m, J, m, J]``, shape (…, 4), for explicit integration.

    * Translation: half the element mass ``ρAL/2`` at each node.
    * Rotation: the element's rotary inertia ``ρIL`` split equally (``ρIL/2`` per node,
      so the total rotary inertia is exact and the frequencies converge like O(h²)), plus
      the Hinton–Rock–Zienkiewicz (HRZ) lumped inertia of the translational field about
      the node — the ``ρA``-part of the consistent rotational diagonal scaled by the same
      factor that makes its translational entries sum to ``ρAL`` (≈ ``ρAL³/78`` in the
      slender limit).  That term vanishes like h³ but keeps the rotational DOFs from
      being nearly massless, which sets the explicit stable time step.
    """
    mt, _ = _mass_parts(rho_kg_m3, area_m2, i_m4, phi, length_m)
    diag = np.diagonal(mt, axis1=-2, axis2=-1).copy()
    r, a, i, L = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (rho_kg_m3, area_m2, i_m4, length_m)))
    total = r * a * L
    scale = total / (diag[..., 0] + diag[..., 2])
    out = diag * scale[..., None]
    out[..., 1] += 0.5 * r * i * L
    out[..., 3] += 0.5 * r * i * L
    return out


@njit(cache=True)
def hermite_shape_values(xi, L, phi=0.0):
    """The four values of :func:`hermite_shape` as a tuple: no array allocated (the time
    loop's contact kernel calls it per wheel and step)."""
    x2 = xi * xi
    x3 = x2 * xi
    c = 1.0 / (1.0 + phi)
    return (c * (1.0 - 3.0 * x2 + 2.0 * x3 + phi * (1.0 - xi)),
            c * L * (xi - 2.0 * x2 + x3 + 0.5 * phi * (xi - x2)),
            c * (3.0 * x2 - 2.0 * x3 + phi * xi),
            c * L * (-x2 + x3 - 0.5 * phi * (xi - x2)))


@njit(cache=True)
def hermite_shape(xi, L, phi=0.0):
    """Deflection shape functions ``N`` (4,) at local coordinate ``xi ∈ [0, 1]``.

    ``w(xi) = N · [w1, θ1, w2, θ2]``.  With ``phi = 0`` these are the cubic Hermite
    polynomials; with the element's shear parameter Φ they are the Timoshenko element's
    interdependent interpolation, for which the work-equivalent nodal load ``P·N`` of a
    point load ``P`` at ``xi`` gives exact nodal displacements (by reciprocity).

    References
    ----------
    Friedman & Kosmatka (1993), eq. (20).
    """
    n0, n1, n2, n3 = hermite_shape_values(xi, L, phi)
    out = np.empty(4)
    out[0] = n0
    out[1] = n1
    out[2] = n2
    out[3] = n3
    return out


@njit(cache=True)
def hermite_shape_dx(xi, L, phi=0.0):
    """Slope shape functions ``dN/dx`` (4,) at ``xi``: ``dw/dx = N' · u_e`` (1/m, –)."""
    x2 = xi * xi
    c = 1.0 / ((1.0 + phi) * L)
    out = np.empty(4)
    out[0] = c * (-6.0 * xi + 6.0 * x2 - phi)
    out[1] = c * L * (1.0 - 4.0 * xi + 3.0 * x2 + 0.5 * phi * (1.0 - 2.0 * xi))
    out[2] = c * (6.0 * xi - 6.0 * x2 + phi)
    out[3] = c * L * (-2.0 * xi + 3.0 * x2 - 0.5 * phi * (1.0 - 2.0 * xi))
    return out
