"""Rail-bottom stress recovery (DESIGN §3.4) against σ = M·z/I on beams with a known
bending moment, the variable-section point rail against a hand calculation, and the
numba kernel against a naive twin."""
import numpy as np
import pytest

from highfidelity.track.beam import shear_parameter, stiffness_matrix
from highfidelity.params import ParameterError
from highfidelity.geometry.point_rail import PointRailGeometry
from highfidelity.track.stress import (
    build_stress_recovery,
    recover_stress,
    section_coefficients,
    stress_history,
)
from highfidelity.track.assembly import build_track
from highfidelity.geometry.turnout import Turnout

E = 214e9
G = E / 2.6
I = 3.2835e-5
AS = 3.213e-3
Z = 0.0812


@pytest.fixture(scope="module")
def track():
    return build_track(Turnout.default())


def beam(n, length):
    """Prismatic beam: dense K, element DOFs, element stiffnesses (DOFs [w0, θ0, w1 …])."""
    h = length / n
    ke = stiffness_matrix(E, I, shear_parameter(E, I, G, AS, h), h)
    K = np.zeros((2 * n + 2, 2 * n + 2))
    edofs = np.array([[2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3] for e in range(n)])
    for d in edofs:
        K[np.ix_(d, d)] += ke
    return K, edofs, np.repeat(ke[None], n, axis=0)


def solve(K, f, fixed):
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    u = np.zeros(K.shape[0])
    u[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
    return u


def sigma(u, edofs, kes, n):
    dofs, coefs = section_coefficients(edofs, kes, np.full(n + 1, Z), np.full(n + 1, I))
    out = np.empty(n + 1)
    recover_stress(u, dofs, coefs, out)
    return out


def test_cantilever_known_moment():
    """Cantilever clamped at x = 0, tip load P down: hogging M(x) = −P(L − x), so the rail
    bottom is in compression, σ = −P(L − x)·z/I, at every node (statics; the element end
    forces are exact for nodal loads)."""
    n, L, P = 6, 1.2, 5e4
    K, edofs, kes = beam(n, L)
    f = np.zeros(K.shape[0])
    f[-2] = P
    u = solve(K, f, [0, 1])
    x = np.linspace(0, L, n + 1)
    np.testing.assert_allclose(sigma(u, edofs, kes, n), -P * (L - x) * Z / I, rtol=1e-9, atol=1e-3)


def test_simply_supported_known_moment():
    """Simply supported beam, central load P down: sagging M = P·x/2 (x ≤ L/2), rail-bottom
    tension σ = M·z/I > 0 (the sign convention: tension positive under sagging)."""
    n, L, P = 8, 2.4, 1e5
    K, edofs, kes = beam(n, L)
    f = np.zeros(K.shape[0])
    f[n] = P  # w of the middle node
    u = solve(K, f, [0, 2 * n])
    x = np.linspace(0, L, n + 1)
    m = P * np.minimum(x, L - x) / 2
    s = sigma(u, edofs, kes, n)
    np.testing.assert_allclose(s, m * Z / I, rtol=1e-9, atol=1e-3)
    assert s[n // 2] > 0


def test_point_rail_constant_moment_hand_calculation(track):
    """Impose on the variable-section point rail the exact state of a constant sagging
    moment M₀ (element curvature −M₀/EI_e, rotations continuous, zero shear: an exact
    Timoshenko state of every element).  The recovered stress at sections 0.3 … 2.4 m must be
    the hand calculation σ = M₀·z(x)/I(x) with z and I taken directly from the geometry
    file's section at x (not from the mesh)."""
    p = track.rail("point")
    m0 = 2.0e4
    kappa = -m0 / (E * p.elem_i_vertical_m4)
    w = np.zeros(p.n_nodes)
    th = np.zeros(p.n_nodes)
    for e in range(p.n_elements):
        L = p.elem_length_m[e]
        th[e + 1] = th[e] + kappa[e] * L
        w[e + 1] = w[e] + th[e] * L + 0.5 * kappa[e] * L * L
    u = np.zeros(track.ndof)
    u[p.dof_w] = w
    u[p.dof_theta] = th
    rec = build_stress_recovery(track).select(rail="point")
    s = rec.stress(u)
    g = PointRailGeometry.from_file()
    for x in (0.3, 0.6, 0.9, 1.2, 2.4):
        j = int(np.argmin(np.abs(rec.x_m - x)))
        sec = g.sections_along(np.array([x]))
        hand = m0 * sec["centroid_height_m"][0] / sec["i_vertical_m4"][0]
        assert s[j] == pytest.approx(hand, rel=1e-9)
    # and the sections differ along x (so the test sees the variable section)
    assert s[np.argmin(np.abs(rec.x_m - 0.3))] > 1.5 * s[np.argmin(np.abs(rec.x_m - 2.4))]


def test_output_sections_cover_point_rail(track):
    """Every node of the point rail from the tip over (at least) its first 3 m, and every
    node of every other rail, is an output section."""
    rec = build_stress_recovery(track)
    pt = rec.select(rail="point", x_max_m=3.0)
    np.testing.assert_allclose(pt.x_m, np.arange(21) * 0.15, atol=1e-12)
    for r in track.rails:
        assert np.count_nonzero(rec.rail == r.name) == r.n_nodes
    with pytest.raises(ParameterError, match="no rail"):
        rec.select(rail="nope")


def naive_stress(u, dofs, coefs):
    """Obviously-correct twin of recover_stress: a dense matrix S with σ = S u."""
    S = np.zeros((dofs.shape[0], u.size))
    for s in range(dofs.shape[0]):
        for j in range(dofs.shape[1]):
            S[s, dofs[s, j]] += coefs[s, j]
    return S @ u


def test_kernel_and_history_match_naive_twin(track):
    """recover_stress (numba) and stress_history (vectorised) equal the dense-matrix twin."""
    rng = np.random.default_rng(7)
    rec = build_stress_recovery(track)
    uh = rng.normal(size=(5, track.ndof)) * 1e-4
    ref = np.stack([naive_stress(u, rec.dofs, rec.coefs) for u in uh])
    np.testing.assert_allclose(stress_history(rec, uh), ref, rtol=1e-10, atol=1e-3)
    out = np.empty(rec.n_sections)
    recover_stress(uh[2], rec.dofs, rec.coefs, out)
    np.testing.assert_allclose(out, ref[2], rtol=1e-10, atol=1e-3)
    with pytest.raises(ParameterError):
        stress_history(rec, uh[:, :10])


def test_interior_node_averages_left_and_right_moments():
    """At an interior node the stress uses the mean of the two elements' end moments: for a
    displacement field that is not an equilibrium state (a single nodal rotation) the
    recovered value is the average of the two one-sided values."""
    n = 2
    _, edofs, kes = beam(n, 0.3)
    u = np.zeros(2 * n + 2)
    u[3] = 1e-3  # θ of the middle node
    left = -(kes[0][3] @ u[edofs[0]]) * Z / I
    right = (kes[1][1] @ u[edofs[1]]) * Z / I
    assert left != pytest.approx(right)
    assert sigma(u, edofs, kes, n)[1] == pytest.approx(0.5 * (left + right))


def _load_term(rec, x_load, P):
    """The sections whose element carries a load P at x_load, and the stress its
    fixed-end moment diagram adds there (Pa; 0 elsewhere) — what the time loop adds."""
    from highfidelity.track.stress import fixed_end_moment

    x0, length, local, zi = rec.load_terms()
    a = x_load - x0
    on = (a >= 0) & (a < length) & (length > 0)
    return on, np.where(on, zi * P * fixed_end_moment(local, np.clip(a, 0, length), length), 0.0)


def test_moment_inside_an_element_matches_a_mesh_with_a_node_there():
    """Statics of the loaded element (issue 11, item 6): with a wheel load inside an
    element, the point-rail sections every 0.05 m (linear FE moment + the load's
    fixed-end moment diagram) reproduce the mesh refined to 8 elements per span, whose
    node sits under the load (exact nodal loading), within 0.05 %."""
    import dataclasses

    from highfidelity.geometry.point_rail import PointRailGeometry
    from highfidelity.track.stress import build_point_rail_sections
    from highfidelity.track.assembly import build_track
    from highfidelity.track.model import static_solve
    from highfidelity.geometry.turnout import Turnout

    t = Turnout.default()
    coarse, fine = build_track(t), build_track(dataclasses.replace(t, elements_per_span=8))
    rec = build_point_rail_sections(coarse, PointRailGeometry.from_file())
    ref = build_stress_recovery(fine, ["point"])
    P = 100e3
    for x_load in (2.025, 2.1):  # inside an element, then on a node; full section there
        s = rec.stress(static_solve(coarse, [("point", x_load, P)])) + _load_term(rec, x_load, P)[1]
        s_ref = ref.stress(static_solve(fine, [("point", x_load, P)]))
        for x in (1.95, 2.0, 2.05, 2.1, 2.15):
            i = int(np.argmin(np.abs(rec.x_m - x)))
            assert s[i] == pytest.approx(np.interp(x, ref.x_m, s_ref), rel=5e-4), (x_load, x)


def test_wheel_load_off_centre_in_an_element_the_solvers_way():
    """Statics of an off-centre wheel load, distributed as the time loop's contact does it
    (cubic Hermite nodal loads, Φ = 0, on Timoshenko elements of Φ ≈ 14) and recovered
    with the Euler–Bernoulli fixed-end moment diagram: reference, the mesh refined to 16
    elements per span with a node under the load (exact for Timoshenko elements).  The
    sections in the loaded element read the exact stress within 0.2 % (measured 0.07 %);
    the element's interdependent nodal loads with the same recovery are 1.2 % off, so the
    pairing of distribution and recovery is what makes it exact, and the check tells the
    two apart."""
    import dataclasses

    from highfidelity.track.beam import hermite_shape
    from highfidelity.track.model import _factor, static_solve
    from highfidelity.track.stress import build_point_rail_sections

    t = Turnout.default()
    coarse, fine = build_track(t), build_track(dataclasses.replace(t, elements_per_span=16))
    rec = build_point_rail_sections(coarse, PointRailGeometry.from_file())
    ref = build_stress_recovery(fine, ["point"])
    r = coarse.rail("point")
    P = 100e3
    for x_load in (1.9875, 2.0625):  # quarter points of the element 1.95–2.10 m
        e, xi = coarse.locate("point", x_load)
        L, phi = float(r.elem_length_m[e]), float(r.elem_phi_vertical[e])
        assert phi > 10.0
        on, load_term = _load_term(rec, x_load, P)
        s_ref = ref.stress(static_solve(fine, [("point", x_load, P)]))
        inside = on & (rec.x_m > r.node_x_m[e] + 1e-9)
        assert inside.sum() >= 2
        for shape_phi, tol, close in ((0.0, 2e-3, True), (phi, 5e-3, False)):
            f = np.zeros(coarse.ndof)
            np.add.at(f, r.element_vertical_dofs()[e], P * hermite_shape(xi, L, shape_phi))
            s = rec.stress(_factor(coarse).solve(f)) + load_term
            err = np.max(np.abs(s[inside] / np.interp(rec.x_m[inside], ref.x_m, s_ref) - 1.0))
            assert (err < tol) == close, (x_load, shape_phi, err)
