"""Zhai's explicit two-step method on oscillators with known solutions."""
import numpy as np
import pytest

from highfidelity.solver.integrator import ZHAI_PHI, ZHAI_PSI, integrate_linear


def amplification_matrix(omega_dt, psi=ZHAI_PSI, phi=ZHAI_PHI):
    """Amplification matrix of Zhai's method for x'' = -ω² x, state (x_n, h v_n, x_{n-1}).

    Derived by hand from the update formulas of Zhai (1996), eqs. (1)–(2), independent of
    the kernel.
    """
    o2 = omega_dt**2
    return np.array([
        [1 - (0.5 + psi) * o2, 1.0, psi * o2],
        [-(1 + phi) * o2, 1.0, phi * o2],
        [1.0, 0.0, 0.0],
    ])


def critical_omega_dt():
    """Largest ω·Δt with spectral radius ≤ 1 (bisection on the amplification matrix)."""
    lo, hi = 0.1, 3.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if max(abs(np.linalg.eigvals(amplification_matrix(mid)))) <= 1 + 1e-12:
            lo = mid
        else:
            hi = mid
    return lo


def sdof(omega, dt, t_end, x0=1.0, zeta=0.0):
    m = np.array([1.0])
    K = np.array([[float(omega) ** 2]])
    C = np.array([[2.0 * zeta * omega]])
    n = int(round(t_end / dt))
    h = integrate_linear(1 / m, K, C, np.zeros(1), np.array([x0]), np.zeros(1), dt, n,
                         ZHAI_PSI, ZHAI_PHI)
    return h[:, 0]


def test_stability_limit_matches_amplification_matrix():
    """Reference: spectral radius of the hand-derived amplification matrix.

    Just below the critical ω·Δt the kernel's response stays bounded for 20,000 steps;
    just above it grows without bound.
    """
    oc = critical_omega_dt()
    # ψ = φ = 1/2: no numerical dissipation below the limit, which is ω·Δt = 2 (as for
    # central differences)
    assert abs(oc - 2.0) < 1e-6
    omega = 100.0
    stable = sdof(omega, 0.98 * oc / omega, 20000 * 0.98 * oc / omega)
    unstable = sdof(omega, 1.05 * oc / omega, 20000 * 1.05 * oc / omega)
    assert np.max(np.abs(stable)) < 10
    assert not np.all(np.isfinite(unstable)) or np.max(np.abs(unstable)) > 1e6


def test_observed_order_of_accuracy():
    """Reference: closed form x = cos ωt; the fitted log–log slope of the error at
    t = 1 s against Δt is the method's observed order (second order expected)."""
    omega = 2 * np.pi
    dts = np.array([1e-2, 5e-3, 2.5e-3, 1.25e-3])
    errs = []
    for dt in dts:
        x = sdof(omega, dt, 1.0)
        t = np.arange(x.size) * dt
        errs.append(np.max(np.abs(x - np.cos(omega * t))))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 1.8 < slope < 2.3, slope


def test_energy_of_undamped_oscillator_is_conserved_at_small_steps():
    """Reference: energy conservation of x'' + ω²x = 0; at ω·Δt = 0.01 the method's
    numerical dissipation over 100 periods stays below 0.5 %."""
    omega = 10.0
    dt = 0.01 / omega
    x = sdof(omega, dt, 100 * 2 * np.pi / omega)
    v = np.gradient(x, dt)
    e = 0.5 * v[10:-10] ** 2 + 0.5 * omega**2 * x[10:-10] ** 2
    assert abs(e[-1] / e[0] - 1) < 5e-3


def test_damped_oscillator_decay_rate():
    """Reference: x = e^{-ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t) for ζ = 0.05."""
    omega, zeta, dt = 20.0, 0.05, 1e-4
    t = np.arange(int(round(2.0 / dt)) + 1) * dt
    x = sdof(omega, dt, 2.0, zeta=zeta)
    wd = omega * np.sqrt(1 - zeta**2)
    exact = np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    assert np.max(np.abs(x - exact)) < 1e-3


# ------------------------------------------------------------- the IMEX track step --
def imex_sdof(omega, zeta, dt, t_end, x0=1.0):
    """m x'' + c x' + k x = 0 (m = 1) with the kernel's IMEX step: imex_predict, then
    a = G f with G = 1/(m + Δt c/2) (the scalar imex_accelerations)."""
    from highfidelity.solver.integrator import imex_predict

    k, c = omega**2, 2.0 * zeta * omega
    g = 1.0 / (1.0 + 0.5 * dt * c)
    x, v = np.array([x0]), np.zeros(1)
    a = np.array([-k * x0])
    ones = np.ones(1)  # a complete: no diagonal factor left to the predictor
    n = int(round(t_end / dt))
    hist = np.empty(n + 1)
    hist[0] = x0
    for step in range(1, n + 1):
        imex_predict(x, v, a, ones, dt, step == 1)
        a[0] = g * (-k * x[0] - c * v[0])  # v holds v_½: the damping's trapezoidal velocity
        hist[step] = x[0]
    return hist


def test_imex_step_is_second_order_on_the_damped_oscillator():
    """Reference: the closed-form damped oscillator x = e^{-ζωt}(cos ω_d t + ζ/√(1−ζ²)
    sin ω_d t), ζ = 0.2; the fitted log–log slope of the error over 1 s against Δt is the
    step's observed order (second order, as Zhai's method)."""
    omega, zeta = 2 * np.pi, 0.2
    wd = omega * np.sqrt(1 - zeta**2)
    errs = []
    dts = np.array([1e-2, 5e-3, 2.5e-3, 1.25e-3])
    for dt in dts:
        x = imex_sdof(omega, zeta, dt, 1.0)
        t = np.arange(x.size) * dt
        exact = np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
        errs.append(np.max(np.abs(x - exact)))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 1.8 < slope < 2.3, slope


def test_imex_step_is_not_limited_by_a_stiff_dashpot():
    """Reference: the amplification of the step for m x'' + c x' + k x = 0 — central
    differences are stable for ω·Δt < 2 whatever the damping when the damping is
    trapezoidal (Hughes 1987, §9.1.3), while Zhai's explicit damping needs c·Δt/m < 1
    (its velocity update is an explicit two-step formula).  At ω·Δt = 1.5 and
    c·Δt/m = 50 the IMEX step decays; Zhai's method at c·Δt/m = 1.5 grows without bound."""
    dt = 1e-3
    omega = 1.5 / dt
    zeta = 50.0 / (2 * omega * dt)  # c·Δt/m = 2ζω·Δt = 50
    x = imex_sdof(omega, zeta, dt, 2000 * dt)
    assert np.all(np.isfinite(x)) and np.max(np.abs(x[1000:])) < 1e-3
    zeta_z = 1.5 / (2 * 0.1 / dt * dt)  # Zhai at ω·Δt = 0.1, c·Δt/m = 1.5
    z = sdof(0.1 / dt, dt, 2000 * dt, zeta=zeta_z)
    assert not np.all(np.isfinite(z)) or np.max(np.abs(z)) > 1e6


def test_implicit_damping_operator_inverts_the_effective_mass():
    """Reference: the dense inverse — G = (M + Δt/2·C)⁻¹ of a small damped chain (blocks
    of coupled DOFs and uncoupled ones), and with a tie T (Tᵀ(M + Δt/2·C)T)⁻¹ mapped
    back, whose columns give each tied group one acceleration."""
    import scipy.sparse as sp

    from highfidelity.solver.numerics import implicit_damping_operator, tie_matrix

    rng = np.random.default_rng(3)
    m = rng.uniform(1.0, 10.0, 7)
    C = np.zeros((7, 7))
    for a, b, c in ((0, 1, 5e4), (1, 2, 2e4), (4, 5, 1e5)):  # dashpots 0-1-2 and 4-5
        C[np.ix_([a, b], [a, b])] += c * np.array([[1, -1], [-1, 1]])
    C[6, 6] = 3e3  # to ground
    dt = 2.5e-5
    A = np.diag(m) + 0.5 * dt * C
    G = implicit_damping_operator(m, sp.csr_matrix(C), dt).toarray()
    assert np.allclose(G, np.linalg.inv(A), rtol=1e-12, atol=0)
    T = tie_matrix(7, [np.array([2, 3])])
    Tt = T.toarray()
    Gt = implicit_damping_operator(m, sp.csr_matrix(C), dt, T).toarray()
    assert np.allclose(Gt, Tt @ np.linalg.inv(Tt.T @ A @ Tt) @ Tt.T, rtol=1e-12, atol=0)
    f = rng.standard_normal(7)
    a = Gt @ f
    assert a[2] == pytest.approx(a[3], rel=1e-14)


def test_stencil_stiffness_product_equals_the_block_sparse_one():
    """Reference: the block-sparse product of solver 0.3.0's loop — the IMEX loop's
    layout (each rail a three-point stencil along contiguous w, θ, v, ψ runs, the rest a
    row list; another numbering) must give the same K·u and C·v on the default track to
    round-off."""
    from highfidelity.geometry.turnout import Turnout
    from highfidelity.solver.integrator import track_forces
    from highfidelity.solver.kernel_arrays import (block_permutation, kernel_track_arrays,
                                                   rail_permutation)
    from highfidelity.solver.numerics import implicit_damping_operator
    from highfidelity.track.assembly import build_track

    track = build_track(Turnout.default())
    rng = np.random.default_rng(5)
    u, v = rng.standard_normal(track.ndof), rng.standard_normal(track.ndof)
    out = {}
    for name, perm, G in (("bsr", block_permutation(track), None),
                          ("stencil", rail_permutation(track),
                           implicit_damping_operator(track.mass_lumped, track.C, 2.5e-5))):
        ta = kernel_track_arrays(track, perm, track.mass_lumped, [], G)
        real = perm >= 0
        uk, vk, f = np.zeros(perm.size), np.zeros(perm.size), np.zeros(perm.size)
        uk[real], vk[real] = u[perm[real]], v[perm[real]]
        track_forces(ta, uk, vk, f)
        back = np.zeros(track.ndof)
        back[perm[real]] = f[real]
        out[name] = back
        assert np.all(f[~real] == 0.0)  # padding and ghosts carry nothing
    exact = -(track.K @ u + track.C @ v)
    for name in out:
        assert np.max(np.abs(out[name] - exact)) <= 1e-12 * np.max(np.abs(exact)), name


def _elastic_seat_turnout():
    """The elastic-baseplate study's turnout (a 30 kN/mm pad per rail seat): its
    condensed end blocks are symmetric only to rounding (K[w, θ] ≠ K[θ, w] in the last
    bit at five ends), the case the stencil's separate D_ab and D_ba rows are for."""
    from highfidelity.geometry.turnout import Turnout

    return Turnout.from_dict({"plate_pad_vertical_stiffness_n_per_m": 30e6,
                              "plate_pad_stiffness_applies_to": "rail_seat"},
                             base=Turnout.default())


@pytest.mark.parametrize("which", ["default", "elastic_seat"])
def test_symmetric_stencil_gives_the_full_stencils_bits(which):
    """Reference: the full 24-entry stencil of solver 0.5.0, evaluated here in numpy with
    the kernel's order of operations, ``0 − ((k0 a0 + k1 a1 + k2 a2) + (k3 b0 + k4 b1 +
    k5 b2))`` per row from the entries of K itself — the kernel's 16-row layout (each
    neighbour coupling read once, K's symmetry) must give the same bits, on a turnout
    whose end blocks are asymmetric in the last bit as well."""
    import scipy.sparse as sp

    from highfidelity.geometry.turnout import Turnout
    from highfidelity.solver.kernel_arrays import kernel_track_arrays, rail_permutation
    from highfidelity.solver.numerics import implicit_damping_operator
    from highfidelity.solver.track_kernels import _stencil_matvec
    from highfidelity.track.assembly import build_track

    track = build_track(Turnout.default() if which == "default" else _elastic_seat_turnout())
    K = sp.csr_matrix(track.K)
    asym = K - K.T
    asym.eliminate_zeros()
    assert (asym.nnz > 0) == (which == "elastic_seat")  # the case is what it says
    perm = rail_permutation(track)
    G = implicit_damping_operator(track.mass_lumped, track.C, 2.5e-5)
    ta = kernel_track_arrays(track, perm, track.mass_lumped, [], G)
    assert ta.st_coef.shape[0] == 16
    real = perm >= 0
    P = sp.csr_matrix((np.ones(int(real.sum())), (np.flatnonzero(real), perm[real])),
                      shape=(perm.size, track.ndof))
    Kp = sp.csr_matrix(P @ K @ P.T).toarray()
    x = np.zeros(perm.size)
    x[real] = np.random.default_rng(9).standard_normal(int(real.sum()))
    got = np.zeros(perm.size)
    _stencil_matvec(ta.st_seg, ta.st_coef, x, got)
    for _, m, *runs in ta.st_seg:
        for ra, rb in ((runs[0], runs[1]), (runs[2], runs[3])):
            i = np.arange(m)
            for row in (ra, rb):
                k = [Kp[row + i, col + i + s] if s == 0 else
                     np.where((i + s >= 0) & (i + s < m), Kp[row + i, (col + i + s) % perm.size], 0.0)
                     for col in (ra, rb) for s in (-1, 0, 1)]
                xa = [x[ra + i + s] for s in (-1, 0, 1)]
                xb = [x[rb + i + s] for s in (-1, 0, 1)]
                want = 0.0 - ((k[0] * xa[0] + k[1] * xa[1] + k[2] * xa[2])
                              + (k[3] * xb[0] + k[4] * xb[1] + k[5] * xb[2]))
                assert np.array_equal(got[row + i].view(np.int64), want.view(np.int64))


def test_imex_operator_and_the_predictors_factor_give_G_f():
    """Reference: G = (M + Δt/2·C)⁻¹ applied as a sparse matrix — the kernel's
    accelerations (the coupled DOFs complete, the others' diagonal factor ``g_post``
    left to the predictor) times ``g_post`` must equal G·f on the default track, to
    round-off, and the coupled DOFs' factor is 1."""
    import scipy.sparse as sp

    from highfidelity.geometry.turnout import Turnout
    from highfidelity.solver.kernel_arrays import kernel_track_arrays, rail_permutation
    from highfidelity.solver.numerics import implicit_damping_operator
    from highfidelity.solver.track_kernels import G_LANES, imex_accelerations
    from highfidelity.track.assembly import build_track

    track = build_track(Turnout.default())
    perm = rail_permutation(track)
    G = sp.csr_matrix(implicit_damping_operator(track.mass_lumped, track.C, 2.5e-5))
    ta = kernel_track_arrays(track, perm, track.mass_lumped, [], G)
    real = perm >= 0
    f = np.random.default_rng(11).standard_normal(track.ndof)
    a = np.zeros(perm.size)
    a[real] = f[perm[real]]
    imex_accelerations(ta, a, np.zeros(ta.g_dofs.size + G_LANES))
    got = np.zeros(track.ndof)
    got[perm[real]] = (a * ta.g_post)[real]
    want = G @ f
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    coupled = np.union1d(ta.g_rows, ta.gb_dofs)
    assert coupled.size > 0 and np.all(ta.g_post[coupled] == 1.0)


@pytest.mark.parametrize("which", ["default", "elastic_seat"])
def test_streamed_rail_sections_give_the_section_maps_bits(which):
    """Reference: solver 0.5.0's section map — :func:`section_peaks`' sum over each
    section's non-zero terms by DOF index — for the sections at consecutive nodes of a
    rail (every node of the other rails, the point rail's after its fine sections); the
    IMEX loop's streams along the rails' w and θ runs (:func:`rail_section_map`, zero
    terms included) must give the same bits, and together with the indexed map cover
    every section, in the loop's two calls (the point rail's every step, the rest at the
    recorded steps)."""
    from highfidelity.solver.integrator import Outputs, rail_section_map, section_peaks
    from highfidelity.solver.runner import Solver

    s = Solver("passenger", turnout=None if which == "default" else _elastic_seat_turnout())
    st = s.stress_arrays
    ns, npt = st.dofs.shape[0], s.n_point
    rails = {str(s.section_rail[b]) for b in st.rs_seg[:, 0]}
    assert rails == set(s.track.rail_names)  # every rail has its stream
    u = np.zeros(s.perm.size)
    real = s.perm >= 0
    u[real] = np.random.default_rng(13).standard_normal(int(real.sum())) * 1e-4
    out = Outputs(np.zeros(1), np.zeros((1, 1)), np.full(ns, -np.inf), np.full(ns, np.inf),
                  np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 4)), np.zeros((1, 42)))
    nc = s.kernel_contact.cand_ws.size
    z, zi = np.zeros(nc), np.zeros(nc, dtype=np.int64)
    want, got = np.zeros(ns), np.zeros(ns)
    section_peaks(st, 0, ns, u, z, z, zi, 0, out, 0, False, 0, want)  # the indexed map
    first = {}
    for s0, s1 in ((0, npt), (npt, ns)):
        first[s0] = rail_section_map(st, u, got, s0, s1)
        section_peaks(st, s0, s1, u, z, z, zi, 0, out, 0, False, 0, got, first[s0])
    assert first[npt] == npt and 0 < first[0] < npt  # the other rails whole, the point rail's nodes
    assert np.all(want != 0.0)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
