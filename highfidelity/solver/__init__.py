"""The coupled vehicle-track solver: the numba kernels of Zhai's explicit integration and the
contact forces (:mod:`.integrator`, with the kernel's array tuples), the runner that builds a
passage's model once and runs cases on it (:mod:`.runner`), the result (:mod:`.passage`) and
the contact tables kept on disk for the next process (:mod:`.table_cache`).

May import: every physics layer below (core, geometry, track, vehicle, contact); never
:mod:`highfidelity.runs` or a command layer.
"""
