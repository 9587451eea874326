"""The text summary ``frog report`` prints: per vehicle alone and for the traffic mix, the
life at the first survival level at its life-critical section, with the calibrated
interval of the median (worded as ``frog life`` words it), and per vehicle the nominal
passage's peak stress at its own section, each number with the place it belongs to."""
from __future__ import annotations

from typing import Any, Mapping

__all__ = ["summary_lines", "fmt_life"]


def fmt_life(v) -> str:
    """A life as ``frog life`` writes it: three significant digits, scientific notation
    outside [1e-3, 1e5) (``1.00e+08``), ``inf`` for a life beyond the omission level."""
    if v is None:
        return "inf"
    return f"{v:.2e}" if v != 0 and not 1e-3 <= abs(v) < 1e5 else f"{v:.3g}"


def _life_line(life: Mapping[str, Any], interval: Mapping[str, Any] | None) -> str:
    """``survival 99 %: life-critical section x = 1.10 m, median life 122 years
    (calibrated 90 % surrogate interval of the median: 120 .. 124 years)`` for the first
    survival level of a report's ``life`` block."""
    lv = next(iter(life))
    d = life[lv]
    q = (d.get("life_years_quantiles") or {}).get("p50")
    text = (f"survival {lv} %: life-critical section x = {d['critical_section_m']:.2f} m, "
            f"median life {fmt_life(q)} years")
    piv = (d.get("predictive_interval_life_years") or {}).get("p50")
    interval = interval or {}
    if piv:
        level = interval.get("level")
        what = f"calibrated {100 * level:g} %" if level is not None else "calibrated"
        text += (f" ({what} surrogate interval of the median: {fmt_life(piv[0])} .. "
                 f"{fmt_life(piv[1])} years)")
    elif interval.get("note"):
        text += f" (calibrated surrogate interval: {interval['note']})"
    return text


def summary_lines(report: Mapping[str, Any]) -> list[str]:
    """The lines ``frog report`` prints about the answer (before the paths), from
    ``report.json``'s content.

    The nominal passage's peak is where that one passage bends the rail most; the
    life-critical section is where the median life over the random inputs is lowest.
    They need not be the same section (the loaded C70: 59.2 MPa at 1.00 m, life-critical
    2.70 m), so each number is printed with its own x.
    """
    lines = []
    for v, d in report["vehicles"].items():
        ps = d["passage"]
        lines.append(f"  {v} alone, {_life_line(d['life'], d.get('life_query', {}).get('predictive_interval'))}")
        lines.append(f"    nominal passage (solver): peak {ps['max_peak_stress_mpa']:.1f} MPa at "
                     f"x = {ps['critical_section_m']:.2f} m")
    mix = report.get("mix")
    if mix and len(report["vehicles"]) > 1:
        traffic = ", ".join(f"{k} {t['vehicles_per_day']:g}/day"
                            for k, t in (mix.get("traffic") or {}).items())
        lines.append(f"  traffic mix ({traffic}), "
                     f"{_life_line(mix['life'], mix.get('predictive_interval'))}")
    return lines
