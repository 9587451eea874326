"""Vehicles as data: the shipped presets, their aliases, vehicle files, and the digest that
identifies a vehicle definition wherever it is recorded.

* **Presets** are the TOML files of ``highfidelity/data/vehicles/`` (package data), one
  per :data:`PRESET_NAMES` entry, each value with its source or *(estimate)*: the one
  source of truth (``Vehicle.crh2_motor_car()`` etc. read them).
* **Aliases** (:data:`VEHICLE_ALIASES`): ``passenger`` = ``crh2``, ``freight`` = ``c70``,
  the names the toolkit used before vehicles were data; they keep working everywhere.
* **Files**: any other vehicle is a TOML file of the same layout (every
  :class:`~.model.Vehicle` field, SI units named in the keys, or ``base = "c70"`` plus the
  keys that differ), loaded by :func:`resolve_vehicle`.
* **Identity**: :func:`vehicle_digest` is the SHA-256 of a vehicle's canonical content.
  Designs, datasets, runs, models and life answers record it with the vehicle's name, and
  a model trained for one definition is refused when asked about another.

The digest covers every field but ``name``: the name is a label (a copy of ``c70.toml``
renamed ``my-c70`` is the same vehicle and answers with the same models); every other
field enters with its value in SI, a wheel profile by name (``lma``, ``lm``, ``cone``: the
packaged profiles are the solver's data files, covered by the solver digest) or, for a
CSV profile, by its parsed points — moving the file does not change the digest, editing a
point does.

May import: the core, :mod:`.model` and :mod:`highfidelity.geometry.profiles`.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
from typing import Any, Mapping

from ..params import ParameterError
from .model import (PRESET_NAMES, VEHICLE_ALIASES, VEHICLE_CHOICES_TEXT, Vehicle, load_preset,
                    preset_file, vehicle_by_name)

__all__ = ["PRESET_NAMES", "VEHICLE_ALIASES", "PRESET_TITLES", "VEHICLE_CHOICES_TEXT",
           "preset", "preset_file", "canonical_name", "given_label", "resolve_vehicle", "vehicle_digest",
           "vehicle_identity", "canonical_content", "check_vehicle_identity", "DIGEST_FORMAT"]

#: One line per preset for help texts and reports.
PRESET_TITLES = {"crh2": "CRH2 motor car (passenger)",
                 "c70": "C70 open wagon, loaded (freight)",
                 "c70-empty": "C70 open wagon, empty"}
#: Tag of the canonical content (changes if its layout ever does).
DIGEST_FORMAT = "frog-fatigue/vehicle/1"
_PACKAGED_PROFILES = ("lma", "lm", "cone")


def preset(name: str) -> Vehicle:
    """The preset vehicle ``name`` (read once from its file)."""
    return load_preset(name)


def canonical_name(spec: str) -> str | None:
    """The preset name ``spec`` stands for (itself or through an alias, in any case:
    ``CRH2`` is ``crh2``), else None."""
    key = given_label(spec)
    if key is None:
        return None
    return key if key in PRESET_NAMES else VEHICLE_ALIASES[key]


def given_label(spec) -> str | None:
    """The label a preset or alias is known by as given (``Passenger`` → ``passenger``,
    ``CRH2`` → ``crh2``): the name as written, trimmed and in lower case, when it names a
    preset or an alias; else None (a file is labelled by its vehicle's ``name``)."""
    if not isinstance(spec, str):
        return None
    key = spec.strip().lower()
    return key if key in PRESET_NAMES or key in VEHICLE_ALIASES else None


def resolve_vehicle(spec: str | os.PathLike | Vehicle) -> Vehicle:
    """A :class:`Vehicle` from a preset name, an alias, a vehicle TOML file or a Vehicle.

    Raises
    ------
    ParameterError
        One line: an unknown name (with "did you mean"), a missing or bad file (naming the
        file, the key and its allowed range), a file that takes a preset's name for
        another definition.
    """
    if isinstance(spec, Vehicle):
        return spec
    name = canonical_name(spec)
    if name is not None:  # a preset or an alias, in any case
        return load_preset(name)
    v = vehicle_by_name(spec)
    taken = canonical_name(v.name)
    if taken is not None and vehicle_digest(v) != vehicle_digest(preset(taken)):
        raise ParameterError(f"{spec}: vehicle.name {v.name!r} is the preset {taken!r}'s name but "
                             "the file defines another vehicle; give it its own name")
    return v


def canonical_content(v: Vehicle) -> dict[str, Any]:
    """What :func:`vehicle_digest` hashes: every field but ``name`` (SI values), the wheel
    profile by name or, for a CSV file, by the SHA-256 of its parsed points."""
    d = v.to_dict()
    d.pop("name")
    wp = d["wheel_profile"]
    if wp not in _PACKAGED_PROFILES:
        import numpy as np

        from ..geometry.profiles import WheelProfile

        prof = WheelProfile.from_file(wp)
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(prof.s_m, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(prof.h_m, dtype="<f8").tobytes())
        d["wheel_profile"] = {"csv_points_sha256": h.hexdigest(), "points": int(prof.s_m.size)}
    return {"format": DIGEST_FORMAT, **d}


def _digest(v: Vehicle) -> str:
    text = json.dumps(canonical_content(v), sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


_cached_digest = functools.lru_cache(maxsize=256)(_digest)


def vehicle_digest(v: Vehicle) -> str:
    """SHA-256 (hex) of the vehicle's canonical content (:func:`canonical_content`):
    what identifies a vehicle definition in every design, dataset, run, model and life
    answer.  A CSV wheel profile is read each time (its file may change)."""
    if v.wheel_profile in _PACKAGED_PROFILES:
        return _cached_digest(v)
    return _digest(v)


def vehicle_identity(v: Vehicle) -> dict[str, str]:
    """``{"vehicle": name, "vehicle_sha256": digest}``: the two keys every artifact records."""
    return {"vehicle": v.name, "vehicle_sha256": vehicle_digest(v)}


def check_vehicle_identity(recorded: Mapping[str, Any], v: Vehicle, what: str) -> None:
    """Refuse (one line) an artifact ``recorded`` for another vehicle definition than ``v``.

    ``recorded`` holds ``vehicle_sha256`` (and ``vehicle``, its name); an artifact without
    a digest is refused too: it was written before vehicles were data and must be upgraded
    once (``python -m highfidelity.digest --vehicle DIR``), never assumed to match.
    """
    got = recorded.get("vehicle_sha256")
    name = recorded.get("vehicle")
    if got is None:
        raise ParameterError(f"{what}: records no vehicle_sha256 (written before vehicles were "
                             "data): add it once with `python -m highfidelity.digest --vehicle DIR`")
    if got != vehicle_digest(v):
        raise ParameterError(
            f"{what}: made for vehicle {name!r} (sha256 {str(got)[:12]}…), asked about "
            f"{v.name!r} (sha256 {vehicle_digest(v)[:12]}…): another vehicle definition")

