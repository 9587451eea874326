"""The numerical settings of a passage: :class:`SolverSettings` (the fast default and
:meth:`SolverSettings.reference`, solver 0.3.0's numerics), validated on construction.

Moved from :mod:`.runner` (issue 21), which re-exports it.  May import: the core
(:mod:`highfidelity.params`), numpy, and the integrator's scheme codes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import ParameterError, check_number
from .integrator import TRACK_IMEX, TRACK_ZHAI

__all__ = ["SolverSettings", "CONTACT_MODELS", "TRACK_INTEGRATORS"]


#: Contact models a solver can be built with (SolverSettings.contact_model).
CONTACT_MODELS = ("cone", "profile")
#: Track integrators (SolverSettings.track_integrator) and their kernel codes.
TRACK_INTEGRATORS = {"zhai": TRACK_ZHAI, "imex": TRACK_IMEX}


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings of a passage.

    The defaults are the fast configuration of solver 0.5.0 (issue 21): the same track,
    vehicle and contact model, the track integrated with the implicit–explicit step
    (damping implicit, :mod:`.numerics`) at Δt = 2.5e-5 s — four steps per recorded
    sample, 0.84 of the track's stability limit 2.99e-5 s —, FASTSIM every 1e-4 s, the
    other rails' stresses at the recorded steps.  ``reference()`` gives solver 0.3.0's
    configuration, which the fast one is checked against on 69 cases, the conical-tread
    comparison passage included (tests/highfidelity/test_fast_solver.py, docs/notes.md
    Issue 21).  Solver 0.4.0's fast configuration (rotary inertia × 2 and the heel bolts
    tied, Δt = 1e-4/3 s) was a third faster but moved the point-rail tip's small peaks
    by up to 1.08 % of a passage's highest after a wheel flight on the softer support of
    issue 24 (goal 1 %), and the levers stay selectable (``rotary_inertia_scale``,
    ``tie_heel_bolts``, ``max_dt_s``).

    lead_start_m : leading axle position at t = 0 (before the point-rail tip)
    trail_end_m : the run ends when the trailing axle reaches this x
    dt_s : time step; ``None`` → min(max_dt_s, dt_stability_fraction × the explicit
        stability limit of the integrated track model)
    max_dt_s, dt_stability_fraction : the automatic step's cap and its fraction of the
        (undamped) stability limit of the integrated model (fast: 2.5e-5 s — four steps
        per recorded sample — and 0.85, the margin for the Hertz springs; reference:
        1e-5 s and 0.5, the margin for the Hertz springs and the explicit damping, which
        alone limits Zhai's method to ≈ 2e-5 s on the default turnout)
    track_integrator : ``"imex"`` (fast: central differences for stiffness and contact,
        the track's linear damping implicit, :func:`.integrator.imex_predict`) or
        ``"zhai"`` (reference: Zhai's explicit two-step method, damping explicit); the
        vehicle is always integrated with Zhai's method
    rotary_inertia_scale : factor on the lumped rotary inertia of every rotational track
        DOF (rails' θ, ψ; baseplates' roll), :mod:`.numerics` (fast and reference 1)
    tie_heel_bolts : the heel bolts as rigid ties instead of 10 MN/mm springs
        (:mod:`.numerics`; fast and reference False)
    all_peaks_every_step : peaks of every rail's sections over every step (reference);
        False: the point rail's sections (the outputs) every step, the other rails' at
        the recorded steps
    record_dt_s : history sampling interval (peaks are taken over every step)
    tangential_every : FASTSIM refresh interval in steps (fast 4, reference 10: both
        1e-4 s)
    history_length_m : point-rail sections (from the tip) whose history is recorded
    max_lost_contact_s : a wheel may leave every rail this long: a short flight over the
        frog's vertical geometry is physical (≈ 7 ms for the CRH2 at 200 km/h, longer
        for light, fast cases); a wheel off every rail for longer than 50 ms (≈ 3 m at
        200 km/h) has lost contact entirely and the run is reported as invalid
    duration_s : simulate this long instead (``None``: until the trailing axle reaches
        ``trail_end_m``)
    contact_model : ``"profile"`` (default: the vehicle's real wheel profile on the real
        rail heads, :mod:`..contact.tables`) or ``"cone"`` (conical treads on crowned
        tops, :mod:`.contact_cone`: solver 0.1.0's model, kept to compare against)
    """

    lead_start_m: float = -4.0
    trail_end_m: float = 4.0
    dt_s: float | None = None
    max_dt_s: float = 2.5e-5
    dt_stability_fraction: float = 0.85
    track_integrator: str = "imex"
    rotary_inertia_scale: float = 1.0
    tie_heel_bolts: bool = False
    all_peaks_every_step: bool = False
    record_dt_s: float = 1e-4
    tangential_every: int = 4
    fastsim_nx: int = 8
    fastsim_ny: int = 6
    history_length_m: float = 6.0
    max_lost_contact_s: float = 50e-3
    duration_s: float | None = None
    contact_model: str = "profile"

    @classmethod
    def reference(cls, **overrides) -> "SolverSettings":
        """Solver 0.3.0's configuration: the full track model (physical rotary inertia,
        flexible heel bolts), Δt = 1e-5 s, FASTSIM every 10 steps, every section's peak
        over every step; ``overrides`` set other fields (``contact_model="cone"`` …)."""
        ref = dict(max_dt_s=1e-5, dt_stability_fraction=0.5, track_integrator="zhai",
                   rotary_inertia_scale=1.0, tie_heel_bolts=False, all_peaks_every_step=True,
                   tangential_every=10)
        return cls(**{**ref, **overrides})

    #: The fields :meth:`reference` sets: the numerics of the time loop.
    NUMERICS_FIELDS = ("max_dt_s", "dt_stability_fraction", "track_integrator",
                       "rotary_inertia_scale", "tie_heel_bolts", "all_peaks_every_step",
                       "tangential_every")

    @property
    def configuration(self) -> str:
        """``"reference"`` or ``"fast"`` where the numerics (:data:`NUMERICS_FIELDS`, an
        automatic Δt) are those of :meth:`reference` or of the defaults, else
        ``"custom"``."""
        for name, other in (("reference", SolverSettings.reference()), ("fast", SolverSettings())):
            if self.dt_s is None and all(getattr(self, k) == getattr(other, k)
                                         for k in self.NUMERICS_FIELDS):
                return name
        return "custom"

    def __post_init__(self):
        from ..params import did_you_mean

        if self.contact_model not in CONTACT_MODELS:
            raise ParameterError(f"settings.contact_model: {self.contact_model!r} is not one of "
                                 f"{list(CONTACT_MODELS)}{did_you_mean(str(self.contact_model), CONTACT_MODELS)}")
        if self.track_integrator not in TRACK_INTEGRATORS:
            raise ParameterError(
                f"settings.track_integrator: {self.track_integrator!r} is not one of "
                f"{list(TRACK_INTEGRATORS)}{did_you_mean(str(self.track_integrator), TRACK_INTEGRATORS)}")
        # every field is validated and stored as the checked number (a TOML string such
        # as "1e-5" or an integer-valued float would otherwise reach the kernel as is)
        checks = {
            "lead_start_m": dict(lo=-500.0, hi=0.0),
            "trail_end_m": dict(lo=0.0, hi=500.0),
            "dt_s": dict(lo=1e-7, hi=1e-3),
            "max_dt_s": dict(lo=1e-7, hi=1e-3),
            "dt_stability_fraction": dict(lo=0.0, hi=1.0, lo_open=True),
            "rotary_inertia_scale": dict(lo=1.0, hi=100.0),
            "record_dt_s": dict(lo=1e-6, hi=1e-2),
            "tangential_every": dict(lo=1, hi=1000, integer=True),
            "fastsim_nx": dict(lo=1, hi=1000, integer=True),
            "fastsim_ny": dict(lo=1, hi=1000, integer=True),
            "history_length_m": dict(lo=0.0, hi=500.0, lo_open=True),
            "max_lost_contact_s": dict(lo=0.0, hi=10.0),
            "duration_s": dict(lo=0.0, hi=10.0, lo_open=True),
        }
        for name, kw in checks.items():
            value = getattr(self, name)
            if value is None and name in ("dt_s", "duration_s"):
                continue
            object.__setattr__(self, name, check_number(f"settings.{name}", value, **kw))
        for name in ("tie_heel_bolts", "all_peaks_every_step"):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise ParameterError(f"settings.{name}: {value!r} is not true or false")
            object.__setattr__(self, name, bool(value))
