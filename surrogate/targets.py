"""What the surrogate learns, per output section, from a solver dataset.

Two targets per section (all sections at once, in the dataset's ``sections_m`` order):

``peak_stress_mpa``
    The section's peak rail-bottom bending stress of the passage — the source study's
    load cycle (DESIGN §5, ``cycle_definition = "peak"``), straight from the dataset.
``equivalent_stress_mpa``
    The damage-equivalent stress of the section's rainflow cycles (the life model's
    ``cycle_definition = "rainflow"``): ``S_eq = (b/k) lg Σ nᵢ 10^(k Sᵢ/b)`` over the cycles
    with ``Sᵢ ≥`` the omission level, ``Sᵢ`` the cycle's peak (mean + range/2) or its range,
    b the S–N slope and k the Goodman factor — computed by
    :func:`highfidelity.track.rainflow.damage_equivalent_stress`, the same function the life
    model uses.  Because S_eq depends on (b, k, amplitude, omission level), those values
    are part of the model: :class:`TargetSettings` is saved in the model's metadata and the
    reliability layer must check it against its own life settings.

Where a section has no cycle at or above the omission level, S_eq is −inf (no damage).  A
network cannot learn −inf, so the target is **floored at the omission level** (stated in
the metadata as ``equivalent_floor_mpa``).  The floor is continuous with the data (S_eq of
any damaging spectrum is ≥ its largest cycle ≥ the omission level) and does a negligible
damage: one cycle at 10 MPa on the 99 % curve lives 10^9.6 cycles.  A consumer that wants
exact zero damage treats ``S_eq ≤ equivalent_floor_mpa`` as no damage; ``frog predict``
marks such sections (``no_damaging_cycle``, :func:`surrogate.prediction.no_damaging_cycle`:
also where the predicted peak is below the omission level, amplitude "peak") and shows
their S_eq as —, since the network's answer there scatters about the floor.

The default life parameters repeat DESIGN §5 (the surrogate may not import
:mod:`reliability`): b = 48.08 MPa, σ_b = 1180 MPa, σ_t = E α ΔT = 210 GPa · 11.5e-6/°C ·
30 °C = 72.45 MPa, σ_c = 0 → k = 1180/(1180 − 72.45); amplitude "peak"; omission level
10 MPa.  They equal :class:`reliability.sn.LifeSettings`' defaults (a test there can check).

References
----------
.. [1] Source study, Table 2 (S–N of 60 kg/m rail), Goodman correction (DESIGN §5).
.. [2] ASTM E1049-85 (2017), §5.4.4 rainflow counting.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from highfidelity.params import ParameterError, check_number, did_you_mean

__all__ = [
    "TARGET_NAMES",
    "AMPLITUDES",
    "TargetSettings",
    "DEFAULT_SN_B_MPA",
    "DEFAULT_GOODMAN_FACTOR",
    "DEFAULT_OMISSION_LEVEL_MPA",
    "DEFAULT_ULTIMATE_STRENGTH_MPA",
    "DEFAULT_YOUNGS_MODULUS_GPA",
    "DEFAULT_THERMAL_EXPANSION_PER_DEGC",
    "DEFAULT_TEMPERATURE_DROP_DEGC",
    "equivalent_stress_targets",
    "build_targets",
]

#: The per-section quantities the surrogate predicts, in output order.
TARGET_NAMES = ("peak_stress_mpa", "equivalent_stress_mpa")
AMPLITUDES = ("peak", "range")

#: DESIGN §5 (source Table 2): common slope of the P–S–N curves.  The life parameters' one
#: copy: :class:`reliability.sn.LifeSettings` takes its defaults from here (the surrogate
#: may not import :mod:`reliability`).
DEFAULT_SN_B_MPA = 48.08
#: DESIGN §5: tensile strength σ_b of U75VH rail steel, MPa.
DEFAULT_ULTIMATE_STRENGTH_MPA = 1180.0
#: DESIGN §5: E (GPa), α (1/°C) and the temperature drop ΔT (°C) of the thermal stress E α ΔT.
DEFAULT_YOUNGS_MODULUS_GPA = 210.0
DEFAULT_THERMAL_EXPANSION_PER_DEGC = 11.5e-6
DEFAULT_TEMPERATURE_DROP_DEGC = 30.0
#: DESIGN §5: σ_b/(σ_b − σ_t − σ_c), σ_b = 1180 MPa, σ_t = 210e3 · 11.5e-6 · 30 MPa, σ_c = 0.
DEFAULT_GOODMAN_FACTOR = DEFAULT_ULTIMATE_STRENGTH_MPA / (
    DEFAULT_ULTIMATE_STRENGTH_MPA - DEFAULT_YOUNGS_MODULUS_GPA * 1e3
    * DEFAULT_THERMAL_EXPANSION_PER_DEGC * DEFAULT_TEMPERATURE_DROP_DEGC)
#: DESIGN §5 *(estimate)*, as ``reliability.sn.LifeSettings.omission_level_mpa``.
DEFAULT_OMISSION_LEVEL_MPA = 10.0


@dataclass(frozen=True)
class TargetSettings:
    """Life parameters the equivalent-stress target is computed with.

    sn_b_mpa : S–N slope b (MPa per decade)
    goodman_factor : k = σ_b/(σ_b − σ_t − σ_c) (–)
    amplitude : "peak" (cycle mean + range/2) or "range"
    omission_level_mpa : cycles with S below it are dropped
    """

    sn_b_mpa: float = DEFAULT_SN_B_MPA
    goodman_factor: float = DEFAULT_GOODMAN_FACTOR
    amplitude: str = "peak"
    omission_level_mpa: float = DEFAULT_OMISSION_LEVEL_MPA

    def __post_init__(self) -> None:
        object.__setattr__(self, "sn_b_mpa",
                           check_number("targets.sn_b_mpa", self.sn_b_mpa, 0.0, lo_open=True))
        object.__setattr__(self, "goodman_factor",
                           check_number("targets.goodman_factor", self.goodman_factor, 0.0,
                                        lo_open=True))
        object.__setattr__(self, "omission_level_mpa",
                           check_number("targets.omission_level_mpa", self.omission_level_mpa, 0.0))
        if self.amplitude not in AMPLITUDES:
            raise ParameterError(f"targets.amplitude: unknown {self.amplitude!r}"
                                 f"{did_you_mean(str(self.amplitude), AMPLITUDES)}; "
                                 f"allowed: {', '.join(AMPLITUDES)}")

    @property
    def equivalent_floor_mpa(self) -> float:
        """The value S_eq is floored at where no cycle reaches the omission level."""
        return self.omission_level_mpa

    def to_dict(self) -> dict:
        d = asdict(self)
        d["equivalent_floor_mpa"] = self.equivalent_floor_mpa
        d["rainflow"] = "ASTM E1049-85 of the recorded history, as stored in the dataset"
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TargetSettings":
        return cls(**{k: d[k] for k in ("sn_b_mpa", "goodman_factor", "amplitude",
                                        "omission_level_mpa")})

    def matches(self, *, sn_b_mpa: float, goodman_factor: float, amplitude: str,
                omission_level_mpa: float, rtol: float = 1e-9) -> bool:
        """Whether life settings with these values would give the same S_eq."""
        return (amplitude == self.amplitude
                and np.isclose(sn_b_mpa, self.sn_b_mpa, rtol=rtol, atol=0.0)
                and np.isclose(goodman_factor, self.goodman_factor, rtol=rtol, atol=0.0)
                and np.isclose(omission_level_mpa, self.omission_level_mpa, rtol=rtol, atol=1e-12))


def equivalent_stress_targets(cycles, settings: TargetSettings | None = None) -> np.ndarray:
    """S_eq (MPa) per case and section from a dataset's rainflow cycles, floored.

    Parameters
    ----------
    cycles : list
        Per case, per section ``(ranges, means, counts)`` arrays (MPa), as
        :attr:`highfidelity.runs.dataset.Dataset.cycles`.
    settings : TargetSettings, optional

    Returns
    -------
    ndarray, shape (n_cases, n_sections)
    """
    from highfidelity.track.rainflow import damage_equivalent_stress  # numba: only when training

    st = settings or TargetSettings()
    n = len(cycles)
    ns = len(cycles[0]) if n else 0
    out = np.empty((n, ns))
    for i, case in enumerate(cycles):
        if len(case) != ns:
            raise ParameterError(f"dataset: case {i} has cycles for {len(case)} sections, "
                                 f"expected {ns}")
        sizes = [c[0].size for c in case]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        r = np.concatenate([c[0] for c in case]) if sizes else np.zeros(0)
        m = np.concatenate([c[1] for c in case]) if sizes else np.zeros(0)
        cnt = np.concatenate([c[2] for c in case]) if sizes else np.zeros(0)
        s = r if st.amplitude == "range" else m + 0.5 * r
        out[i] = damage_equivalent_stress(s, cnt, sn_b_mpa=st.sn_b_mpa,
                                          goodman_factor=st.goodman_factor,
                                          omission_level_mpa=st.omission_level_mpa,
                                          offsets=offsets)
    return np.maximum(out, st.equivalent_floor_mpa)


def build_targets(dataset, settings: TargetSettings | None = None) -> np.ndarray:
    """The (n_cases, 2 · n_sections) target matrix: peak stress of every section, then
    S_eq of every section (MPa), in :data:`TARGET_NAMES` order."""
    ns = dataset.sections_m.size
    if len(dataset.cycles) != len(dataset):
        raise ParameterError(f"dataset {dataset.path}: {len(dataset.cycles)} cycle lists for "
                             f"{len(dataset)} cases")
    eq = equivalent_stress_targets(dataset.cycles, settings)
    if eq.shape != (len(dataset), ns):
        raise ParameterError(f"dataset {dataset.path}: rainflow cycles for {eq.shape[1]} "
                             f"sections, manifest lists {ns}")
    return np.hstack([dataset.peak_stress_mpa, eq])
