"""Assembled track model: structure of the matrices, mass conservation, the variable point
rail, static equilibrium, and ends that neither distort statics nor reflect waves."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from highfidelity.params import ParameterError
from highfidelity.geometry.point_rail import PointRailGeometry
from highfidelity.geometry.sections import chn60
from highfidelity.track.assembly import build_track, hetenyi_end_stiffness, support_stiffness_per_m
from highfidelity.track.model import gravity_force, load_vector, static_solve
from highfidelity.geometry.turnout import Turnout


@pytest.fixture(scope="module")
def track():
    return build_track(Turnout.default())


def test_size(track):
    """Narrow band for the explicit mat-vec (the build time, budget 2 s, is measured by
    benchmarks/components.py)."""
    tr = track
    assert tr.bandwidth() <= 40
    assert tr.K.nnz < 8 * tr.ndof


def test_dofs_numbered_once_and_matrices_symmetric(track):
    """Every DOF index belongs to exactly one rail node DOF or baseplate DOF; K, M, C are
    symmetric; K is positive definite (smallest eigenvalue > 0: no mechanism)."""
    rail_dofs = np.concatenate([np.concatenate([r.dof_w, r.dof_theta, r.dof_v, r.dof_psi]) for r in track.rails])
    assert np.unique(rail_dofs).size == rail_dofs.size
    assert rail_dofs.size + track.n_baseplate_dofs == track.ndof
    for m in (track.K, track.M, track.C):
        assert abs(m - m.T).max() <= 1e-9 * abs(m).max()
    lam = spla.eigsh(track.K, k=1, sigma=0, which="LM", return_eigenvectors=False)[0]
    assert lam > 0
    assert np.all(track.mass_lumped > 0)


def test_rails_layout(track):
    """Rails, extents, 4 elements per 0.6 m span, and the point rail starting at x = 0."""
    assert track.rail_names == ("plain", "wing", "point", "wing_far")
    for r in track.rails:
        np.testing.assert_allclose(r.elem_length_m, 0.15)
    assert track.rail("point").node_x_m[0] == pytest.approx(0.0)
    assert track.rail("plain").node_x_m[0] == pytest.approx(-32.4)
    assert track.rail("wing").node_x_m[-1] == pytest.approx(6.6)
    with pytest.raises(ParameterError, match="did you mean 'point'"):
        track.rail("piont")
    e, xi = track.locate("point", 1.0)
    assert track.rail("point").node_x_m[e] + xi * 0.15 == pytest.approx(1.0)


def test_rigid_translation_mass(track):
    """A rigid vertical translation of every rail and baseplate carries the total mass
    ρ Σ(A·L) of the rails plus the baseplates (independent sum from the mesh data);
    the lumped mass and the gravity vectors give the same total."""
    t = track.turnout
    rails = sum(t.density_kg_m3 * np.sum(r.elem_area_m2 * r.elem_length_m) for r in track.rails)
    ez = np.zeros(track.ndof)
    ez[track.vertical_dofs] = 1.0
    total = ez @ (track.M @ ez)
    plates = total - rails
    # baseplate steel: single ones 0.45 m long, shared ones overhang + rail spacing + overhang
    n_sleepers = track.sleeper_x_m.size
    assert plates > n_sleepers * t.density_kg_m3 * t.baseplate_width_m * t.baseplate_thickness_m * 0.45 * 2 * 0.99
    assert np.sum(track.mass_lumped[track.vertical_dofs]) == pytest.approx(total, rel=1e-12)
    assert gravity_force(track).sum() == pytest.approx(total * 9.81, rel=1e-12)
    assert gravity_force(track, consistent=False).sum() == pytest.approx(total * 9.81, rel=1e-12)


def test_point_rail_sections_follow_geometry(track):
    """The point rail's element properties are the geometry file's section at each element
    mid-point (full CHN60 behind the transition); other rails are full CHN60."""
    g = PointRailGeometry.from_file()
    p = track.rail("point")
    mid = 0.5 * (p.node_x_m[:-1] + p.node_x_m[1:])
    inside = mid < g.transition_length_m
    s = g.sections_along(mid[inside])
    np.testing.assert_allclose(p.elem_i_vertical_m4[inside], s["i_vertical_m4"], rtol=1e-12)
    np.testing.assert_allclose(p.elem_centroid_height_m[inside], s["centroid_height_m"], rtol=1e-12)
    full = chn60()
    np.testing.assert_allclose(p.elem_i_vertical_m4[~inside], full.i_vertical_m4)
    np.testing.assert_allclose(track.rail("plain").elem_area_m2, full.area_m2)
    assert p.elem_i_vertical_m4[0] < 0.5 * full.i_vertical_m4  # the tip is much weaker


def test_static_equilibrium_under_gravity(track):
    """Static self-weight: the forces in the springs to ground (plate pads, fasteners,
    end springs) balance the weight (K u = f and the ground reactions sum to Σf), and the
    far-field plain rail settles by ≈ its weight per sleeper over the series pad stiffness."""
    f = gravity_force(track)
    u = static_solve(track, [])  # no wheel loads: zero
    assert np.all(u == 0)
    u = track._cache["K_lu"].solve(f)
    np.testing.assert_allclose(track.K @ u, f, rtol=0, atol=1e-9 * np.abs(f).max())
    t = track.turnout
    rail = track.rail("plain")
    i = np.argmin(np.abs(rail.node_x_m + 15.0))
    weight_per_sleeper = t.density_kg_m3 * chn60().area_m2 * t.sleeper_spacing_m * 9.81
    plate = t.density_kg_m3 * t.baseplate_width_m * t.baseplate_thickness_m * t.baseplate_single_length_m * 9.81
    expect = weight_per_sleeper / t.rail_pad_vertical_stiffness_n_per_m + (weight_per_sleeper + plate) / t.plate_pad_vertical_stiffness_n_per_m
    assert u[rail.dof_w[i]] == pytest.approx(expect, rel=1e-3)


def test_hetenyi_end_stiffness_closed_form():
    """Semi-infinite Euler beam on a Winkler foundation: end force P with free end moment
    gives w₀ = 2Pβ/k and θ₀ = ∓2Pβ²/k (Hetényi 1946, §2.5); the matrix is positive definite."""
    ei, k = 7.0e6, 8.3e7
    beta = (k / (4 * ei)) ** 0.25
    for side in (+1, -1):
        K = hetenyi_end_stiffness(ei, k, side)
        w, th = np.linalg.solve(K, [1.0e5, 0.0])
        assert w == pytest.approx(2 * 1.0e5 * beta / k)
        assert th == pytest.approx(-side * 2 * 1.0e5 * beta**2 / k)
        assert np.all(np.linalg.eigvalsh(K) > 0)


def discrete_exact_w(t, x_load, x_out, load, n_side=40):
    """Exact infinite Timoshenko beam on discrete springs, deflections at x_out (see the
    flexibility solution in test_static.py)."""
    s = chn60()
    ei, gas = t.youngs_modulus_pa * s.i_vertical_m4, t.shear_modulus_pa * s.shear_area_vertical_m2
    a = t.sleeper_spacing_m
    kd = support_stiffness_per_m(t)[0] * a
    g = lambda d: np.abs(d) ** 3 / (12 * ei) - np.abs(d) / (2 * gas)  # noqa: E731
    j0 = np.round(x_load / a)
    xs = a * np.arange(j0 - n_side, j0 + n_side + 1)
    n = xs.size
    A = np.zeros((n + 2, n + 2))
    b = np.zeros(n + 2)
    A[:n, :n] = g(xs[:, None] - xs[None, :]) + np.eye(n) / kd
    A[:n, n], A[:n, n + 1] = 1.0, xs
    b[:n] = -load * g(xs - x_load)
    A[n, :n], b[n] = 1.0, -load
    A[n + 1, :n], b[n + 1] = xs, -load * x_load
    sol = np.linalg.solve(A, b)
    R = sol[:n]
    return np.array([R @ g(x - xs) + load * g(x - x_load) + sol[n] + sol[n + 1] * x for x in x_out])


def test_ends_do_not_distort_statics(track):
    """A wheel 1.2 m from the model's left end: with the Hetényi end stiffness the deflection
    line near the end is within 1 % of the infinite discretely supported beam (measured
    0.2 %; a free end would be 15 % off)."""
    t = track.turnout
    rail = track.rail("plain")
    x_load = rail.node_x_m[0] + 1.2
    u = static_solve(track, [("plain", x_load, 1e5)])
    sel = rail.node_x_m <= x_load + 1.5
    ref = discrete_exact_w(t, x_load, rail.node_x_m[sel], 1e5)
    err = np.max(np.abs(u[rail.dof_w[sel]] - ref)) / np.max(np.abs(ref))
    assert err < 0.01


def _frf(track, x, f_hz):
    f = load_vector(track, [("plain", x, 1.0)])
    w = 2 * np.pi * f_hz
    u = spla.spsolve((track.K + 1j * w * track.C - w * w * track.M).tocsc(), f.astype(complex))
    r = track.rail("plain")
    return u[r.dof_w], r.node_x_m


def test_ends_do_not_reflect_waves():
    """Harmonic point load 9.4 m from the left end (where a CRH2's last wheel stands when
    its first reaches x = −3 m), with a tenth of the default pad damping (the worst case
    for reflections): the receptance along the rail near the load agrees within 3 % with a
    model three times as long at 300, 1000 and 2000 Hz (bending waves propagate above the
    track's ≈ 190 Hz cut-on).  Without the absorbing layer the reflection shows (> 10 %)."""
    low = dict(rail_pad_vertical_damping_n_s_per_m=7.5e3, plate_pad_vertical_damping_n_s_per_m=5e3,
               fastener_lateral_damping_n_s_per_m=6e3)
    base = Turnout.default().replace(**low)
    models = {
        "absorbing": build_track(base),
        "no layer": build_track(base.replace(end_damping_n_s_per_m2=0.0)),
        "long": build_track(base.replace(x_start_m=-97.2)),
    }
    x = -23.0
    worst = {"absorbing": 0.0, "no layer": 0.0}
    for f_hz in (300.0, 1000.0, 2000.0):
        ref, xr = _frf(models["long"], x, f_hz)
        near_r = (xr >= -25.0 - 1e-9) & (xr <= -15.0 + 1e-9)
        for name in worst:
            u, xs = _frf(models[name], x, f_hz)
            near = (xs >= -25.0 - 1e-9) & (xs <= -15.0 + 1e-9)
            err = np.max(np.abs(u[near] - ref[near_r])) / np.max(np.abs(ref[near_r]))
            worst[name] = max(worst[name], err)
    assert worst["absorbing"] < 0.03
    assert worst["no layer"] > 0.10


def test_frog_connections_carry_load(track):
    """The point rail is tied to the wing rails: a lateral load on the point rail's
    movable part (no fasteners there) deflects the wing rail too, and a vertical load at
    the heel is shared through the bolts (wing rails move almost as much)."""
    p, w, wf = track.rail("point"), track.rail("wing"), track.rail("wing_far")
    f = np.zeros(track.ndof)
    i = np.argmin(np.abs(p.node_x_m - 2.4))
    f[p.dof_v[i]] = 1e4
    u = track._cache.setdefault("K_lu", spla.splu(track.K.tocsc())).solve(f)
    j = np.argmin(np.abs(w.node_x_m - 2.4))
    assert u[w.dof_v[j]] > 0.3 * u[p.dof_v[i]] > 0
    u = static_solve(track, [("point", 5.4, 1e5)])
    i = np.argmin(np.abs(p.node_x_m - 5.4))
    for r in (w, wf):
        j = np.argmin(np.abs(r.node_x_m - 5.4))
        assert u[r.dof_w[j]] == pytest.approx(u[p.dof_w[i]], rel=0.02)


def test_explicit_stable_time_step(track):
    """The highest frequency of the lumped-mass model allows the explicit step of
    DESIGN §3.4: 2/ω_max (central-difference bound) exceeds 1e-5 s."""
    import scipy.sparse as sp

    lam = spla.eigsh(track.K, k=1, M=sp.diags(track.mass_lumped), which="LM", return_eigenvectors=False)[0]
    assert 2.0 / np.sqrt(lam) > 1.0e-5
