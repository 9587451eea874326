"""Static check of the track model: a wheel load on the plain rail far from the frog
against the beam on elastic foundation (Zimmermann/Hetényi) with the model's own support
stiffness, against the exact discretely supported beam, and input errors."""
import json

import numpy as np
import pytest
from scipy.integrate import quad

from highfidelity.params import ParameterError
from highfidelity.geometry.sections import chn60
from highfidelity.track.static import static_check, track_summary
from highfidelity.track.assembly import build_track, support_stiffness_per_m
from highfidelity.geometry.turnout import Turnout

P = 100e3  # N


@pytest.fixture(scope="module")
def track():
    return build_track(Turnout.default())


def _rail_props(t):
    s = chn60()
    ei = t.youngs_modulus_pa * s.i_vertical_m4
    gas = t.shear_modulus_pa * s.shear_area_vertical_m2
    return ei, gas


def hetenyi_euler(t, load):
    """Zimmermann/Hetényi infinite Euler beam on a Winkler foundation k = k_d/a:
    w₀ = Pβ/2k, M₀ = P/4β, β = (k/4EI)^¼ (Hetényi 1946, §2.2)."""
    k, _ = support_stiffness_per_m(t)
    ei, _ = _rail_props(t)
    beta = (k / (4 * ei)) ** 0.25
    return load * beta / (2 * k), load / (4 * beta)


def hetenyi_timoshenko(t, load):
    """Hetényi's continuous foundation with the rail's shear flexibility (Timoshenko beam),
    by Fourier transform: ŵ = P(1 + sξ²)/(EIξ⁴ + k(1 + sξ²)), M̂ = P EIξ²/(EIξ⁴ + k(1 + sξ²)),
    s = EI/κGA; the inverse transforms at x = 0 evaluated by quadrature."""
    k, _ = support_stiffness_per_m(t)
    ei, gas = _rail_props(t)
    s = ei / gas
    den = lambda q: ei * q**4 + k * (1 + s * q * q)  # noqa: E731
    w = quad(lambda q: (1 + s * q * q) / den(q), 0, np.inf, limit=400)[0] * load / np.pi
    m = quad(lambda q: ei * q * q / den(q), 0, np.inf, limit=400)[0] * load / np.pi
    return w, m


def discrete_exact(t, x_load, load, n_side=40):
    """Exact infinite Timoshenko beam on discrete springs (flexibility method).

    Free-beam Green's function g(x) = |x|³/12EI − |x|/2κGA (up to rigid motion), one
    spring k_d = rail pad ⊕ plate pad per sleeper (±n_side sleepers around the load), the
    support forces R_j = −k_d w(x_j) solved together with the rigid motion from overall
    force and moment equilibrium.  Returns w and the sagging moment at the load.
    """
    ei, gas = _rail_props(t)
    a = t.sleeper_spacing_m
    kd = support_stiffness_per_m(t)[0] * a
    g = lambda d: np.abs(d) ** 3 / (12 * ei) - np.abs(d) / (2 * gas)  # noqa: E731
    j0 = np.round((x_load - t.sleeper_offset_m) / a)
    xs = t.sleeper_offset_m + a * np.arange(j0 - n_side, j0 + n_side + 1)
    n = xs.size
    A = np.zeros((n + 2, n + 2))
    b = np.zeros(n + 2)
    A[:n, :n] = g(xs[:, None] - xs[None, :]) + np.eye(n) / kd
    A[:n, n] = 1.0
    A[:n, n + 1] = xs
    b[:n] = -load * g(xs - x_load)
    A[n, :n] = 1.0
    b[n] = -load
    A[n + 1, :n] = xs
    b[n + 1] = -load * x_load
    sol = np.linalg.solve(A, b)
    R, c0, c1 = sol[:n], sol[n], sol[n + 1]
    w = R @ g(x_load - xs) + load * g(0.0) + c0 + c1 * x_load
    left = xs < x_load - 1e-12
    m = -np.sum(R[left] * (x_load - xs[left]))
    return w, m


def fe_values(track, x):
    res = static_check(track, rail="plain", position_m=x, load_n=P)
    s = chn60()
    return res.deflection_at_load_m, res.stress_at_load_pa * s.i_vertical_m4 / s.centroid_height_m, res


@pytest.mark.parametrize("where, dx", [("sleeper", 0.0), ("mid-span", 0.3)])
def test_plain_rail_matches_exact_discrete_support(track, where, dx):
    """FE deflection and bending moment under a 100 kN wheel on the plain rail 8.4 m before
    the tip equal the exact discretely supported Timoshenko beam (Green's-function
    flexibility solution).  The element is exact for nodal loads and the series pads are
    exact statically, so only the far model ends (≥ 24 m away, absorbed by the Hetényi end
    springs) could differ: tolerance 1e-6 (measured ≈ 1e-11)."""
    t = track.turnout
    x = -8.4 + dx
    w, m, _ = fe_values(track, x)
    w_ref, m_ref = discrete_exact(t, x, P)
    assert w == pytest.approx(w_ref, rel=1e-6)
    assert m == pytest.approx(m_ref, rel=1e-6)


def test_plain_rail_against_zimmermann_hetenyi(track):
    """Against the continuous beam on elastic foundation (Zimmermann/Hetényi, foundation
    modulus = (rail pad ⊕ plate pad)/sleeper spacing, with the rail's shear flexibility).

    Tolerance from discrete support: βa ≈ 0.79 here, just above Timoshenko's π/4 limit for
    treating sleepers as continuous; the support directly under a load over a sleeper cuts
    the peak moment, a load at mid-span sees a longer free span.  The exact discrete solution
    above differs from the continuous one by ≈ 2 % in deflection and 7–12 % in moment, so the
    FE model must lie within 3 % (deflection) and 15 % (moment) of Hetényi, below it over a
    sleeper and above it at mid-span.  The Euler–Bernoulli Hetényi values (no shear) lie a
    further ≈ 5 % lower in deflection; they are checked within 10 %.
    """
    t = track.turnout
    w_c, m_c = hetenyi_timoshenko(t, P)
    w_e, m_e = hetenyi_euler(t, P)
    w_s, m_s, _ = fe_values(track, -8.4)
    w_m, m_m, _ = fe_values(track, -8.1)
    for w in (w_s, w_m):
        assert w == pytest.approx(w_c, rel=0.03)
        assert w == pytest.approx(w_e, rel=0.10)
    assert m_s == pytest.approx(m_c, rel=0.15) and m_s < m_c
    assert m_m == pytest.approx(m_c, rel=0.15) and m_m > m_c
    assert w_s < w_c < w_m
    assert m_m == pytest.approx(m_e, rel=0.15)


def test_discrete_support_error_vanishes_like_spacing_squared():
    """Closer sleepers with the same foundation modulus (per-sleeper stiffnesses scaled with
    the spacing) approach Hetényi's continuous beam: the over-sleeper moment error
    falls like a² (fitted rate on log–log), confirming the difference is the discreteness."""
    base = Turnout.default()
    spacings = np.array([0.6, 0.45, 0.3])
    errs = []
    for a in spacings:
        f = a / 0.6
        t = base.replace(
            sleeper_spacing_m=float(a),
            rail_pad_vertical_stiffness_n_per_m=base.rail_pad_vertical_stiffness_n_per_m * f,
            plate_pad_vertical_stiffness_n_per_m=base.plate_pad_vertical_stiffness_n_per_m * f,
            fastener_lateral_stiffness_n_per_m=base.fastener_lateral_stiffness_n_per_m * f,
            x_start_m=-18 * a / 0.6 * 2, x_end_m=18 * a / 0.6 * 2,
            end_damping_length_m=3.0 * f,
        )
        tr = build_track(t)
        x = -14 * a  # over a sleeper, ≥ 7 m from the frog and the ends
        _, m, _ = fe_values(tr, x)
        errs.append(abs(m / hetenyi_timoshenko(t, P)[1] - 1))
    rate = np.polyfit(np.log(spacings), np.log(errs), 1)[0]
    assert 1.6 < rate < 2.6


def test_superposition_and_json(track):
    """Linear statics: two wheel loads give the sum of the single-load responses; the JSON
    carries the documented keys and is serialisable."""
    a = static_check(track, rail="plain", position_m=-9.0, load_n=P)
    b = static_check(track, rail="plain", position_m=-6.5, load_n=0.5 * P)
    ab = static_check(track, rail="plain", position_m=-9.0, axle_loads_n=[(-9.0, P), (-6.5, 0.5 * P)])
    np.testing.assert_allclose(ab.u, a.u + b.u, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(ab.stress_pa, a.stress_pa + b.stress_pa, rtol=1e-9, atol=1e-3)
    j = ab.to_json()
    for key in ("rail", "position_m", "load_kn", "deflection_mm", "rail_bottom_stress_mpa", "sections_m", "stress_mpa"):
        assert key in j
    assert j["load_kn"] == pytest.approx(100.0)
    assert len(j["sections_m"]) == len(j["stress_mpa"]) == track.rail("plain").n_nodes
    json.dumps(j, allow_nan=False)


def test_load_inside_element_moment_by_statics(track):
    """A load between nodes: the stress at the load point follows from the element's end
    forces (own load removed) by statics.  Moving the load by 1 mm across a node changes
    the load-point stress continuously (< 0.5 %), and the peak lies at the load."""
    node = -8.1
    vals = [static_check(track, rail="plain", position_m=node + d, load_n=P).stress_at_load_pa for d in (-1e-3, 0.0, 1e-3)]
    assert vals[0] == pytest.approx(vals[1], rel=5e-3)
    assert vals[2] == pytest.approx(vals[1], rel=5e-3)
    res = static_check(track, rail="plain", position_m=-8.04, load_n=P)
    assert res.stress_at_load_pa >= res.stress_pa.max() - 1e3


def test_frog_side_loads_follow_the_running_line(track):
    """A vehicle's wheels behind the named point rail's tip go on the wing rail."""
    res = static_check(track, rail="point", position_m=1.0, axle_loads_n=[(1.0, P), (-1.5, P)])
    assert [r for r, _, _ in res.loads] == ["point", "wing"]
    assert res.deflection_at_load_m > 0 and res.stress_at_load_pa > 0


def test_track_summary(track):
    """Summary counts are consistent with the meshes (sections at every node)."""
    s = track_summary(track)
    assert s["dofs"] == track.ndof
    assert {r["name"] for r in s["rails"]} == {"plain", "wing", "point", "wing_far"}
    assert s["output_sections"] == sum(r["nodes"] for r in s["rails"])
    assert s["point_rail_sections_first_3m"] == 21  # every 0.15 m node over 0 … 3 m
    # the track stiffness table: every 0.25 m over 0–3 m, each the single-load stiffness
    from highfidelity.track.static import STIFFNESS_GRID_M, track_stiffness_n_per_m

    st = s["track_stiffness"]
    assert st["x_m"] == list(STIFFNESS_GRID_M) and len(st["x_m"]) == 13
    np.testing.assert_allclose(st["point_kn_per_mm"],
                               track_stiffness_n_per_m(track, "point", STIFFNESS_GRID_M) / 1e6, atol=0.006)
    json.dumps(s)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(rail="plian", position_m=-8.0, load_n=P), "did you mean 'plain'"),
        (dict(rail="point", position_m=-1.0, load_n=P), "rail .point.*out of range"),
        (dict(rail="plain", position_m=100.0, load_n=P), "out of range"),
        (dict(rail="plain", position_m=float("nan"), load_n=P), "finite"),
        (dict(rail="plain", position_m=-8.0, load_n=float("nan")), "finite"),
        (dict(rail="plain", position_m=-8.0), "exactly one"),
        (dict(rail="plain", position_m=-8.0, axle_loads_n=[(1.0,)]), "axle_loads_n"),
    ],
)
def test_bad_static_input_one_line_error(track, kwargs, match):
    """Bad input → a ParameterError with a one-line message."""
    with pytest.raises(ParameterError, match=match) as exc:
        static_check(track, **kwargs)
    assert "\n" not in str(exc.value)


def test_stress_line_passes_through_the_loads_and_the_maximum(track, tmp_path):
    """The line ``frog static`` draws: every output section and every load point on the
    loaded rail, in order of x; a wheel between two nodes (x = 1.0 m on the point rail,
    nodes every 0.15 m) is where the moment peaks, and the line holds that peak — the
    reference is the result's own load-point stress from statics, which the nodes alone
    miss (the walk-through saw 25.8 MPa plotted against 32.1 MPa printed)."""
    from highfidelity.plots import plot_static

    res = static_check(track, rail="point", position_m=1.0, axle_loads_n=[(1.0, P), (-1.5, P)])
    x, s = res.stress_line()
    assert np.all(np.diff(x) >= 0) and x.size == res.sections_m.size + 1  # the wing load is off it
    assert s.max() == pytest.approx(res.max_stress()[0]) and x[np.argmax(s)] == pytest.approx(1.0)
    assert s.max() == pytest.approx(res.stress_at_load_pa) and res.stress_pa.max() < 0.95 * s.max()
    assert plot_static(res, tmp_path / "s.png").stat().st_size > 0
