"""Wheel-rail contact: the laws — Hertz normal contact (:mod:`.hertz`), Kalker's creep
coefficients (:mod:`.kalker`), FASTSIM (:mod:`.fastsim`) — and the contact tables the integrator looks up along the frog: the real
profiles (:mod:`.tables`) or conical treads (:mod:`.cone`), both returning the
:class:`.arrays.ContactArrays` tuple; :mod:`.frog_geometry` shows that geometry without
dynamics (``frog geometry``).

May import: the core, :mod:`highfidelity.geometry`, :mod:`highfidelity.track` (the rails'
nodes) and :mod:`highfidelity.vehicle`; never :mod:`highfidelity.solver`.

The laws, in full
-----------------
Wheel–rail contact mechanics: Hertz normal contact and Kalker's FASTSIM tangential contact.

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
