"""The shortened passage every test of the run machinery uses (one definition).

Tests of generate/adapt/study/report orchestration need real solver runs, not whole
passages.  ``SHORT``: the leading axle starts 0.5 m before the point-rail tip and the run
lasts 45 ms of simulated time, the history of the first 2 m is recorded — the CRH2 crosses
the transfer, the C70 reaches it (the stresses are real and case-dependent; a run takes
≈ 0.2 s, a tenth of a passage to the trailing axle), the same numbers in a settings file,
a study's ``[solver]`` table and in process.  A test of physics over the frog runs its own,
longer window and says why.
"""
from __future__ import annotations

import dataclasses
import json

from highfidelity.solver.runner import SolverSettings

SHORT = SolverSettings(lead_start_m=-0.5, duration_s=0.045, history_length_m=2.0)


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return json.dumps(value)  # numbers and strings are the same in TOML


def settings_toml(settings: SolverSettings = SHORT, table: str = "settings", **extra) -> str:
    """A TOML table of the keys of ``settings`` that differ from the defaults (a
    ``--settings`` file's ``[settings]``, or a study's ``[solver]`` with ``extra`` keys
    such as ``cycle_floor_mpa``)."""
    default = SolverSettings()
    keys = {f.name: getattr(settings, f.name) for f in dataclasses.fields(SolverSettings)
            if getattr(settings, f.name) != getattr(default, f.name)}
    lines = [f"[{table}]"] + [f"{k} = {_toml(v)}" for k, v in {**keys, **extra}.items()]
    return "\n".join(lines) + "\n"
