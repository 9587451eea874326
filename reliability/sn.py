"""Life model: S–N curve of 60 kg/m rail, Goodman mean-stress correction, Miner's rule,
and a traffic mix (DESIGN §5).

S–N curve (source Table 2, parallel P–S–N curves with one slope)::

    S = a_p − b · lg N,        p = 99 / 99.9 / 99.99 % survival,
    a = 472.01 / 455.46 / 441.75 MPa,  b = 48.08 MPa.

Goodman with a constant mean stress σ_m = σ_t + σ_c (thermal plus residual)::

    S = (1 − σ_m/σ_b)(a − b lg N)   ⇒   N = 10^((a − k S)/b),   k = σ_b/(σ_b − σ_m),

σ_b = 1180 MPa (U75VH), σ_t = E α ΔT = 210 GPa · 11.5e-6/°C · 30 °C = 72.45 MPa
(ΔT = T₀ − T, tension positive: the continuously welded rail is colder than its neutral
temperature), σ_c = 0 by default.  Miner: D = Σ nᵢ/Nᵢ; the life is 1/D repetitions of the
load spectrum (T_f = T₀/D_T).

What S means — decisions the user can change (:class:`LifeSettings`), recorded in every
result through :meth:`LifeSettings.to_dict`:

* ``cycle_definition = "peak"`` (the source's view, default): every vehicle passage loads
  a section ``cycles_per_passage`` times (default 4: one cycle per axle of the 4-axle
  vehicle), each cycle at the section's **peak stress of the whole passage**.  This is
  conservative: all axles are taken as severe as the worst one.  Set
  ``cycles_per_passage = 1`` for "one cycle per vehicle".
* ``cycle_definition = "rainflow"``: the rainflow cycles (ASTM E1049-85) of the section's
  whole stress history during the passage; the passage is then summarised by its
  *damage-equivalent stress* S_eq, the stress of **one** cycle with the same Miner damage
  (:func:`equivalent_stress`).  Because the three curves share the slope b, S_eq does not
  depend on the survival level (it does depend on b and on the Goodman factor k).
* ``amplitude``: ``"peak"`` (default, as the source) takes S as the cycle's maximum
  stress (for a rainflow cycle: mean + range/2; for the peak definition: the passage
  maximum); ``"range"`` takes S as max − min.
* ``omission_level_mpa``: cycles with S below it cause no damage.  A semi-log S–N curve has
  no endurance limit — S = 0 would still give N = 10^(a/b) ≈ 6e9 — so without an omission
  level the vibration ripple of a rainflow count would add spurious damage.  Default
  10 MPa *(estimate)*: 7 % of the 99 % curve's 1e7-cycle strength (135 MPa); such a cycle
  does < 1e-3 of the damage of a 150 MPa cycle.  It never matters for the peak definition,
  whose peaks are far above it.

Validity: the curve is a fit to tests in the high-cycle range.  Stress where
k S ≥ a (N ≤ 1) is beyond it; the formula is *not* clipped there (a life below one cycle
simply means immediate failure, and clipping would break the exact shift between survival
levels that the engine uses); results count such samples.  Very small S (but above the
omission level) follows the curve to very long lives, never infinity.

References
----------
.. [1] Source study of the movable point rail, Table 2 (P–S–N curves of 60 kg/m rail in
   bending) and its Goodman/Miner method (DESIGN §5).
.. [2] Goodman, J. (1899). *Mechanics Applied to Engineering*. Longmans.
.. [3] Miner, M. A. (1945). Cumulative damage in fatigue. *J. Appl. Mech.* 12, A159–A164.
.. [4] ASTM E1049-85 (2017), §5.4.4 rainflow counting.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from highfidelity.params import ParameterError, Params, check_number, did_you_mean, param
from surrogate.targets import (DEFAULT_OMISSION_LEVEL_MPA, DEFAULT_SN_B_MPA,
                               DEFAULT_TEMPERATURE_DROP_DEGC, DEFAULT_THERMAL_EXPANSION_PER_DEGC,
                               DEFAULT_ULTIMATE_STRENGTH_MPA, DEFAULT_YOUNGS_MODULUS_GPA)

__all__ = [
    "LifeSettings",
    "TrafficMix",
    "CYCLE_DEFINITIONS",
    "AMPLITUDES",
    "DAYS_PER_YEAR",
    "cycles_to_failure",
    "log10_cycles_to_failure",
    "damage",
    "cycle_stress",
    "equivalent_stress",
    "equivalent_stress_sections",
    "passage_stress",
    "life_passages",
]

CYCLE_DEFINITIONS = ("peak", "rainflow")
AMPLITUDES = ("peak", "range")
#: Calendar days per year used to turn daily traffic into years.
DAYS_PER_YEAR = 365.0


@dataclass(frozen=True)
class LifeSettings(Params):
    """S–N, Goodman and cycle-counting settings (DESIGN §5); defaults are the source's."""

    section_name = "life"

    survival_levels_pct: tuple[float, ...] = (99.0, 99.9, 99.99)
    #: intercept a of S = a − b lg N for each survival level (Table 2), MPa
    sn_a_mpa: tuple[float, ...] = (472.01, 455.46, 441.75)
    #: common slope b of the parallel P–S–N curves (Table 2), MPa per decade
    sn_b_mpa: float = param(DEFAULT_SN_B_MPA, lo=0, lo_open=True)
    #: tensile strength σ_b of U75VH rail steel
    ultimate_strength_mpa: float = param(DEFAULT_ULTIMATE_STRENGTH_MPA, lo=0, lo_open=True)
    youngs_modulus_gpa: float = param(DEFAULT_YOUNGS_MODULUS_GPA, lo=0, lo_open=True)
    thermal_expansion_per_degc: float = param(DEFAULT_THERMAL_EXPANSION_PER_DEGC, lo=0)
    #: ΔT = T₀ − T (rail below its neutral temperature → tension, positive)
    temperature_drop_degc: float = param(DEFAULT_TEMPERATURE_DROP_DEGC, lo=-100.0, hi=100.0)
    residual_stress_mpa: float = param(0.0, lo=-1000.0, hi=1000.0)
    cycle_definition: str = "peak"
    amplitude: str = "peak"
    #: load cycles per vehicle passage in the "peak" definition (one per axle)
    cycles_per_passage: float = param(4.0, lo=0, lo_open=True)
    omission_level_mpa: float = param(DEFAULT_OMISSION_LEVEL_MPA, lo=0.0)
    #: hysteresis gate of the rainflow turning-point filter
    rainflow_gate_mpa: float = param(0.0, lo=0.0)

    def _check(self) -> None:
        if self.cycle_definition not in CYCLE_DEFINITIONS:
            raise ParameterError(
                f"life.cycle_definition: unknown {self.cycle_definition!r}"
                f"{did_you_mean(self.cycle_definition, CYCLE_DEFINITIONS)}; "
                f"allowed: {', '.join(CYCLE_DEFINITIONS)}"
            )
        if self.amplitude not in AMPLITUDES:
            raise ParameterError(
                f"life.amplitude: unknown {self.amplitude!r}"
                f"{did_you_mean(self.amplitude, AMPLITUDES)}; allowed: {', '.join(AMPLITUDES)}"
            )
        for key in ("survival_levels_pct", "sn_a_mpa"):  # a string or a number is no table
            if not isinstance(getattr(self, key), (tuple, list)):
                raise ParameterError(f"life.{key}: expected a list of numbers, got "
                                     f"{getattr(self, key)!r}"[:160])
        levels = tuple(float(check_number("life.survival_levels_pct", v, 0, 100,
                                          lo_open=True, hi_open=True))
                       for v in self.survival_levels_pct)
        a = tuple(float(check_number("life.sn_a_mpa", v, 0, lo_open=True)) for v in self.sn_a_mpa)
        if len(levels) != len(a) or not levels:
            raise ParameterError(
                f"life: survival_levels_pct ({len(levels)}) and sn_a_mpa ({len(a)}) "
                "must have the same, non-zero length"
            )
        if len(set(levels)) != len(levels):
            raise ParameterError("life.survival_levels_pct: repeated level")
        object.__setattr__(self, "survival_levels_pct", levels)
        object.__setattr__(self, "sn_a_mpa", a)
        if self.mean_stress_mpa >= self.ultimate_strength_mpa:
            raise ParameterError(
                f"life: mean stress σ_t + σ_c = {self.mean_stress_mpa:g} MPa must stay below "
                f"ultimate_strength_mpa = {self.ultimate_strength_mpa:g} MPa (Goodman)"
            )

    # --- derived quantities -------------------------------------------------------------
    @property
    def thermal_stress_mpa(self) -> float:
        """σ_t = E α ΔT (MPa); 72.45 MPa with the defaults."""
        return self.youngs_modulus_gpa * 1.0e3 * self.thermal_expansion_per_degc * self.temperature_drop_degc

    @property
    def mean_stress_mpa(self) -> float:
        """σ_m = σ_t + σ_c (MPa)."""
        return self.thermal_stress_mpa + self.residual_stress_mpa

    @property
    def goodman_factor(self) -> float:
        """k = σ_b / (σ_b − σ_m): the mechanical stress is magnified by k (≥ 1 in tension)."""
        return self.ultimate_strength_mpa / (self.ultimate_strength_mpa - self.mean_stress_mpa)

    @property
    def passage_cycle_count(self) -> float:
        """Cycles counted per passage at the passage stress S: ``cycles_per_passage`` for
        the peak definition, 1 for the rainflow definition (S is then S_eq)."""
        return self.cycles_per_passage if self.cycle_definition == "peak" else 1.0

    def level_index(self, level: float) -> int:
        """Index of a survival level in the table; unknown levels → ParameterError."""
        try:
            lv = float(level)
        except (TypeError, ValueError):
            lv = math.nan
        for i, v in enumerate(self.survival_levels_pct):
            if abs(v - lv) <= 1e-9 * max(1.0, abs(v)):
                return i
        allowed = ", ".join(f"{v:g}" for v in self.survival_levels_pct)
        raise ParameterError(
            f"life: survival level {level!r} % is not in the S–N table; allowed: {allowed}"
        )

    def sn_constants(self, level: float) -> tuple[float, float]:
        """(a, b) of the S–N curve for ``level`` (MPa)."""
        return self.sn_a_mpa[self.level_index(level)], self.sn_b_mpa


# --- curve, damage -----------------------------------------------------------------------
def _stress(stress_mpa) -> np.ndarray:
    s = np.asarray(stress_mpa, dtype=np.float64)
    if np.isnan(s).any():
        raise ParameterError("life: stress contains NaN")
    return s


def log10_cycles_to_failure(stress_mpa, level: float, settings: LifeSettings | None = None) -> np.ndarray:
    """lg N of the Goodman-corrected S–N curve; +inf below the omission level.

    ``lg N = (a − k S)/b`` with ``k = σ_b/(σ_b − σ_t − σ_c)``; see :func:`cycles_to_failure`.
    """
    st = settings or LifeSettings()
    a, b = st.sn_constants(level)
    s = _stress(stress_mpa)
    k = st.goodman_factor
    with np.errstate(invalid="ignore"):
        out = (a - k * s) / b
    return np.where(s < st.omission_level_mpa, np.inf, out)


def cycles_to_failure(stress_mpa, level: float, settings: LifeSettings | None = None) -> np.ndarray:
    """Cycles to failure N at stress S for a survival level.

    Parameters
    ----------
    stress_mpa : array_like
        Cycle stress S in MPa — the cycle's peak or range per ``settings.amplitude``.
    level : float
        Survival probability in percent, one of ``settings.survival_levels_pct``.
    settings : LifeSettings, optional

    Returns
    -------
    ndarray
        ``N = 10^((a − S σ_b/(σ_b − σ_t − σ_c))/b)``; ``inf`` for S below the omission
        level; not clipped where N < 1 (beyond the curve's validity, see module notes).

    References
    ----------
    .. [1] Source study, Table 2 and its Goodman correction (DESIGN §5).
    """
    return np.power(10.0, log10_cycles_to_failure(stress_mpa, level, settings))


def damage(stress_mpa, counts, level: float, settings: LifeSettings | None = None, *, axis=-1):
    """Miner damage ``D = Σ nᵢ/Nᵢ`` of a spectrum (sum along ``axis``).

    Cycles below the omission level contribute nothing.  ``counts`` broadcasts against
    ``stress_mpa`` (e.g. 0.5 for rainflow half cycles).

    References
    ----------
    .. [1] Miner, M. A. (1945). *J. Appl. Mech.* 12, A159–A164.
    """
    st = settings or LifeSettings()
    n = np.asarray(counts, dtype=np.float64)
    if np.any(n < 0):
        raise ParameterError("life: cycle counts must be ≥ 0")
    with np.errstate(over="ignore"):
        inv = np.power(10.0, -log10_cycles_to_failure(stress_mpa, level, st))
    return np.sum(n * inv, axis=axis)


def cycle_stress(ranges_mpa, means_mpa, settings: LifeSettings | None = None) -> np.ndarray:
    """S of rainflow cycles per ``settings.amplitude``: the range, or the peak
    (mean + range/2)."""
    st = settings or LifeSettings()
    r = np.asarray(ranges_mpa, dtype=np.float64)
    if st.amplitude == "range":
        return r.copy()
    return np.asarray(means_mpa, dtype=np.float64) + 0.5 * r


def equivalent_stress(stress_mpa, counts, settings: LifeSettings | None = None, *, axis=-1):
    """Damage-equivalent stress: the S of one cycle with the same Miner damage.

    ``S_eq = (b/k) lg Σ nᵢ 10^(k Sᵢ/b)`` over the cycles at or above the omission level
    (``-inf`` when there is none).  Independent of the survival level because all levels
    share the slope b:  ``Σ nᵢ/Nᵢ = 10^(−a/b) Σ nᵢ 10^(k Sᵢ/b) = 1/N(S_eq)``.  The one
    implementation is :func:`highfidelity.track.rainflow.damage_equivalent_stress` (shared
    with the surrogate's training targets).
    """
    from highfidelity.track.rainflow import damage_equivalent_stress

    st = settings or LifeSettings()
    return damage_equivalent_stress(_stress(stress_mpa), counts, sn_b_mpa=st.sn_b_mpa,
                                    goodman_factor=st.goodman_factor,
                                    omission_level_mpa=st.omission_level_mpa, axis=axis)


def equivalent_stress_sections(cycles, settings: LifeSettings | None = None) -> np.ndarray:
    """S_eq per section from :class:`highfidelity.track.rainflow.SectionCycles` (MPa)."""
    from highfidelity.track.rainflow import damage_equivalent_stress

    st = settings or LifeSettings()
    s = cycle_stress(cycles.ranges, cycles.means, st)
    return damage_equivalent_stress(s, cycles.counts, sn_b_mpa=st.sn_b_mpa,
                                    goodman_factor=st.goodman_factor,
                                    omission_level_mpa=st.omission_level_mpa,
                                    offsets=cycles.offsets)


def passage_stress(history_mpa, settings: LifeSettings | None = None) -> np.ndarray:
    """The stress S per section that the life model counts for one passage.

    Parameters
    ----------
    history_mpa : array_like, shape (n_time, n_sections)
        Rail-bottom bending stress history of the passage.

    Returns
    -------
    ndarray, shape (n_sections,)
        ``"peak"`` definition: the passage maximum (amplitude ``"peak"``) or max − min
        (``"range"``), counted ``cycles_per_passage`` times; ``"rainflow"`` definition: the
        damage-equivalent stress of the rainflow cycles, counted once.  This is the
        quantity a surrogate must learn for the chosen settings.
    """
    st = settings or LifeSettings()
    h = _stress(history_mpa)
    if h.ndim != 2:
        raise ParameterError(f"life: expected a (n_time, n_sections) history, got shape {h.shape}")
    if st.cycle_definition == "peak":
        if st.amplitude == "peak":
            return h.max(axis=0)
        return h.max(axis=0) - h.min(axis=0)
    from highfidelity.track.rainflow import rainflow_sections

    return equivalent_stress_sections(rainflow_sections(h, gate=st.rainflow_gate_mpa), st)


def life_passages(stress_mpa, level: float, settings: LifeSettings | None = None) -> np.ndarray:
    """Life in vehicle passages for passage stress S: ``N(S) / passage_cycle_count``."""
    st = settings or LifeSettings()
    return cycles_to_failure(stress_mpa, level, st) / st.passage_cycle_count


# --- traffic -----------------------------------------------------------------------------
@dataclass(frozen=True)
class TrafficMix:
    """Daily traffic of any number of vehicle types: vehicles per day and gross tonnes per
    vehicle, per type.

    ``vehicles`` are the types' labels: a preset name or alias as given (``crh2``,
    ``passenger``) or a vehicle file's ``name``; ``definitions`` the
    :class:`highfidelity.vehicle.model.Vehicle` of each (default: the presets the labels
    name).  Two entries of the same definition are refused (give its count once).

    Life in years = life in (mix) passages / (365 · Σ vehicles per day); life in passing
    tonnage T_f = T₀ / D_T with T₀ the daily gross tonnage and D_T the daily damage.
    Every passage is assumed to draw its own operating conditions independently.
    """

    vehicles: tuple[str, ...]
    vehicles_per_day: tuple[float, ...]
    gross_tonnes: tuple[float, ...] = field(default=())
    definitions: tuple = field(default=(), compare=False)

    def __post_init__(self) -> None:
        from highfidelity.vehicle.presets import resolve_vehicle, vehicle_digest

        names = tuple(str(v) for v in self.vehicles)
        if not names or len(set(names)) != len(names):
            raise ParameterError("traffic: give each vehicle type once, at least one")
        per_day = tuple(float(check_number(f"traffic.{n}", v, 0.0))
                        for n, v in zip(names, self.vehicles_per_day, strict=True))
        if sum(per_day) <= 0:
            raise ParameterError("traffic: total vehicles per day must be > 0")
        defs = tuple(self.definitions) or tuple(resolve_vehicle(n) for n in names)
        if len(defs) != len(names):
            raise ParameterError("traffic: one vehicle definition per vehicle type")
        defs = tuple(resolve_vehicle(d) for d in defs)
        seen: dict[str, str] = {}
        for n, d in zip(names, defs):
            h = vehicle_digest(d)
            if h in seen:
                raise ParameterError(f"traffic: {seen[h]} and {n} are the same vehicle definition; "
                                     "give its vehicles per day once")
            seen[h] = n
        tonnes = tuple(self.gross_tonnes)
        if not tonnes:
            tonnes = tuple(d.total_mass_kg / 1000.0 for d in defs)
        tonnes = tuple(float(check_number(f"traffic.{n}.gross_tonnes", t, 0, lo_open=True))
                       for n, t in zip(names, tonnes, strict=True))
        object.__setattr__(self, "vehicles", names)
        object.__setattr__(self, "vehicles_per_day", per_day)
        object.__setattr__(self, "gross_tonnes", tonnes)
        object.__setattr__(self, "definitions", defs)

    @classmethod
    def from_counts(cls, per_day: Mapping[str, float], gross_tonnes: Mapping[str, float] | None = None,
                    definitions: Mapping[str, object] | None = None):
        """From ``{"crh2": 640, "c70": 750, "c70-empty": 750}`` (tonnes default to the
        vehicles'; ``definitions``: the Vehicle of a label that is not a preset)."""
        names = tuple(per_day)
        t = () if gross_tonnes is None else tuple(gross_tonnes[n] for n in names)
        d = () if definitions is None else tuple(definitions.get(n, n) for n in names)
        return cls(names, tuple(per_day[n] for n in names), t, d)

    @classmethod
    def parse(cls, text) -> "TrafficMix":
        """From ``"crh2=640,c70=750,c70-empty=750"`` (vehicles per day), or the same as a
        mapping ``{"crh2": 640, "c70": 750}`` (the Python API's form): each entry a preset,
        an alias (``passenger=640``) or a vehicle TOML file (``my/wagon.toml=300``, labelled
        by the file's ``name``)."""
        from collections.abc import Mapping

        from highfidelity.vehicle.presets import given_label, resolve_vehicle

        if isinstance(text, Mapping):
            entries = [(str(k).strip(), v, f"{k}={v}") for k, v in text.items()]
        else:
            entries = []
            for part in str(text).split(","):
                if not part.strip():
                    continue
                key, sep, value = part.rpartition("=")
                if not sep or not key.strip():
                    raise ParameterError(f"traffic: expected NAME=VEHICLES_PER_DAY, got {part.strip()!r}")
                entries.append((key.strip(), value.strip(), part.strip()))
        out: dict[str, float] = {}
        defs: dict[str, object] = {}
        for key, value, _ in entries:
            try:
                v = resolve_vehicle(key)  # unknown name → one line with a hint
            except ParameterError as exc:  # named as the traffic's entry, not "vehicle"
                msg = str(exc)
                raise ParameterError("traffic: " + (msg[len("vehicle: "):]
                                                    if msg.startswith("vehicle: ") else msg)) from None
            label = given_label(key) or v.name
            if label in out:
                raise ParameterError(f"traffic: {label} given twice")
            out[label] = check_number(f"traffic.{label}", value, 0.0)
            defs[label] = v
        if not out:
            raise ParameterError("traffic: empty traffic mix")
        return cls.from_counts(out, definitions=defs)

    def definition(self, label: str):
        """The :class:`highfidelity.vehicle.model.Vehicle` of one vehicle type."""
        return self.definitions[self.vehicles.index(label)]

    def subset(self, labels) -> "TrafficMix":
        """The traffic of some of its vehicle types (in the order given)."""
        labels = tuple(labels)
        return TrafficMix(labels, tuple(self.vehicles_per_day[self.vehicles.index(n)] for n in labels),
                          tuple(self.gross_tonnes[self.vehicles.index(n)] for n in labels),
                          tuple(self.definition(n) for n in labels))

    @property
    def total_per_day(self) -> float:
        return float(sum(self.vehicles_per_day))

    @property
    def passages_per_year(self) -> float:
        return DAYS_PER_YEAR * self.total_per_day

    @property
    def shares(self) -> dict[str, float]:
        """Fraction of all passages made by each vehicle type."""
        tot = self.total_per_day
        return {n: v / tot for n, v in zip(self.vehicles, self.vehicles_per_day)}

    @property
    def tonnes_per_day(self) -> float:
        """T₀: daily gross passing tonnage (t)."""
        return float(sum(n * t for n, t in zip(self.vehicles_per_day, self.gross_tonnes)))

    def damage_per_passage(self, damage_by_vehicle: Mapping[str, np.ndarray]) -> np.ndarray:
        """Damage per (mix) passage: Σ_v share_v · D_v."""
        self._check_vehicles(damage_by_vehicle)
        return sum(s * np.asarray(damage_by_vehicle[n], dtype=np.float64)
                   for n, s in self.shares.items())

    def life_years(self, life_passages) -> np.ndarray:
        """Years for a life in (mix) passages."""
        return np.asarray(life_passages, dtype=np.float64) / self.passages_per_year

    def life_mgt(self, life_passages) -> np.ndarray:
        """Passing gross tonnage (Mt) for a life in (mix) passages: T_f = T₀/D_T."""
        mean_t = self.tonnes_per_day / self.total_per_day
        return np.asarray(life_passages, dtype=np.float64) * mean_t / 1.0e6

    def life_years_from_damage(self, damage_by_vehicle: Mapping[str, np.ndarray]) -> np.ndarray:
        """Years from the damage per passage of each vehicle type: 1/(365 Σ n_v D_v)."""
        with np.errstate(divide="ignore"):
            return self.life_years(1.0 / self.damage_per_passage(damage_by_vehicle))

    def _check_vehicles(self, mapping: Mapping[str, object]) -> None:
        missing = [n for n in self.vehicles if n not in mapping]
        if missing:
            raise ParameterError(f"traffic: no result for vehicle(s) {', '.join(missing)}")

    def to_dict(self) -> dict:
        from highfidelity.vehicle.presets import vehicle_identity

        return {n: {"vehicles_per_day": d, "gross_tonnes": t, **vehicle_identity(v)}
                for n, d, t, v in zip(self.vehicles, self.vehicles_per_day, self.gross_tonnes,
                                      self.definitions)}

