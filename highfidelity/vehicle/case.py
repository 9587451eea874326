"""A `Case`: one vehicle plus the seven random inputs (DESIGN §4), by their contract names.

``Case`` is what the solver runs, what a design row holds, and what the surrogate is asked
about.  Its fields are exactly :data:`highfidelity.inputs.INPUT_NAMES`, in the units the
names carry; :meth:`Case.vehicle_params` maps them onto the vehicle's SI parameters.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..inputs import INPUT_NAMES, RANDOM_INPUTS, input_by_name
from ..params import ParameterError, check_number
from .model import VEHICLE_NAMES, Vehicle, vehicle_by_name

__all__ = ["Case", "nominal_inputs", "nominal_moments"]


def nominal_inputs(vehicle: str | Vehicle) -> dict[str, float]:
    """The nominal value of each random input for a vehicle, in the input's unit."""
    v = vehicle_by_name(vehicle) if isinstance(vehicle, str) else vehicle
    return {r.name: r.from_si(getattr(v, r.vehicle_field)) for r in RANDOM_INPUTS}


def nominal_moments(vehicle: str | Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Mean (the nominal value) and standard deviation (``cov · mean``) of every random
    input for a vehicle, in :data:`INPUT_NAMES` order and the inputs' units (a design's and
    the benchmarks' moments; :class:`reliability.distributions.InputDistribution` computes
    the same from its validated means and CoVs)."""
    nominal = nominal_inputs(vehicle)  # unknown vehicle → ParameterError with a hint
    mean = np.array([nominal[r.name] for r in RANDOM_INPUTS])
    sd = np.array([r.cov for r in RANDOM_INPUTS]) * mean
    return mean, sd


@dataclass(frozen=True)
class Case:
    """One vehicle passage over the frog: a vehicle name and the 7 random inputs."""

    vehicle: str
    speed_kmh: float
    car_body_mass_kg: float
    primary_vertical_stiffness_mn_per_m: float
    primary_lateral_stiffness_mn_per_m: float
    secondary_vertical_stiffness_mn_per_m: float
    secondary_lateral_stiffness_mn_per_m: float
    friction_coefficient: float

    def __post_init__(self) -> None:
        if self.vehicle not in VEHICLE_NAMES:
            vehicle_by_name(self.vehicle)  # raises with a hint
        for r in RANDOM_INPUTS:
            v = check_number(r.name, getattr(self, r.name), r.lo, r.hi)
            object.__setattr__(self, r.name, v)

    @classmethod
    def nominal(cls, vehicle: str, **overrides: Any) -> "Case":
        """The vehicle at its nominal values, with some inputs changed by name."""
        values = nominal_inputs(vehicle)
        for name, value in overrides.items():
            input_by_name(name)  # unknown names → ParameterError with a hint
            values[name] = value
        return cls(vehicle=vehicle, **values)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, vehicle: str | None = None) -> "Case":
        """From a dict / dataset row holding the 7 inputs (extra keys are ignored)."""
        veh = vehicle if vehicle is not None else data.get("vehicle")
        if veh is None:
            raise ParameterError("case: missing 'vehicle'")
        missing = [n for n in INPUT_NAMES if n not in data]
        if missing:
            raise ParameterError(f"case: missing input(s) {', '.join(missing)}")
        return cls(vehicle=str(veh), **{n: data[n] for n in INPUT_NAMES})

    def inputs(self) -> dict[str, float]:
        return {n: getattr(self, n) for n in INPUT_NAMES}

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, n) for n in INPUT_NAMES], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def vehicle_params(self, base: Vehicle | None = None) -> Vehicle:
        """The vehicle's parameter set with this case's inputs applied (SI).

        A changed car body mass scales the car body's inertias in proportion (payload
        assumed distributed like the body; stated in :mod:`highfidelity.vehicle.model`).
        """
        v = base if base is not None else vehicle_by_name(self.vehicle)
        changes = {r.vehicle_field: r.to_si(getattr(self, r.name)) for r in RANDOM_INPUTS}
        scale = changes["car_body_mass_kg"] / v.car_body_mass_kg
        for f in ("car_body_roll_inertia_kg_m2", "car_body_pitch_inertia_kg_m2",
                  "car_body_yaw_inertia_kg_m2"):
            changes[f] = getattr(v, f) * scale
        return v.replace(**changes)
