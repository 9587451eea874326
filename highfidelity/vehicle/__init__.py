"""The rigid multibody vehicles (CRH2 motor car, loaded C70 wagon): their parameters and the
42-DOF model the integrator advances (:mod:`.model`), and a :class:`~.case.Case` — one
vehicle and the seven random inputs, what the solver runs (:mod:`.case`).

May import: the core (and :mod:`highfidelity.geometry.profiles`, for a vehicle's wheel
profile name).
"""
