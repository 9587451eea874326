"""The seven random inputs (DESIGN §4): the one source of truth for their names, units,
coefficients of variation, the vehicle parameter each one sets, and their bounds.

These names are the contract used everywhere: :class:`highfidelity.vehicle.case.Case` fields,
``--set NAME=VALUE`` on the command line, dataset columns and surrogate inputs.

Distribution (DESIGN §4): every input is normal with its mean at the vehicle's nominal
value and the CoV below, **truncated at mean ± 4 standard deviations**
(:data:`TRUNCATION_SIGMA`).  With CoV ≤ 0.2 the lower truncation point is ≥ 0.2 × mean,
so no sample can be a negative or zero stiffness, mass, speed or friction coefficient.
The probability mass removed is 2·Φ(−4) ≈ 6.3e-5 per input.  The design of experiments
covers the same support, so the surrogate is never asked to extrapolate by sampling.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "RandomInput",
    "RANDOM_INPUTS",
    "INPUT_NAMES",
    "TRUNCATION_SIGMA",
    "input_by_name",
]

#: Inputs are truncated normals on mean ± TRUNCATION_SIGMA · sd.
TRUNCATION_SIGMA = 4.0


@dataclass(frozen=True)
class RandomInput:
    """One random input.

    Attributes
    ----------
    name : contract name, carries the unit (``speed_kmh``)
    unit : unit of values given by that name
    cov : coefficient of variation of the normal distribution
    vehicle_field : the :class:`highfidelity.vehicle.model.Vehicle` field (SI) it sets
    si_per_unit : factor from the user unit to the vehicle field's SI unit
    lo, hi : physically admissible range of a value given by a user (``--set``)
    description : one line for help texts and reports
    """

    name: str
    unit: str
    cov: float
    vehicle_field: str
    si_per_unit: float
    lo: float
    hi: float
    description: str

    def to_si(self, value: float) -> float:
        return float(value) * self.si_per_unit

    def from_si(self, value_si: float) -> float:
        return float(value_si) / self.si_per_unit


RANDOM_INPUTS: tuple[RandomInput, ...] = (
    RandomInput("speed_kmh", "km/h", 0.1, "nominal_speed_m_per_s", 1.0 / 3.6,
                1.0, 400.0, "vehicle speed"),
    RandomInput("car_body_mass_kg", "kg", 0.2, "car_body_mass_kg", 1.0,
                1.0e3, 2.0e5, "car body mass (payload varies it)"),
    RandomInput("primary_vertical_stiffness_mn_per_m", "MN/m", 0.2,
                "primary_vertical_stiffness_n_per_m", 1.0e6, 1.0e-3, 1.0e3,
                "primary suspension vertical stiffness, per axle box"),
    RandomInput("primary_lateral_stiffness_mn_per_m", "MN/m", 0.2,
                "primary_lateral_stiffness_n_per_m", 1.0e6, 1.0e-3, 1.0e3,
                "primary suspension lateral stiffness, per axle box"),
    RandomInput("secondary_vertical_stiffness_mn_per_m", "MN/m", 0.2,
                "secondary_vertical_stiffness_n_per_m", 1.0e6, 1.0e-3, 1.0e3,
                "secondary suspension vertical stiffness, per side of a bogie"),
    RandomInput("secondary_lateral_stiffness_mn_per_m", "MN/m", 0.2,
                "secondary_lateral_stiffness_n_per_m", 1.0e6, 1.0e-3, 1.0e3,
                "secondary suspension lateral stiffness, per side of a bogie"),
    RandomInput("friction_coefficient", "-", 0.2, "friction_coefficient", 1.0,
                0.01, 1.0, "wheel-rail friction coefficient"),
)

INPUT_NAMES: tuple[str, ...] = tuple(r.name for r in RANDOM_INPUTS)


def input_by_name(name: str) -> RandomInput:
    """The :class:`RandomInput` called ``name``; unknown names get a hint."""
    for r in RANDOM_INPUTS:
        if r.name == name:
            return r
    from .params import ParameterError, did_you_mean

    raise ParameterError(
        f"unknown input {name!r}{did_you_mean(name, INPUT_NAMES)}; "
        f"known inputs: {', '.join(INPUT_NAMES)}"
    )
