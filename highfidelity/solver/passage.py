"""`Passage`: the result of one vehicle passage over the frog, and its file format.

A passage holds the rail-bottom bending stress history σ(t, section) at every output
section, the wheel–rail contact forces per wheel per rail, the peak stress per section
and its rainflow cycles (ASTM E1049-85).  Saved as one ``.npz`` (arrays) plus the JSON
metadata inside it; writes are atomic (write, then rename).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from ..kernel_cache import guard
from ..params import ParameterError, atomic_open

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = ["Passage", "PASSAGE_FORMAT", "wheel_load_20hz", "WHEEL_LOAD_CUTOFF_HZ"]

PASSAGE_FORMAT = "frog-fatigue/passage/1"

#: The low-pass cut-off at which EN 14363 assesses the vertical wheel force Q (its
#: maximum value, the 99.85 % percentile of the 20 Hz signal on a test run).
WHEEL_LOAD_CUTOFF_HZ = 20.0


#: The filter designs of this process, by sampling rate (:func:`_filter_design`).
_DESIGNS: dict[float, tuple[np.ndarray, np.ndarray]] = {}


def _filter_design(fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(sos, zi) of :func:`wheel_load_20hz`'s Butterworth low-pass at the rate ``fs``:
    ``scipy.signal.butter(2, corner, fs=fs, output="sos")`` and its ``sosfilt_zi``.

    Kept per process and in the disk cache (:func:`.table_cache.load_filter_design`,
    keyed by the exact rate and scipy's version: the very arrays scipy computed), so
    that a process which finds its rate there filters without importing scipy.signal
    (≈ 2 s: it imports scipy.stats) — the rates are few (1 / median(diff(t)) of
    t = step·Δt takes about 20 values over every passage length at the default Δt)."""
    if fs in _DESIGNS:
        return _DESIGNS[fs]
    from .table_cache import load_filter_design, store_filter_design

    design = load_filter_design(fs)
    if design is None:
        from scipy.signal import butter, sosfilt_zi

        corner = WHEEL_LOAD_CUTOFF_HZ / (math.sqrt(2.0) - 1.0) ** 0.25
        sos = butter(2, corner, btype="low", fs=fs, output="sos")
        design = (sos, sosfilt_zi(sos))
        store_filter_design(fs, design)
    if len(_DESIGNS) >= 64:
        _DESIGNS.pop(next(iter(_DESIGNS)))
    _DESIGNS[fs] = design
    return design


@njit(cache=True)
def _sosfilt(sos, x, zi):
    """y = the second-order sections ``sos`` applied to x from the state ``zi`` (changed
    in place): scipy.signal.sosfilt's direct form II transposed, its operations in its
    order (scipy/signal/_sosfilt.pyx), so the result is scipy's to the last bit."""
    y = np.empty_like(x)
    for n in range(x.size):
        x_cur = x[n]
        for s in range(sos.shape[0]):
            x_new = sos[s, 0] * x_cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        y[n] = x_cur
    return y


def wheel_load_20hz(load, time_s) -> np.ndarray:
    """A wheel-load history low-passed at 20 Hz, as EN 14363 assesses the vertical wheel
    force Q.

    Filter: a second-order Butterworth low-pass run forward and backward (scipy.signal's
    ``sosfiltfilt`` with ``padtype="constant"``, computed here by the same operations:
    :func:`_sosfilt`), its design corner raised by (√2 − 1)^(−1/4) so that
    the two passes together are −3 dB at 20 Hz — a zero-phase fourth-order response (the
    construction of SAE J211 / ISO 6487's channel-frequency-class filters).  Zero phase,
    because the assessment is offline and a causal filter would move the filtered peak
    behind the frog (a 20 Hz Butterworth delays by ≈ 10 ms, 0.5 m at 200 km/h).  The
    history is extended at both ends by its end values (the passage starts from the
    static equilibrium and ends on plain track), so the edges add no transient.
    EN 14363 states the cut-off; the order and phase are this solver's choice (the
    standard's text was not at hand): say so where the factor is compared with a limit.
    """
    x = np.asarray(load, dtype=float)
    t = np.asarray(time_s, dtype=float)
    if x.size < 16:
        return x.copy()
    fs = 1.0 / float(np.median(np.diff(t)))
    sos, zi = _filter_design(fs)
    pad = min(x.size - 1, int(round(fs / WHEEL_LOAD_CUTOFF_HZ)) * 3)
    # sosfiltfilt: constant extension, forward from the steady state of the first value,
    # backward from that of the forward pass's last, the extension cut off
    ext = np.concatenate([np.full(pad, x[0]), x, np.full(pad, x[-1])])
    y = _sosfilt(sos, ext, zi * ext[0])
    y = _sosfilt(sos, y[::-1].copy(), zi * y[-1])[::-1]
    return y[pad:-pad]  # pad ≥ 1: x has ≥ 16 samples and fs / 20 Hz ≫ 1


@dataclass(frozen=True)
class Passage:
    """One passage.  Stresses in MPa (tension at the rail bottom positive), forces in kN.

    Attributes
    ----------
    meta : case, vehicle, solver version, dt, steps, DOF, wall time, settings
    time_s : (nrec,)
    section_rail : (ns,) rail name of every output section
    section_x_m : (ns,) section positions (x from the point-rail tip)
    stress_mpa : (nrec, ns) recorded history (every ``record_every`` steps)
    peak_stress_mpa, min_stress_mpa : (ns,) extremes over *every* time step
    contact_labels : (nc,) "axle<k>-<left|right>-<rail>"
    normal_force_kn, lateral_force_kn : (nrec, nc)
    axle_x_m : (nrec, 4) axle positions
    cycles_* : rainflow cycles per section (ragged, ``cycles_offsets`` (ns+1,))
    """

    meta: dict[str, Any]
    time_s: np.ndarray
    section_rail: np.ndarray
    section_x_m: np.ndarray
    stress_mpa: np.ndarray
    peak_stress_mpa: np.ndarray
    min_stress_mpa: np.ndarray
    contact_labels: np.ndarray
    normal_force_kn: np.ndarray
    lateral_force_kn: np.ndarray
    axle_x_m: np.ndarray
    cycles_ranges_mpa: np.ndarray
    cycles_means_mpa: np.ndarray
    cycles_counts: np.ndarray
    cycles_offsets: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    # ------------------------------------------------------------------ views --
    def rail_mask(self, rail: str) -> np.ndarray:
        return self.section_rail == rail

    @property
    def point_sections_m(self) -> np.ndarray:
        return self.section_x_m[self.rail_mask("point")]

    @property
    def point_peak_stress_mpa(self) -> np.ndarray:
        return self.peak_stress_mpa[self.rail_mask("point")]

    @property
    def critical_index(self) -> int:
        """Index (among all sections) of the point-rail section with the highest peak."""
        idx = np.flatnonzero(self.rail_mask("point"))
        return int(idx[np.argmax(self.peak_stress_mpa[idx])])

    @property
    def critical_section_m(self) -> float:
        return float(self.section_x_m[self.critical_index])

    def cycles_of(self, section: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b = self.cycles_offsets[section], self.cycles_offsets[section + 1]
        return self.cycles_ranges_mpa[a:b], self.cycles_means_mpa[a:b], self.cycles_counts[a:b]

    def contact_force_kn(self, rail: str, side: str = "right") -> np.ndarray:
        """Sum over axles of the normal force on ``rail`` (nrec,), kN."""
        cols = [i for i, lab in enumerate(self.contact_labels)
                if lab.endswith(f"-{side}-{rail}")]
        return self.normal_force_kn[:, cols].sum(axis=1) if cols else np.zeros(self.time_s.size)

    def summary(self) -> dict[str, Any]:
        """The JSON answer of ``frog simulate``."""
        m = self.meta
        point = self.rail_mask("point")
        return {
            "vehicle": m["case"]["vehicle"],
            # passages saved before vehicles were data carry no digest
            "vehicle_sha256": m["case"].get("vehicle_sha256"),
            "speed_kmh": m["case"]["speed_kmh"],
            "inputs": {k: v for k, v in m["case"].items() if k not in ("vehicle", "vehicle_sha256")},
            "sections_m": self.section_x_m[point].round(4).tolist(),
            "peak_stress_mpa": self.peak_stress_mpa[point].round(3).tolist(),
            "critical_section_m": self.critical_section_m,
            "max_peak_stress_mpa": float(self.peak_stress_mpa[self.critical_index]),
            **self.diagnostics(),
            "contact_model": m.get("settings", {}).get("contact_model", "cone"),
            "solver_configuration": m.get("configuration", "reference"),
            "dofs": m["dofs"],
            "steps": m["steps"],
            "dt_s": m["dt_s"],
            "wall_s": m["wall_s"],
            "solver_version": m["solver_version"],
        }

    def diagnostics(self) -> dict[str, float | None]:
        """What an engineer checks first (issue 11): the longest wheel flight (ms), the
        peak wheel-load factor (largest load on a frog-side rail ÷ the static wheel load
        of the static equilibrium, mean of the 8 wheels), the same for the wheel load as
        assessments read it (``peak_wheel_load_20hz_factor``: each frog-side wheel's load
        Q, summed over the rails it touches, low-passed at 20 Hz, :func:`wheel_load_20hz`;
        issue 21) and where the point rail starts to carry the leading frog-side wheel
        (first x where its point-rail load exceeds 5 % of the static wheel load; None if
        it never does)."""
        labels = [str(v) for v in self.contact_labels]
        static_kn = float(np.mean(self.meta["static_wheel_loads_kn"]))
        frog = [i for i, lab in enumerate(labels) if "-right-" in lab]
        peak = float(self.normal_force_kn[:, frog].max()) if frog else 0.0
        q20 = 0.0
        for axle in sorted({lab.split("-")[0] for lab in labels}):
            cols = [i for i in frog if labels[i].startswith(axle + "-")]
            if cols:
                q = np.asarray(self.normal_force_kn[:, cols], dtype=float).sum(axis=1)
                q20 = max(q20, float(wheel_load_20hz(q, self.time_s).max()))
        start = None
        if "axle1-right-point" in labels:
            n = self.normal_force_kn[:, labels.index("axle1-right-point")]
            hit = np.flatnonzero(n > 0.05 * static_kn)
            if hit.size:
                start = round(float(self.axle_x_m[hit[0], 0]), 4)
        return {
            "max_wheel_flight_ms": float(self.meta.get("max_wheel_flight_ms", 0.0)),
            "peak_wheel_load_factor": round(peak / static_kn, 4),
            "peak_wheel_load_20hz_factor": round(q20 / static_kn, 4),
            "transfer_start_x_m": start,
        }

    # ------------------------------------------------------------------- I/O --
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        arrays = {
            "time_s": self.time_s,
            "section_rail": self.section_rail.astype("U16"),
            "section_x_m": self.section_x_m,
            "stress_mpa": self.stress_mpa.astype(np.float32),
            "peak_stress_mpa": self.peak_stress_mpa,
            "min_stress_mpa": self.min_stress_mpa,
            "contact_labels": self.contact_labels.astype("U32"),
            "normal_force_kn": self.normal_force_kn.astype(np.float32),
            "lateral_force_kn": self.lateral_force_kn.astype(np.float32),
            "axle_x_m": self.axle_x_m,
            "cycles_ranges_mpa": self.cycles_ranges_mpa,
            "cycles_means_mpa": self.cycles_means_mpa,
            "cycles_counts": self.cycles_counts,
            "cycles_offsets": self.cycles_offsets,
        }
        for k, v in self.extra.items():
            arrays["extra_" + k] = v
        meta = dict(self.meta, format=PASSAGE_FORMAT)
        arrays["meta_json"] = np.array(json.dumps(meta))
        # a hidden temporary in the same directory, then an atomic rename
        with atomic_open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Passage":
        path = Path(path)
        try:
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise ParameterError(f"{path}: file not found") from None
        except Exception as exc:  # zip/npy decoding errors
            raise ParameterError(f"{path}: not a readable passage file ({type(exc).__name__})") from None
        try:
            meta = json.loads(str(data.pop("meta_json")))
        except (KeyError, ValueError):
            raise ParameterError(f"{path}: passage metadata missing or corrupt") from None
        if meta.get("format") != PASSAGE_FORMAT:
            raise ParameterError(f"{path}: unsupported passage format {meta.get('format')!r}, "
                                 f"expected {PASSAGE_FORMAT!r}")
        extra = {k[6:]: data.pop(k) for k in list(data) if k.startswith("extra_")}
        try:
            return cls(meta=meta, extra=extra, **data)
        except TypeError as exc:
            raise ParameterError(f"{path}: passage file incomplete ({exc})") from None
