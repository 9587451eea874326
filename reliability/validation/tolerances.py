"""What the surrogate must meet against the solver, and the constants the spot checks
share (definitions: :mod:`reliability.validate`)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from highfidelity.params import Params, param

__all__ = ["Tolerances", "VALIDATION_FORMAT", "TAIL_SIGMA", "STRESS_FLOOR_MPA",
           "DEFAULT_SPOT_CHECKS", "DEFAULT_OUT", "RUNS_DIR", "VALIDATION_FILE"]

VALIDATION_FORMAT = "frog-fatigue/validation/1"
#: Tail cases put one input at ± this many standard deviations.
TAIL_SIGMA = 3.0
#: Floor of the normalising stress of the relative error (a case that hardly loads the
#: rail must not turn round-off into a large relative error).
STRESS_FLOOR_MPA = 1.0
#: Spot checks per vehicle of ``frog validate`` (≈ 2 s of solver time each).
DEFAULT_SPOT_CHECKS = 8
DEFAULT_OUT = Path("out") / "validate"
RUNS_DIR = "runs"
VALIDATION_FILE = "validation.json"


@dataclass(frozen=True)
class Tolerances(Params):
    """What the surrogate must meet against the solver (fractions, decades).

    Defaults and why (DESIGN §6: "whose life answers are spot-checked against the solver"):

    * ``stress_rel_error_p95 = 0.03`` — typical error ≤ 3 % of the case's peak stress:
      2–3 MPa at the 70–80 MPa nominal peaks, 0.05 decades of life; the trained
      surrogates' held-out errors are about 1 % (RMSE 0.7–1.2 MPa).
    * ``stress_rel_error_max = 0.10`` — worst section of the worst case ≤ 10 % of the
      case's peak.  Through ``|Δ lg N| = (k/b) ΔS`` (k/b = 0.0222 per MPa) this keeps the
      life error of *every* section within the life tolerance below for peaks up to
      0.25/(0.0222 · 0.10) ≈ 113 MPa, the top of the freight tail.
    * ``life_log10_error_max = 0.25`` — the critical-section life within a factor
      10^0.25 = 1.8.  The 99 % and 99.99 % P–S–N curves lie (472.01 − 441.75)/48.08 =
      0.63 decades apart: a surrogate passing this cannot move an answer by as much as
      half of that spread.
    * ``coverage_min = 0`` — coverage is reported, not required (see the module notes of
      :mod:`reliability.validate`): at 0 it is no check at all (not in ``checks``, printed
      as information); a value above 0 makes the members' min–max coverage at the critical
      section a criterion of the verdict (``checks["coverage"]``, rule ``>=``).
    """

    section_name = "tolerances"

    stress_rel_error_p95: float = param(0.03, lo=0.0, lo_open=True)
    stress_rel_error_max: float = param(0.10, lo=0.0, lo_open=True)
    life_log10_error_max: float = param(0.25, lo=0.0, lo_open=True)
    coverage_min: float = param(0.0, lo=0.0, hi=1.0)
