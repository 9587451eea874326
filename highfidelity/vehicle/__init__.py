"""The rigid multibody vehicles (CRH2 motor car, loaded C70 wagon): their parameters and the
42-DOF model the integrator advances (:mod:`.model`).

May import: the core (and :mod:`highfidelity.geometry.profiles`, for a vehicle's wheel
profile name).
"""
