"""The empty C70 (preset ``c70-empty``) in the solver: static equilibrium and its passage."""
from __future__ import annotations

import numpy as np
import pytest

from highfidelity.params import ParameterError
from highfidelity.vehicle.case import Case
from highfidelity.vehicle.model import GRAVITY_M_PER_S2, build_vehicle_model
from highfidelity.vehicle.presets import preset


@pytest.fixture(scope="module")
def solver():
    """This process's solver of the empty C70 (its contact tables shared with the other
    tests of this process)."""
    from highfidelity.runs.generate import cached_solver

    return cached_solver("c70-empty")


def test_static_wheel_loads_balance_the_empty_wagons_weight(solver):
    """Equilibrium check (reference: Newton's first law on the whole vehicle): the eight
    static wheel loads of the solver's static state sum to the total mass × g, and each is
    that over 8 (the vehicle is symmetric; the track under the two sides differs a little,
    so each wheel within 2 %)."""
    v = preset("c70-empty")
    vm = build_vehicle_model(v)
    x_ref0 = solver.settings.lead_start_m - vm.axle_x_m[0]
    _, _, P = solver._static_state(vm, x_ref0)
    total = v.total_mass_kg * GRAVITY_M_PER_S2
    assert P.sum() == pytest.approx(total, rel=1e-9)
    np.testing.assert_allclose(P, total / 8, rtol=0.02)
    assert v.static_wheel_load_n == pytest.approx(23800.0 * GRAVITY_M_PER_S2 / 8)


def test_case_carries_the_vehicle_identity(solver):
    case = Case.nominal("c70-empty")
    assert case.vehicle == "c70-empty" and case.vehicle_sha256 == solver.vehicle_sha256
    assert case.car_body_mass_kg == 16400.0 and case.speed_kmh == pytest.approx(120.0)
    with pytest.raises(ParameterError, match="is not this solver's vehicle"):
        solver.run(Case.nominal("c70"))
