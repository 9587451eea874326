"""Wheel-rail contact: the laws — Hertz normal contact, Kalker's creep coefficients, FASTSIM
(:mod:`.laws`) — and the contact tables the integrator looks up along the frog: the real
profiles (:mod:`.tables`) or conical treads (:mod:`.cone`), both returning the
:class:`.arrays.ContactArrays` tuple; :mod:`.frog_geometry` shows that geometry without
dynamics (``frog geometry``).

May import: the core, :mod:`highfidelity.geometry`, :mod:`highfidelity.track` (the rails'
nodes) and :mod:`highfidelity.vehicle`; never :mod:`highfidelity.solver`.
"""
