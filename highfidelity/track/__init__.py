"""The frog's track as Timoshenko beam finite elements: the elements (:mod:`.beam`), the
assembled rails, baseplates, pads and blocks and the static solve (:mod:`.assembly`), the
rail-bottom stress recovery (:mod:`.stress`), static wheel loads (:mod:`.static`) and the
rainflow count of a stress history (:mod:`.rainflow`).

May import: the core and :mod:`highfidelity.geometry`.
"""
