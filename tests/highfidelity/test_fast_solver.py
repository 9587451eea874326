"""The fast configuration against the reference configuration (issue 21).

Reference: the solver's reference configuration, ``SolverSettings.reference()`` —
solver 0.3.0's numerics (Zhai's explicit method on the whole model at Δt = 1e-5 s, a
third of its stability limit, every section's peak over every step, FASTSIM every 1e-4 s),
converged in Δt (halving it moves the nominal passages' peaks by < 0.01 %,
test_convergence.py).  The fast default (solver 0.5.0) integrates the same model by the
implicit–explicit track step at 2.5e-5 s (highfidelity/solver/numerics.py); it must
reproduce the reference's outputs
on the same case within the accuracy goal of issue 21
(:data:`highfidelity.solver.accuracy.ACCURACY_GOAL`): critical-section peak 0.5 %, every
point-rail section's peak 1 % of the passage's highest, peak wheel-load factor 1 %, wheel
flight 0.2 ms, the critical section's rainflow damage-equivalent stress 1 %.  Both
configurations run on ``Turnout.default()`` (whatever support the default turnout has).

Default tier: the two nominal passages.  Slow tier: the other regression passages of
tools/passage_regression.py (the conical-tread comparison passage included: solver
0.4.0's fast configuration missed the goal there, and on three random cases, by its
doubled rotary inertia and the ripples it counted) and 32 random cases per
vehicle, a Latin hypercube (seed 21) over ±3 σ of every input, so that each input reaches
its ±3 σ tails.
"""
import pytest

from highfidelity.geometry.turnout import Turnout
from highfidelity.runs.design import make_design
from highfidelity.solver.accuracy import ACCURACY_GOAL, passage_deviation, within_goal
from highfidelity.solver.runner import SimulationError, SolverSettings, simulate
from highfidelity.vehicle.case import Case
from highfidelity.inputs import INPUT_NAMES

#: The random cases of the slow tier: seed, count, reach (σ) of the design.
RANDOM_SEED, RANDOM_N, RANDOM_SIGMA = 21, 32, 3.0


def random_cases(vehicle: str) -> list[Case]:
    """32 cases over ±3 σ of every input (LHS, seed 21): the design's normal has 3 σ
    (its density at ±3 σ is 61 % of the centre's), one point per input in each of 32
    equally likely strata, the outermost two within 0.25 σ of −3 σ and +3 σ."""
    df = make_design(vehicle, RANDOM_N, method="lhs", seed=RANDOM_SEED, sigma=RANDOM_SIGMA,
                     spread=RANDOM_SIGMA, include_nominal=False)
    return [Case.nominal(vehicle, **{n: float(row[n]) for n in INPUT_NAMES})
            for _, row in df.iterrows()]


def deviation(case: Case, **settings) -> dict:
    """The accuracy metrics of the fast passage against the reference's; a case the
    reference reports as invalid (SimulationError) must be invalid in the fast one too
    (then ``{}``)."""
    turnout = Turnout.default()
    try:
        ref = simulate(case, turnout, SolverSettings.reference(**settings))
    except SimulationError:
        with pytest.raises(SimulationError):
            simulate(case, turnout, SolverSettings(**settings))
        return {}
    fast = simulate(case, turnout, SolverSettings(**settings))
    return passage_deviation(fast, ref)


def assert_within_goal(dev: dict, what: str) -> None:
    ok = within_goal(dev) if dev else {}
    bad = {k: round(dev[k], 5) for k, good in ok.items() if not good}
    assert not bad, f"{what}: outside the accuracy goal {ACCURACY_GOAL}: {bad}"


@pytest.mark.parametrize("vehicle", ["passenger", "freight"])
def test_nominal_passage_matches_the_reference(vehicle):
    """Reference: the reference configuration on the same nominal case (module
    docstring)."""
    assert_within_goal(deviation(Case.nominal(vehicle)), f"{vehicle} nominal")


REGRESSION_CASES = {
    "freight_100_mass": (Case.nominal("freight", speed_kmh=100, car_body_mass_kg=60000), {}),
    "passenger_cone": (Case.nominal("passenger"), {"contact_model": "cone"}),
    "passenger_mu": (Case.nominal("passenger", friction_coefficient=0.25, speed_kmh=180), {}),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["freight_100_mass", "passenger_mu"])
def test_regression_passages_match_the_reference(name):
    """Reference: the reference configuration on the other profile-contact regression
    passages (the two nominal ones are in the default tier)."""
    case, settings = REGRESSION_CASES[name]
    assert_within_goal(deviation(case, **settings), name)


@pytest.mark.slow
def test_cone_passage_matches_the_reference():
    """Reference: the reference configuration with the conical-tread contact model in both
    configurations: the nominal passenger's 7 ms flight and its landing at 4.4 × the
    static wheel load (solver 0.4.0's fast configuration moved the tip's small peaks there
    by 1.4–2.0 % of the highest: a documented exception, now gone)."""
    case, settings = REGRESSION_CASES["passenger_cone"]
    assert_within_goal(deviation(case, **settings), "passenger_cone")


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", ["passenger", "freight"])
def test_random_cases_match_the_reference(vehicle):
    """Reference: the reference configuration on 32 random cases reaching ±3 σ of every
    input (module docstring); every case must meet the goal."""
    failures = []
    for i, case in enumerate(random_cases(vehicle)):
        dev = deviation(case)
        if dev and not all(within_goal(dev).values()):
            failures.append((i, {k: round(v, 5) for k, v in dev.items()}))
    assert not failures, f"{vehicle}: {len(failures)} of {RANDOM_N} cases outside the goal: {failures}"


def test_goal_is_met_at_its_limit_despite_binary_round_off():
    """Reference: the goal's wording, "within 0.2 ms" (≤).  The flight is a whole number of
    0.1 ms record intervals; 0.8 − 0.6 ms is 0.20000000000000007 in floating point and
    meets the goal, 0.3 ms does not (passenger_random_23: reference 0.8 ms)."""
    dev = {k: 0.0 for k in ACCURACY_GOAL}
    assert within_goal({**dev, "flight_ms_abs": abs(0.8 - 0.6)})["flight_ms_abs"]
    assert not within_goal({**dev, "flight_ms_abs": abs(0.9 - 0.6)})["flight_ms_abs"]
    assert not within_goal({**dev, "critical_peak_rel": 0.0051})["critical_peak_rel"]
