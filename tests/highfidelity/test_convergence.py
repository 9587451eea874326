"""Convergence of the peak point-rail stress in time step and mesh on the full frog case.

Reference: self-convergence — halving Δt, and halving the element length (8 instead of
4 elements per sleeper span, with the time step the finer mesh's stability limit
demands), must change the peak rail-bottom stress at the critical section by less than
the stated tolerances.  Measured on the nominal cases (see the issue-3 note):

=========  =====================  ==========  =====================
vehicle    peak MPa (x)           Δt/2        8 elements per span
=========  =====================  ==========  =====================
passenger  72.03 (0.75 m)         +0.01 %     −1.6 %
freight    78.36 (0.45 m)         0.00 %      −0.2 %
=========  =====================  ==========  =====================

The finer mesh also samples the stress envelope between the coarse nodes, where the
wheel lands on the point rail: its maximum over all sections is up to 4.5 % above the
coarse mesh's (freight: 81.9 MPa at 0.375 m).  Outputs are defined at the 0.15 m nodes.
"""
import numpy as np
import pytest

from highfidelity.vehicle.case import Case
from highfidelity.solver.runner import Solver, SolverSettings
from highfidelity.geometry.turnout import Turnout

DT_TOL = 0.005
MESH_TOL = 0.03


def peak_at(passage, x):
    sel = np.flatnonzero((passage.section_rail == "point") & np.isclose(passage.section_x_m, x))
    return float(passage.peak_stress_mpa[sel[0]])


def check(vehicle):
    case = Case.nominal(vehicle)
    base = Solver(vehicle).run(case)
    x = base.critical_section_m
    sigma = peak_at(base, x)
    half = Solver(vehicle, settings=SolverSettings(dt_s=0.5 * Solver(vehicle).dt_s)).run(case)
    fine = Solver(vehicle, Turnout.default().replace(elements_per_span=8)).run(case)
    assert abs(peak_at(half, x) / sigma - 1) < DT_TOL
    assert abs(peak_at(fine, x) / sigma - 1) < MESH_TOL
    # the critical section stays within one coarse element
    assert abs(fine.critical_section_m - x) <= 0.15 + 1e-9


@pytest.mark.slow  # minutes on two cores: the slow tier (make test-slow) keeps it
def test_convergence_passenger():
    check("passenger")


@pytest.mark.slow
def test_convergence_freight():
    check("freight")
