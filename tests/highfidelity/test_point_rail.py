"""Tests of the point-rail geometry tables and its variable (planed) section."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from highfidelity.params import ParameterError
from highfidelity.geometry.point_rail import TABLE_FIELDS, PointRailGeometry
from highfidelity.geometry.sections import SECTION_FIELDS, chn60, chn60_outline


ESTIMATE = Path(__file__).parents[2] / "highfidelity" / "data" / "point_rail_estimate.toml"


@pytest.fixture(scope="module")
def geom() -> PointRailGeometry:
    """The estimated geometry of solver 0.1.0 (its rules are what these tests check)."""
    return PointRailGeometry.from_file(ESTIMATE)


# --------------------------------------------------------------------------- tables
def test_default_file_follows_its_documented_rules(geom):
    """The packaged data file equals the tables its header's rules generate."""
    rules = PointRailGeometry.from_crossing_rules()
    for f in TABLE_FIELDS:
        np.testing.assert_allclose(getattr(geom, f), getattr(rules, f), rtol=0, atol=1e-12, err_msg=f)
    assert geom.tip_offset_m == pytest.approx(rules.tip_offset_m)
    assert geom.crossing_number == 18.0
    assert geom.crossing_angle_rad == pytest.approx(math.atan(1 / 18))


def test_top_width_follows_the_crossing_angle(geom):
    """DESIGN §3.2: 20 / 35 / 50 mm lie 0.36 / 0.63 / 0.90 m behind the theoretical point,
    i.e. width = distance / 18 (geometry of two edges diverging at 1:18)."""
    d = np.array([0.36, 0.63, 0.90])
    np.testing.assert_allclose(geom.top_width_at(d - geom.tip_offset_m), d / 18, rtol=1e-12)
    assert geom.top_lowering_at(0.90 - geom.tip_offset_m) == 0.0  # level from 50 mm width
    assert 0.001 <= geom.top_lowering_at(0.36 - geom.tip_offset_m) <= 0.006  # "a few mm"
    assert geom.top_width_at(5.0) == pytest.approx(0.073)  # full head beyond the transition
    assert isinstance(geom.top_crown_radius_at(0.3), float)
    assert geom.top_lowering_at(np.zeros((2, 3))).shape == (2, 3)


def test_x_before_the_tip_is_rejected(geom):
    for call in (geom.top_width_at, geom.section_at, geom.outline_at, geom.sections_along):
        with pytest.raises(ParameterError, match="before the actual tip"):
            call(-0.01)


# --------------------------------------------------------------------------- sections
def test_end_of_transition_is_chn60(geom):
    """At and beyond the end of the transition the section is CHN60; just before it the
    clipped outline (no cut active any more) gives the same numbers."""
    full = chn60()
    assert geom.section_at(geom.transition_length_m) == full
    assert geom.section_at(10.0) == full
    near = geom.section_at(geom.transition_length_m - 1e-12)
    for f in SECTION_FIELDS:
        assert getattr(near, f) == pytest.approx(getattr(full, f), rel=1e-9), f
    along = geom.sections_along(np.array([geom.transition_length_m, 3.0]))
    for f in SECTION_FIELDS:
        np.testing.assert_allclose(along[f], getattr(full, f), rtol=1e-9, err_msg=f)


def test_area_and_inertia_increase_along_the_transition(geom):
    """Nested clip regions only add material, and adding material never lowers a
    centroidal second moment (parallel-axis theorem): A, I_v, I_l are non-decreasing."""
    x = np.linspace(0.0, geom.transition_length_m, 41)
    rows = [geom.section_at(xi) for xi in x]
    for f in ("area_m2", "i_vertical_m4", "i_lateral_m4"):
        v = np.array([getattr(r, f) for r in rows])
        assert np.all(np.diff(v) >= -1e-15 * v.max()), f
        assert v[-1] > 1.5 * v[0], f
    d = geom.sections_along(np.linspace(0.0, geom.transition_length_m, 500))
    for f in ("area_m2", "i_vertical_m4", "i_lateral_m4"):
        assert np.all(np.diff(d[f]) >= -1e-6 * d[f].max()), f


def _slice_reference(geom: PointRailGeometry, x: float, n: int = 20000):
    """Independent computation: cut the UNCLIPPED CHN60 outline into n horizontal slices,
    find each slice's chords from the outline's edges, intersect them with the planing rules
    and integrate A, z_c, ∫(z−z_c)² dA (midpoint rule) and ∫y² dA (exact per chord)."""
    p = chn60_outline()
    hw = np.interp(x, geom.x_m, geom.head_width_m)
    cut = np.interp(x, geom.x_m, geom.head_cut_m)
    fw = np.interp(x, geom.x_m, geom.foot_width_m)
    zs, ztop = geom.head_planing_bottom_z_m, p[:, 1].max()
    h = ztop / n
    z = (np.arange(n) + 0.5) * h
    y0, z0 = p[:, 0], p[:, 1]
    y1, z1 = np.roll(y0, -1), np.roll(z0, -1)
    cross = (np.minimum(z0, z1)[None, :] <= z[:, None]) & (np.maximum(z0, z1)[None, :] > z[:, None])
    with np.errstate(divide="ignore", invalid="ignore"):
        yint = y0 + (z[:, None] - z0) * (y1 - y0) / (z1 - z0)
    b = np.zeros(n)
    m2 = np.zeros(n)
    for i in range(n):
        ys = np.sort(yint[i, cross[i]])
        lim = hw / 2 if z[i] >= zs else fw / 2
        if z[i] > ztop - cut:
            continue
        for lo, hi in zip(ys[0::2], ys[1::2]):
            lo, hi = max(lo, -lim), min(hi, lim)
            if hi > lo:
                b[i] += hi - lo
                m2[i] += (hi**3 - lo**3) / 3
    a = b.sum() * h
    zc = (z * b).sum() * h / a
    iv = ((z - zc) ** 2 * b).sum() * h
    il = m2.sum() * h
    return a, zc, iv, il


@pytest.mark.parametrize("x", [0.0, 0.3, 0.8, 1.3])
def test_section_against_independent_slicing(geom, x):
    s = geom.section_at(x)
    a, zc, iv, il = _slice_reference(geom, x)
    assert s.area_m2 == pytest.approx(a, rel=2e-5)
    assert s.centroid_height_m == pytest.approx(zc, rel=2e-5)
    assert s.i_vertical_m4 == pytest.approx(iv, rel=5e-5)
    assert s.i_lateral_m4 == pytest.approx(il, rel=5e-5)


def test_rectangle_decomposition_on_an_i_shaped_base():
    """Base outline = three rectangles (head 70×50, web 16×96, foot 150×30 mm).  Planed at x,
    the section is again three rectangles whose A, z_c, I_v, I_l follow by hand
    (parallel-axis theorem); the shear coefficient equals the Jourawski value for a
    piecewise-constant width, integrated here in closed form per rectangle."""
    mm = 1e-3
    hw_, hh, tw, wh, bf, tf = 70 * mm, 50 * mm, 16 * mm, 96 * mm, 150 * mm, 30 * mm
    H = tf + wh + hh
    half = [(bf / 2, 0), (bf / 2, tf), (tw / 2, tf), (tw / 2, tf + wh), (hw_ / 2, tf + wh), (hw_ / 2, H)]
    right = np.array(half)
    left = right[::-1] * np.array([-1, 1])
    base = np.vstack([right, left])
    g = PointRailGeometry(
        x_m=[0.0, 1.0], top_width_m=[0.03, 0.07], top_lowering_m=[0.004, 0.0],
        top_crown_radius_m=[0.3, 0.3], head_width_m=[0.03, 0.07], head_cut_m=[0.004, 0.0],
        foot_width_m=[0.09, 0.15], head_planing_bottom_z_m=tf + wh, base_outline_m=base,
    )
    x = 0.25
    hwx, cut, fwx = 0.03 + 0.04 * x, 0.004 * (1 - x), 0.09 + 0.06 * x
    parts = [(fwx, tf, tf / 2), (tw, wh, tf + wh / 2), (hwx, hh - cut, tf + wh + (hh - cut) / 2)]
    a = sum(b * t for b, t, _ in parts)
    zc = sum(b * t * z for b, t, z in parts) / a
    iv = sum(b * t**3 / 12 + b * t * (z - zc) ** 2 for b, t, z in parts)
    il = sum(t * b**3 / 12 for b, t, _ in parts)
    # ∫ Q²/b dz with piecewise-constant b: Q(z) = Q_top_of_part + b (e_top² − e²)/2, e = z − zc
    j = 0.0
    q_above = 0.0
    for b, t, z in reversed(parts):
        e1, e0 = z + t / 2 - zc, z - t / 2 - zc
        # ∫_{e0}^{e1} (q_above + b (e1² − e²)/2)² / b de, expanded
        c0 = q_above + b * e1**2 / 2
        c2 = -b / 2
        j += (c0**2 * (e1 - e0) + 2 * c0 * c2 * (e1**3 - e0**3) / 3 + c2**2 * (e1**5 - e0**5) / 5) / b
        q_above += b * (e1**2 - e0**2) / 2
    s = g.section_at(x)
    assert s.area_m2 == pytest.approx(a, rel=1e-12)
    assert s.centroid_height_m == pytest.approx(zc, rel=1e-12)
    assert s.i_vertical_m4 == pytest.approx(iv, rel=1e-12)
    assert s.i_lateral_m4 == pytest.approx(il, rel=1e-12)
    assert s.shear_area_vertical_m2 == pytest.approx(iv**2 / j, rel=1e-10)
    assert s.head_width_m == pytest.approx(hwx, rel=1e-12)
    assert s.foot_width_m == pytest.approx(fwx, rel=1e-12)
    assert s.height_m == pytest.approx(H - cut, rel=1e-12)


def test_sections_along_matches_exact_sections(geom):
    """Cached piecewise-cubic values agree with exact sections (rel. < 3e-4; measured
    ≈ 1e-4 at worst); the time of 1000 stations with the cache build (budget 1 s) is
    measured by benchmarks/components.py."""
    g = PointRailGeometry.from_file(ESTIMATE)  # fresh instance: no cache yet
    x = np.linspace(0.0, 2.0, 1000)
    d = g.sections_along(x)
    assert set(d) == set(SECTION_FIELDS) and d["area_m2"].shape == x.shape
    xs = np.random.default_rng(1).uniform(0.0, g.transition_length_m, 12)
    dd = g.sections_along(xs)
    for i, xi in enumerate(xs):
        s = geom.section_at(xi)
        for f in SECTION_FIELDS:
            assert dd[f][i] == pytest.approx(getattr(s, f), rel=3e-4), (f, xi)
    at_stations = g.sections_along(g.x_m)
    s0 = geom.section_at(0.0)
    assert at_stations["area_m2"][0] == pytest.approx(s0.area_m2, rel=1e-12)


def test_tip_section_is_planed(geom):
    """At the tip: head width, lowered height and foot width are the table's values."""
    s = geom.section_at(0.0)
    assert s.head_width_m == pytest.approx(0.010, rel=1e-12)
    assert s.height_m == pytest.approx(0.176 - 0.004, rel=1e-12)
    assert s.foot_width_m == pytest.approx(0.0665, rel=1e-12)
    o = geom.outline_at(0.0)
    assert np.abs(o[o[:, 1] > geom.head_planing_bottom_z_m + 1e-9, 0]).max() == pytest.approx(0.005)


# --------------------------------------------------------------------------- files
def test_file_round_trip(geom, tmp_path):
    p = geom.to_file(tmp_path / "pr.toml")
    back = PointRailGeometry.from_file(p)
    for f in TABLE_FIELDS:
        np.testing.assert_array_equal(getattr(back, f), getattr(geom, f))
    for f in ("crossing_number", "tip_offset_m", "head_planing_bottom_z_m"):
        assert getattr(back, f) == getattr(geom, f)
    assert back.base_outline_m is None
    custom = PointRailGeometry(**{f: getattr(geom, f) for f in TABLE_FIELDS},
                               base_outline_m=chn60_outline()[::-1])
    back2 = PointRailGeometry.from_file(custom.to_file(tmp_path / "c.toml"))
    np.testing.assert_array_equal(back2.base_outline_m, custom.base_outline_m)


def _write(tmp_path, geom, edit):
    text = (tmp_path / "ok.toml")
    geom.to_file(text)
    s = text.read_text()
    s = edit(s)
    bad = tmp_path / "bad.toml"
    bad.write_text(s)
    return bad


def _replace_list(s, key, values):
    lines = s.splitlines()
    out, skip = [], False
    for ln in lines:
        if ln.startswith(f"{key} = "):
            out.append(f"{key} = [{', '.join(values)}]")
            skip = not ln.rstrip().endswith("]")
            continue
        if skip:
            skip = not ln.strip().startswith("]")
            continue
        out.append(ln)
    return "\n".join(out) + "\n"


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda s: _replace_list(s, "x_m", ["0", "0.1", "0.1"] + [str(v) for v in range(1, 9)]),
         ["x_m", "strictly increasing"]),
        (lambda s: _replace_list(s, "top_width_m", ["-0.01"] + ["0.073"] * 10), ["top_width_m[0]", "> 0"]),
        (lambda s: _replace_list(s, "foot_width_m", ["nan"] + ["0.15"] * 10), ["foot_width_m[0]", "finite"]),
        (lambda s: _replace_list(s, "head_cut_m", ["0.0"] * 3), ["head_cut_m", "3 values"]),
        (lambda s: _replace_list(s, "head_cut_m", ["0.001"] * 11), ["head_cut_m", "full section"]),
        (lambda s: s.replace("top_crown_radius_m = ", "top_crown_radios_m = "),
         ["top_crown_radios_m", "did you mean", "top_crown_radius_m"]),
        (lambda s: s.replace("tip_offset_m = ", "# tip_offset_m = "), ["missing key", "tip_offset_m"]),
        (lambda s: s.replace("crossing_number = 18.0", "crossing_number = 0.5"), ["crossing_number", "range"]),
        (lambda s: s + "\n[point_rail.oops]\n", ["oops"]),
        (lambda s: s.replace("[point_rail]", "[point_rail"), ["not valid TOML"]),
    ],
)
def test_bad_files_give_one_line_errors(geom, tmp_path, edit, words):
    bad = _write(tmp_path, geom, edit)
    with pytest.raises(ParameterError) as exc:
        PointRailGeometry.from_file(bad)
    msg = str(exc.value)
    assert "\n" not in msg and "bad.toml" in msg
    for w in words:
        assert w in msg


def test_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="file not found"):
        PointRailGeometry.from_file(tmp_path / "nope.toml")


def test_sections_along_the_drawing_geometry_match_exact_sections():
    """The default (drawing, PCHIP) geometry: the cached piecewise cubics agree with exact
    sections at random stations (rel. < 3e-4)."""
    g = PointRailGeometry.from_file()
    xs = np.random.default_rng(2).uniform(0.0, g.transition_length_m, 12)
    dd = g.sections_along(xs)
    for i, xi in enumerate(xs):
        s = g.section_at(xi)
        for f in SECTION_FIELDS:
            assert dd[f][i] == pytest.approx(getattr(s, f), rel=3e-4), (f, xi)
