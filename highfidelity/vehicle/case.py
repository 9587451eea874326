"""A `Case`: one vehicle plus the seven random inputs (DESIGN §4), by their contract names.

``Case`` is what the solver runs, what a design row holds, and what the surrogate is asked
about.  Its input fields are exactly :data:`highfidelity.inputs.INPUT_NAMES`, in the units
the names carry; :meth:`Case.vehicle_params` maps them onto the vehicle's SI parameters.
It carries the vehicle's identity — its name (``crh2``, ``c70``, … or a vehicle file's
``name``) and ``vehicle_sha256``, the digest of its definition
(:func:`highfidelity.vehicle.presets.vehicle_digest`) — so a case made for one vehicle
definition is never run on another.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..inputs import INPUT_NAMES, RANDOM_INPUTS, TRUNCATION_SIGMA, input_by_name
from ..params import ParameterError, check_number
from .model import Vehicle
from .presets import canonical_name, preset, resolve_vehicle, vehicle_digest

__all__ = ["Case", "nominal_inputs", "nominal_moments", "vehicle_input_ranges"]


def nominal_inputs(vehicle: str | Vehicle) -> dict[str, float]:
    """The nominal value of each random input for a vehicle, in the input's unit."""
    v = resolve_vehicle(vehicle)
    return {r.name: r.from_si(getattr(v, r.vehicle_field)) for r in RANDOM_INPUTS}


def nominal_moments(vehicle: str | Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Mean (the nominal value) and standard deviation (``cov · mean``) of every random
    input for a vehicle, in :data:`INPUT_NAMES` order and the inputs' units, with the
    default CoVs (:class:`highfidelity.inputs.InputLaw` holds other ones)."""
    nominal = nominal_inputs(vehicle)  # unknown vehicle → ParameterError with a hint
    mean = np.array([nominal[r.name] for r in RANDOM_INPUTS])
    sd = np.array([r.cov for r in RANDOM_INPUTS]) * mean
    return mean, sd


def vehicle_input_ranges(vehicle: str | Vehicle) -> dict[str, tuple[float, float]]:
    """Per input, the range a user may set for this vehicle (``--set``, ``--speed-kmh``,
    ``simulate_passage``, ``predict_stress``): the support of the vehicle's default input
    law, nominal ± 4 sd, within the input's physical range — a C70 (120 km/h nominal) up to
    168 km/h, a CRH2 (200 km/h) up to 280 km/h — except that the speed may go down to the
    physical 1 km/h (any vehicle may run slowly).  The library's :class:`Case` itself takes
    the whole physical range (a solver check at 1 km/h, a case of a wider study's law)."""
    mean, sd = nominal_moments(vehicle)
    out = {}
    for r, m, s in zip(RANDOM_INPUTS, mean, sd):
        lo = r.lo if r.name == "speed_kmh" else max(r.lo, float(m - TRUNCATION_SIGMA * s))
        out[r.name] = (lo, min(r.hi, float(m + TRUNCATION_SIGMA * s)))
    return out


@dataclass(frozen=True)
class Case:
    """One vehicle passage over the frog: the vehicle's name, the 7 random inputs and the
    digest of the vehicle's definition.

    ``vehicle`` is a preset name (an alias is stored as its preset: ``passenger`` →
    ``crh2``) or a vehicle file's name; ``vehicle_sha256`` defaults to the preset's digest
    and is required for a vehicle that is not a preset (:meth:`nominal` and
    :meth:`from_mapping` with a :class:`Vehicle` fill it in).
    """

    vehicle: str
    speed_kmh: float
    car_body_mass_kg: float
    primary_vertical_stiffness_mn_per_m: float
    primary_lateral_stiffness_mn_per_m: float
    secondary_vertical_stiffness_mn_per_m: float
    secondary_lateral_stiffness_mn_per_m: float
    friction_coefficient: float
    vehicle_sha256: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, str) or not self.vehicle:
            raise ParameterError("case.vehicle: expected a vehicle name")
        name = canonical_name(self.vehicle)
        if name is not None:
            object.__setattr__(self, "vehicle", name)
            if not self.vehicle_sha256:
                object.__setattr__(self, "vehicle_sha256", vehicle_digest(preset(name)))
        elif not self.vehicle_sha256:
            resolve_vehicle(self.vehicle)  # an unknown name raises with a hint
            raise ParameterError(f"case.vehicle: {self.vehicle!r} is not a preset: build its case "
                                 "with Case.nominal(vehicle) from the Vehicle itself")
        sha = self.vehicle_sha256
        if not (isinstance(sha, str) and len(sha) == 64 and all(c in "0123456789abcdef" for c in sha)):
            raise ParameterError(f"case.vehicle_sha256: expected 64 hex digits, got {sha!r}")
        for r in RANDOM_INPUTS:
            v = check_number(r.name, getattr(self, r.name), r.lo, r.hi)
            object.__setattr__(self, r.name, v)

    @classmethod
    def nominal(cls, vehicle: str | Vehicle, **overrides: Any) -> "Case":
        """The vehicle (a name, an alias, a file or a :class:`Vehicle`) at its nominal
        values, with some inputs changed by name (physical ranges only)."""
        v = resolve_vehicle(vehicle)
        values = nominal_inputs(v)
        for name, value in overrides.items():
            input_by_name(name)  # unknown names → ParameterError with a hint
            values[name] = value
        return cls(vehicle=v.name, vehicle_sha256=vehicle_digest(v), **values)

    @classmethod
    def checked(cls, vehicle: str | Vehicle, **overrides: Any) -> "Case":
        """:meth:`nominal`, every input given checked against the vehicle's own range
        (:func:`vehicle_input_ranges`): what a user's ``--set`` and the Python API get.
        One line names the input, the vehicle and its range."""
        v = resolve_vehicle(vehicle)
        ranges = vehicle_input_ranges(v)
        for name, value in overrides.items():
            r = input_by_name(name)
            lo, hi = ranges[name]  # inside the physical range: one range in every message
            try:
                check_number(name, value, lo, hi)
            except ParameterError as exc:
                nom = nominal_inputs(v)[name]
                raise ParameterError(
                    f"{exc} for {v.name} (nominal {nom:g} {r.unit}; the vehicle's range is its "
                    f"input law's ±{TRUNCATION_SIGMA:g} sd"
                    f"{', and down to 1 km/h' if name == 'speed_kmh' else ''})") from None
        return cls.nominal(v, **overrides)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, vehicle: str | Vehicle | None = None) -> "Case":
        """From a dict / dataset row holding the 7 inputs (extra keys are ignored); the
        vehicle from ``vehicle`` (a name or a :class:`Vehicle`) or the row's ``vehicle``
        (and ``vehicle_sha256``)."""
        veh = vehicle if vehicle is not None else data.get("vehicle")
        if veh is None:
            raise ParameterError("case: missing 'vehicle'")
        missing = [n for n in INPUT_NAMES if n not in data]
        if missing:
            raise ParameterError(f"case: missing input(s) {', '.join(missing)}")
        if isinstance(veh, Vehicle):
            name, sha = veh.name, vehicle_digest(veh)
        else:
            name, sha = str(veh), str(data.get("vehicle_sha256") or "") if vehicle is None else ""
        return cls(vehicle=name, vehicle_sha256=sha, **{n: data[n] for n in INPUT_NAMES})

    def inputs(self) -> dict[str, float]:
        return {n: getattr(self, n) for n in INPUT_NAMES}

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, n) for n in INPUT_NAMES], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def vehicle_params(self, base: Vehicle | None = None) -> Vehicle:
        """The vehicle's parameter set with this case's inputs applied (SI).

        ``base`` is the vehicle's definition (default: the preset of that name); it must
        be the one the case was made for (its digest), else ParameterError.  A changed car
        body mass scales the car body's inertias in proportion (payload assumed
        distributed like the body; stated in :mod:`highfidelity.vehicle.model`).
        """
        v = base if base is not None else resolve_vehicle(self.vehicle)
        if vehicle_digest(v) != self.vehicle_sha256:
            raise ParameterError(f"case.vehicle_sha256: the case is for another definition of "
                                 f"{self.vehicle!r} than the vehicle given")
        changes = {r.vehicle_field: r.to_si(getattr(self, r.name)) for r in RANDOM_INPUTS}
        scale = changes["car_body_mass_kg"] / v.car_body_mass_kg
        for f in ("car_body_roll_inertia_kg_m2", "car_body_pitch_inertia_kg_m2",
                  "car_body_yaw_inertia_kg_m2"):
            changes[f] = getattr(v, f) * scale
        return v.replace(**changes)
