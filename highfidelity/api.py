"""The solver in a notebook: :func:`simulate_passage` (re-exported as
``highfidelity.simulate_passage``).

One call, one passage of a vehicle over the frog; the answer holds plain NumPy arrays and
a pandas DataFrame whose names carry their units.  Solvers are built once per vehicle,
turnout and settings and reused by later calls (:func:`highfidelity.solver.runner.simulate`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PassageResult", "simulate_passage"]


@dataclass(frozen=True)
class PassageResult:
    """One passage over the frog, on the point rail's output sections.

    Attributes
    ----------
    vehicle : the vehicle's name (``crh2``, ``c70``, ``c70-empty`` or a vehicle file's name)
    vehicle_sha256 : the digest of the vehicle's definition
    inputs : the 7 random inputs of the case, by name, in the units their names carry
    sections_m : (ns,) section positions along the point rail from its tip, m
    peak_stress_mpa, min_stress_mpa : (ns,) extremes of the rail-bottom bending stress
        over every time step, MPa (tension positive)
    time_s : (nt,) times of the recorded history, s
    history_sections_m : (nh,) the sections whose history is recorded (the point rail's
        first ``SolverSettings.history_length_m``, 6 m by default), m
    stress_mpa : (nt, nh) recorded rail-bottom stress history σ(t, section), MPa
    critical_section_m : section of the highest peak, m
    max_peak_stress_mpa : that peak, MPa
    passage : the full :class:`highfidelity.solver.passage.Passage` (every rail, contact forces,
        rainflow cycles; ``passage.save(path)`` writes it as ``frog simulate`` does)
    """

    vehicle: str
    vehicle_sha256: str
    inputs: dict[str, float]
    sections_m: np.ndarray
    peak_stress_mpa: np.ndarray
    min_stress_mpa: np.ndarray
    time_s: np.ndarray
    history_sections_m: np.ndarray
    stress_mpa: np.ndarray
    critical_section_m: float
    max_peak_stress_mpa: float
    passage: Any

    def peaks(self):
        """A DataFrame, one row per section: ``section_m``, ``peak_stress_mpa``,
        ``min_stress_mpa``."""
        import pandas as pd

        return pd.DataFrame({"section_m": self.sections_m, "peak_stress_mpa": self.peak_stress_mpa,
                             "min_stress_mpa": self.min_stress_mpa})


def simulate_passage(vehicle="passenger", *, turnout=None, settings=None,
                     reference: bool = False, **inputs: float) -> PassageResult:
    """Simulate one passage of ``vehicle`` over the frog with the high-fidelity solver.

    Parameters
    ----------
    vehicle : a preset (``crh2``: CRH2 motor car, 200 km/h; ``c70``: loaded C70, 120 km/h;
        ``c70-empty``: empty C70), an alias (``passenger``, ``freight``), a vehicle TOML
        file or a :class:`highfidelity.vehicle.model.Vehicle`
    turnout : :class:`highfidelity.geometry.turnout.Turnout`, a turnout TOML path, or ``None`` (the
        default turnout)
    settings : :class:`highfidelity.solver.runner.SolverSettings` (default: production values,
        the fast configuration)
    reference : run the reference configuration instead (``SolverSettings.reference()``:
        solver 0.3.0's numerics, ≈ 3× slower; the fast default is checked against it);
        with ``settings`` given, its other fields are kept
    **inputs : any of the 7 random inputs by name (``speed_kmh=100``,
        ``car_body_mass_kg=60000`` ...); unset ones at the vehicle's nominal values.
        A name or value out of the vehicle's range
        (:func:`highfidelity.vehicle.case.vehicle_input_ranges`) raises
        :class:`highfidelity.params.ParameterError` with one line naming it and the range.

    Returns
    -------
    PassageResult

    Raises
    ------
    highfidelity.solver.runner.SimulationError
        The run became unstable or a wheel left every rail too long (never data).
    """
    from .geometry.turnout import load_turnout
    from .solver.runner import simulate
    from .vehicle.case import Case
    from .vehicle.presets import resolve_vehicle

    from dataclasses import asdict

    from .solver.runner import SolverSettings

    v = resolve_vehicle(vehicle)
    case = Case.checked(v, **inputs)  # validates names and the vehicle's ranges first
    if reference:
        base = {} if settings is None else asdict(settings)
        settings = SolverSettings.reference(**{k: val for k, val in base.items()
                                               if k not in SolverSettings.NUMERICS_FIELDS})
    if turnout is None or isinstance(turnout, str) or hasattr(turnout, "__fspath__"):
        turnout = load_turnout(None if turnout is None else str(turnout))
    passage = simulate(case, turnout, settings, vehicle=v)
    point = np.flatnonzero(passage.rail_mask("point"))
    point = point[np.argsort(passage.section_x_m[point], kind="stable")]
    nh = passage.stress_mpa.shape[1]  # the history's columns are the first nh sections
    return PassageResult(
        vehicle=case.vehicle, vehicle_sha256=case.vehicle_sha256, inputs=case.inputs(),
        sections_m=passage.section_x_m[point].copy(),
        peak_stress_mpa=passage.peak_stress_mpa[point].copy(),
        min_stress_mpa=passage.min_stress_mpa[point].copy(),
        time_s=passage.time_s.copy(), history_sections_m=passage.section_x_m[:nh].copy(),
        stress_mpa=np.asarray(passage.stress_mpa, dtype=np.float64),
        critical_section_m=passage.critical_section_m,
        max_peak_stress_mpa=float(passage.peak_stress_mpa[passage.critical_index]),
        passage=passage)
