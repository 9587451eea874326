"""The 42-DOF vehicle model: parameter sets, invariances and a natural frequency."""
import numpy as np
import pytest

from highfidelity.vehicle.case import Case, nominal_inputs
from highfidelity.params import ParameterError
from highfidelity.vehicle.model import N_DOF, Vehicle, build_vehicle_model, vehicle_by_name


@pytest.mark.parametrize("name", ["passenger", "freight"])
def test_toml_round_trip(name, tmp_path):
    v = vehicle_by_name(name)
    assert Vehicle.from_toml(v.to_toml(tmp_path / "v.toml")) == v


def test_published_numbers():
    """DESIGN §3.1: CRH2 ≤ 14 t axle load; C70 23 t axle load (≈ 94 t gross)."""
    crh2, c70 = Vehicle.crh2_motor_car(), Vehicle.c70_loaded()
    assert crh2.total_mass_kg / 4 <= 14000
    assert c70.total_mass_kg == pytest.approx(94000, rel=1e-9)
    assert c70.total_mass_kg / 4 == pytest.approx(23500, rel=0.03)


@pytest.mark.parametrize("name", ["passenger", "freight"])
def test_suspension_has_exactly_the_rigid_body_modes(name):
    """Reference: a free vehicle's suspension stores no energy under rigid motion of the
    whole vehicle — 3 translations and 3 small rotations about the car body centre
    (u_b = u + θ × r_b for every body b) are in K's null space; K is symmetric PSD."""
    m = build_vehicle_model(vehicle_by_name(name))
    assert np.allclose(m.K, m.K.T)
    modes = []
    for k in range(6):
        q = np.zeros(N_DOF)
        for b in range(7):
            r = np.array([m.cg_x_m[b], 0.0, m.cg_z_m[b]])
            e = np.zeros(3)
            if k < 3:
                q[6 * b + k] = 1.0
            else:
                e[k - 3] = 1.0
                q[6 * b:6 * b + 3] = np.cross(e, r)
                q[6 * b + k] = 1.0
        modes.append(q)
    scale = np.abs(m.K).max()
    for q in modes:
        assert np.abs(m.K @ q).max() < 1e-9 * scale
    w = np.linalg.eigvalsh(m.K)
    assert w.min() > -1e-9 * scale
    # also free without wheel–rail contact: the 4 wheelset spins (pitch), and each bogie
    # with its wheelsets pitching about the line of its two secondary springs (both lie
    # at the bogie centre): 6 + 4 + 2 zero modes, all others stiff
    assert np.sum(w < 1e-9 * scale) == 12
    assert np.sort(w)[12] > 1e3


def test_car_body_bounce_frequency():
    """Reference: with the wheelsets held, the car-body bounce frequency of the two-stage
    suspension is ≈ √(k_eq/M_c)/2π with k_eq the primary (8 boxes) and secondary (4 sides)
    in series — exact if the bogie mass were zero; the bogies' 3 % of the mass make it
    a few % lower."""
    v = Vehicle.crh2_motor_car()
    m = build_vehicle_model(v)
    free = np.arange(18)  # car body and bogies
    K = m.K[np.ix_(free, free)]
    M = np.diag(m.mass[free])
    w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
    f = np.sqrt(np.sort(w2[w2 > 1e-6])) / (2 * np.pi)
    kp, ks = 8 * v.primary_vertical_stiffness_n_per_m, 4 * v.secondary_vertical_stiffness_n_per_m
    k_eq = kp * ks / (kp + ks)
    f_ref = np.sqrt(k_eq / v.car_body_mass_kg) / (2 * np.pi)
    assert np.min(np.abs(f - f_ref)) / f_ref < 0.05


def test_case_applies_inputs_to_vehicle():
    c = Case.nominal("freight", car_body_mass_kg=43300.0, primary_vertical_stiffness_mn_per_m=50.0)
    v = c.vehicle_params()
    base = Vehicle.c70_loaded()
    assert v.car_body_mass_kg == 43300.0
    assert v.primary_vertical_stiffness_n_per_m == 50e6
    assert v.car_body_pitch_inertia_kg_m2 == pytest.approx(base.car_body_pitch_inertia_kg_m2 / 2)
    assert nominal_inputs("passenger")["speed_kmh"] == pytest.approx(200.0)


@pytest.mark.parametrize("kwargs,fragment", [
    ({"speed_kmh": -10.0}, "speed_kmh: -10 is out of range"),
    ({"speed_kmh": float("nan")}, "speed_kmh: expected a finite number"),
    ({"friction_coefficient": 2.0}, "friction_coefficient: 2 is out of range"),
    ({"primary_vertical_stiffness_mn_per_m": -1.0}, "primary_vertical_stiffness_mn_per_m"),
    ({"sped_kmh": 100.0}, "did you mean 'speed_kmh'"),
])
def test_bad_case_inputs(kwargs, fragment):
    with pytest.raises(ParameterError) as exc:
        Case.nominal("passenger", **kwargs)
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_unknown_vehicle():
    with pytest.raises(ParameterError, match="did you mean 'freight'"):
        Case.nominal("freigth")
