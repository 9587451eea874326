"""Regression pins of the two nominal passages (solver 0.5.0: the IMEX step alone at 2.5e-5 s,
issue 21; the plate pad per baseplate, issue 24; profile contact, drawing geometry 07(009) with its wing-rail top, curvatures
averaged over the patch).  Solver 0.3.0's pins (plate pad per rail seat) were passenger
55.800 MPa at 1.15 m, 2.4357, 2.8 ms, 0.9832 m; freight 62.886 MPa at 1.6 m, 1.4017, 0,
0.8366 m (docs/support_stiffness.md); solver 0.4.0's (rotary inertia × 2, heel bolts
tied, 1e-4/3 s) passenger 54.96 MPa, 2.1552; freight 59.17 MPa, 1.2925; the empty C70
26.453 MPa, 2.2141, the rest as now.  Not a physics reference — the physics is checked elsewhere against
independent ones — but a guard that a change meant to be numerically neutral is.

Regenerate the pinned values with::

    frog simulate --vehicle passenger --json    # and --vehicle freight

and copy max_peak_stress_mpa, critical_section_m, peak_wheel_load_factor,
max_wheel_flight_ms and transfer_start_x_m (then regenerate the shipped datasets: a change
here is a change of solver).  Tolerances: 0.5 % on stress and load factor (numerical noise
from summation order, FMA), exact section and ±1 recording step on times and positions.
"""
import pytest

from highfidelity.vehicle.case import Case
from highfidelity.solver.runner import simulate

PINS = {
    "passenger": dict(max_peak_stress_mpa=54.988, critical_section_m=1.15,
                      peak_wheel_load_factor=2.1554, max_wheel_flight_ms=0.0,
                      transfer_start_x_m=0.9721),
    "freight": dict(max_peak_stress_mpa=59.171, critical_section_m=1.0,
                    peak_wheel_load_factor=1.2924, max_wheel_flight_ms=0.0,
                    transfer_start_x_m=0.8266),
    # the empty C70 (issue 20; frog simulate --vehicle c70-empty --json)
    # (solver 0.3.0: 27.561 MPa at 1.75 m, 2.8781, 11.3 ms, 0.8869 m)
    "c70-empty": dict(max_peak_stress_mpa=26.444, critical_section_m=2.55,
                      peak_wheel_load_factor=2.215, max_wheel_flight_ms=10.0,
                      transfer_start_x_m=0.8902),
}


@pytest.mark.parametrize("vehicle", sorted(PINS))
def test_nominal_passage_is_pinned(vehicle):
    s = simulate(Case.nominal(vehicle)).summary()
    pin = PINS[vehicle]
    assert s["max_peak_stress_mpa"] == pytest.approx(pin["max_peak_stress_mpa"], rel=5e-3)
    assert s["critical_section_m"] == pytest.approx(pin["critical_section_m"], abs=1e-6)
    assert s["peak_wheel_load_factor"] == pytest.approx(pin["peak_wheel_load_factor"], rel=5e-3)
    assert s["max_wheel_flight_ms"] == pytest.approx(pin["max_wheel_flight_ms"], abs=0.11)
    assert s["transfer_start_x_m"] == pytest.approx(pin["transfer_start_x_m"], abs=0.01)
