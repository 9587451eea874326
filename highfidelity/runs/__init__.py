"""Orchestration of many solver runs, no physics: space-filling designs of cases
(:mod:`.design`), their generation on Dask (:mod:`.generate`, :mod:`.worker_lifetime`) and the
datasets they make (:mod:`.dataset`).

May import: the core and :mod:`highfidelity.solver`; never a command layer.
"""
