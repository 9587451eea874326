"""Geometry of the frog, the first layer above the core: the rail sections along the point
rail (:mod:`.sections`, :mod:`.point_rail`), the rail-head and wheel profiles (:mod:`.profiles`)
and the turnout's parameters and layout (:mod:`.turnout`).

May import: :mod:`highfidelity.params` (the core) and numpy/scipy; nothing above it.
"""
