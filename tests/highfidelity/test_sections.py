"""Tests of polygon section properties, half-plane clipping and the CHN60 outline."""
from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.path import Path as MplPath
from scipy.integrate import quad

from highfidelity.params import ParameterError
from highfidelity.geometry.sections import (
    CHN60_PUBLISHED,
    SECTION_FIELDS,
    build_chn60_outline,
    chn60,
    chn60_outline,
    clip_outline,
    polygon_properties,
)


def rect(b, h, y0=0.0, z0=0.0):
    return np.array([[y0, z0], [y0 + b, z0], [y0 + b, z0 + h], [y0, z0 + h]])


def rotate(p, theta):
    c, s = math.cos(theta), math.sin(theta)
    return p @ np.array([[c, s], [-s, c]])


def jourawski_kappa(b_of_z, z0, z1, breaks=()):
    """Independent oracle: κ = I²/(A ∫Q²/b dz) by adaptive quadrature of an analytic b(z)."""
    pts = sorted(set([z0, z1, *breaks]))
    opts = dict(points=pts[1:-1] or None, limit=200, epsabs=1e-15, epsrel=1e-10)
    area = quad(b_of_z, z0, z1, **opts)[0]
    zc = quad(lambda z: z * b_of_z(z), z0, z1, **opts)[0] / area
    inertia = quad(lambda z: (z - zc) ** 2 * b_of_z(z), z0, z1, **opts)[0]

    def q(z):
        return quad(lambda s: (s - zc) * b_of_z(s), z, z1, **opts)[0]

    j = quad(lambda z: q(z) ** 2 / b_of_z(z), z0, z1, **opts)[0]
    return inertia**2 / (area * j), area, zc, inertia


# --------------------------------------------------------------------------- closed forms
def test_rectangle_closed_form_and_kappa_five_sixths():
    """Rectangle b×h: A = bh, I = bh³/12, hb³/12 (closed form); κ = 5/6 for Jourawski
    shear energy (Timoshenko & Gere §11; Cowper 1966)."""
    b, h = 0.10, 0.30
    s = polygon_properties(rect(b, h, 0.2, 0.0))
    assert s.area_m2 == pytest.approx(b * h, rel=1e-14)
    assert s.centroid_height_m == pytest.approx(h / 2, rel=1e-14)
    assert s.i_vertical_m4 == pytest.approx(b * h**3 / 12, rel=1e-12)
    assert s.i_lateral_m4 == pytest.approx(h * b**3 / 12, rel=1e-12)
    assert s.shear_coefficient_vertical == pytest.approx(5 / 6, abs=1e-3)
    assert s.shear_coefficient_lateral == pytest.approx(5 / 6, abs=1e-3)
    assert abs(s.shear_coefficient_vertical - 5 / 6) < 1e-12  # exact, not just within 1e-3
    assert (s.height_m, s.head_width_m, s.foot_width_m) == pytest.approx((h, b, b), rel=1e-14)


def test_triangle_closed_form_and_quadrature_kappa():
    """Right triangle legs a (base), h: A = ah/2, z_c = h/3, I = a h³/36, h a³/36 (closed
    form); κ from adaptive quadrature of the analytic chord width b(z) = a(1 − z/h)."""
    a, h = 0.6, 0.9
    s = polygon_properties(np.array([[0.0, 0.0], [a, 0.0], [0.0, h]]))
    assert s.area_m2 == pytest.approx(a * h / 2, rel=1e-13)
    assert s.centroid_height_m == pytest.approx(h / 3, rel=1e-13)
    assert s.i_vertical_m4 == pytest.approx(a * h**3 / 36, rel=1e-12)
    assert s.i_lateral_m4 == pytest.approx(h * a**3 / 36, rel=1e-12)
    kappa, *_ = jourawski_kappa(lambda z: a * (1 - z / h), 0.0, h)
    assert s.shear_coefficient_vertical == pytest.approx(kappa, rel=1e-8)
    kappa_l, *_ = jourawski_kappa(lambda y: h * (1 - y / a), 0.0, a)
    assert s.shear_coefficient_lateral == pytest.approx(kappa_l, rel=1e-8)


def test_l_section_against_composite_rectangles():
    """L-section: centroid and centroidal I by parallel-axis composition of two rectangles."""
    # vertical leg 0.02 x 0.15, horizontal leg 0.10 x 0.02 at the bottom
    p = np.array([[0, 0], [0.10, 0], [0.10, 0.02], [0.02, 0.02], [0.02, 0.15], [0, 0.15]], float)
    parts = [(0.02, 0.13, 0.01, 0.02 + 0.065), (0.10, 0.02, 0.05, 0.01)]  # b, h, y_c, z_c
    a = sum(b * h for b, h, _, _ in parts)
    yc = sum(b * h * y for b, h, y, _ in parts) / a
    zc = sum(b * h * z for b, h, _, z in parts) / a
    iv = sum(b * h**3 / 12 + b * h * (z - zc) ** 2 for b, h, _, z in parts)
    il = sum(h * b**3 / 12 + b * h * (y - yc) ** 2 for b, h, y, _ in parts)
    s = polygon_properties(p)
    assert s.area_m2 == pytest.approx(a, rel=1e-13)
    assert s.centroid_height_m == pytest.approx(zc, rel=1e-13)
    assert s.i_vertical_m4 == pytest.approx(iv, rel=1e-12)
    assert s.i_lateral_m4 == pytest.approx(il, rel=1e-12)


def test_i_section_kappa_against_quadrature():
    """Symmetric I-section: κ_z and κ_y from quadrature of the piecewise analytic b(z)."""
    bf, tf, tw, hw = 0.15, 0.03, 0.016, 0.10
    h = hw + 2 * tf
    p = np.array([
        [-bf / 2, 0], [bf / 2, 0], [bf / 2, tf], [tw / 2, tf], [tw / 2, tf + hw], [bf / 2, tf + hw],
        [bf / 2, h], [-bf / 2, h], [-bf / 2, tf + hw], [-tw / 2, tf + hw], [-tw / 2, tf], [-bf / 2, tf],
    ])

    def b(z):
        return bf if (z < tf or z > tf + hw) else tw

    def c(y):  # vertical chord at lateral position y
        return 2 * tf + (hw if abs(y) < tw / 2 else 0.0)

    kz, a, zc, iz = jourawski_kappa(b, 0.0, h, breaks=(tf, tf + hw))
    ky, _, _, iy = jourawski_kappa(c, -bf / 2, bf / 2, breaks=(-tw / 2, tw / 2))
    s = polygon_properties(p)
    assert s.area_m2 == pytest.approx(a, rel=1e-10)
    assert s.i_vertical_m4 == pytest.approx(iz, rel=1e-9)
    assert s.shear_coefficient_vertical == pytest.approx(kz, rel=1e-7)
    assert s.shear_coefficient_lateral == pytest.approx(ky, rel=1e-7)
    assert s.shear_area_vertical_m2 < tw * h * 1.2  # web carries the vertical shear


def test_circle_converges_to_known_values_at_second_order():
    """Regular n-gon → circle: A → πr², I → πr⁴/4 with error ∝ n⁻² (fitted rate), and the
    Jourawski shear coefficient → 9/10 (form factor 10/9 of a solid circle, Timoshenko & Gere)."""
    r = 0.05
    ns = np.array([64, 128, 256, 512])
    err_a, err_i = [], []
    for n in ns:
        t = 2 * np.pi * np.arange(n) / n
        s = polygon_properties(np.c_[r * np.cos(t), r + r * np.sin(t)])
        err_a.append(abs(s.area_m2 - np.pi * r**2) / (np.pi * r**2))
        err_i.append(abs(s.i_vertical_m4 - np.pi * r**4 / 4) / (np.pi * r**4 / 4))
    assert np.polyfit(np.log(ns), np.log(err_a), 1)[0] == pytest.approx(-2.0, abs=0.05)
    assert np.polyfit(np.log(ns), np.log(err_i), 1)[0] == pytest.approx(-2.0, abs=0.05)
    assert s.shear_coefficient_vertical == pytest.approx(0.9, abs=1e-3)
    assert s.shear_coefficient_lateral == pytest.approx(0.9, abs=1e-3)


# --------------------------------------------------------------------------- invariances
def test_orientation_closing_and_translation_invariance():
    """Reversed vertex order, a repeated closing vertex and a translation change nothing."""
    p = chn60_outline()
    base = polygon_properties(p)
    for q in (p[::-1], np.vstack([p, p[:1]]), p + np.array([0.3, -0.2])):
        s = polygon_properties(q)
        for f in SECTION_FIELDS:
            assert getattr(s, f) == pytest.approx(getattr(base, f), rel=1e-9, abs=1e-15), f


def test_rotation_invariance():
    """Rotating by 90° swaps the vertical and lateral properties; by θ the second moments
    follow Mohr's transformation I(θ) = I_v cos²θ + I_l sin²θ (symmetric section)."""
    p = rect(0.07, 0.18)
    s = polygon_properties(p)
    r = polygon_properties(rotate(p, np.pi / 2))
    assert r.i_vertical_m4 == pytest.approx(s.i_lateral_m4, rel=1e-12)
    assert r.i_lateral_m4 == pytest.approx(s.i_vertical_m4, rel=1e-12)
    assert r.shear_area_vertical_m2 == pytest.approx(s.shear_area_lateral_m2, rel=1e-12)
    th = 0.4
    q = polygon_properties(rotate(p, th))
    assert q.area_m2 == pytest.approx(s.area_m2, rel=1e-13)
    assert q.i_vertical_m4 == pytest.approx(
        s.i_vertical_m4 * math.cos(th) ** 2 + s.i_lateral_m4 * math.sin(th) ** 2, rel=1e-12)
    assert q.i_lateral_m4 == pytest.approx(
        s.i_vertical_m4 * math.sin(th) ** 2 + s.i_lateral_m4 * math.cos(th) ** 2, rel=1e-12)


# --------------------------------------------------------------------------- clipping
def test_clip_outline_half_planes():
    """Sutherland–Hodgman against hand results: square cut by a vertical line and by the
    diagonal; no-op and empty cases; the result is counter-clockwise."""
    sq = rect(1.0, 1.0)
    c = clip_outline(sq, (1.0, 0.0), 0.3)
    assert polygon_properties(c).area_m2 == pytest.approx(0.3, rel=1e-14)
    d = clip_outline(sq[::-1], (1.0, 1.0), 1.0)  # y + z <= 1: lower-left triangle
    assert polygon_properties(d).area_m2 == pytest.approx(0.5, rel=1e-14)
    assert polygon_properties(d).centroid_height_m == pytest.approx(1 / 3, rel=1e-13)
    assert 0.5 * np.sum(d[:, 0] * np.roll(d[:, 1], -1) - np.roll(d[:, 0], -1) * d[:, 1]) > 0
    np.testing.assert_array_equal(clip_outline(sq, (0.0, 1.0), 5.0), sq)
    assert clip_outline(sq, (0.0, 1.0), -1.0).shape == (0, 2)


def test_clip_nonconvex_keeps_integrals():
    """Cutting a U-shape above its bottom leaves two prongs joined by zero-area edges: the
    area and moments still equal those of the two prongs (composite rectangles)."""
    u = np.array([[0, 0], [3, 0], [3, 2], [2, 2], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    c = clip_outline(u, (0.0, -1.0), -1.5)  # keep z >= 1.5
    s = polygon_properties(c)
    assert s.area_m2 == pytest.approx(2 * 0.5, rel=1e-13)
    assert s.i_lateral_m4 == pytest.approx(2 * (0.5 / 12 + 0.5 * 1.0**2), rel=1e-12)


# --------------------------------------------------------------------------- CHN60
def test_chn60_csv_matches_the_drawing_construction():
    """The shipped CSV is what build_chn60_outline() makes from the drawing dimensions."""
    np.testing.assert_allclose(chn60_outline(), build_chn60_outline(), atol=1e-9, rtol=0)


def test_chn60_against_published_properties():
    """CHN60 vs GB/T 2585 published values: A = 77.45 cm², z_c = 81 mm, I_v = 3217 cm⁴,
    I_l = 524 cm⁴, height 176, foot 150, head 73 mm.

    Measured with the drawing dimensions of CHN60_DRAWING_MM: A +2.1 %, I_v +2.1 %,
    z_c +0.2 %, I_l +0.4 % (the unsourced fillet radii / foot details are the suspects;
    see the CSV header).  Tolerances: 2.5 % on A and I_v, 1 % on z_c and I_l.
    """
    s, ref = chn60(), CHN60_PUBLISHED
    assert s.area_m2 == pytest.approx(ref["area_m2"], rel=0.025)
    assert s.i_vertical_m4 == pytest.approx(ref["i_vertical_m4"], rel=0.025)
    assert s.centroid_height_m == pytest.approx(ref["centroid_height_m"], rel=0.01)
    assert s.i_lateral_m4 == pytest.approx(ref["i_lateral_m4"], rel=0.01)
    assert s.height_m == pytest.approx(0.176, abs=1e-9)
    assert s.foot_width_m == pytest.approx(0.150, abs=1e-9)
    assert s.head_width_m == pytest.approx(0.073, abs=5e-4)  # R4 fillet at the widest point
    y = chn60_outline()[:, 0]
    assert y.max() == pytest.approx(-y.min(), abs=1e-12)  # symmetric


def test_chn60_arc_discretisation_converged():
    """Halving the chord error (sagitta) changes A and I by < 1e-4: the arcs are fine enough."""
    a = polygon_properties(build_chn60_outline(sagitta_mm=0.002))
    b = polygon_properties(build_chn60_outline(sagitta_mm=0.0005))
    for f in ("area_m2", "i_vertical_m4", "i_lateral_m4", "shear_area_vertical_m2"):
        assert getattr(a, f) == pytest.approx(getattr(b, f), rel=1e-4)


def test_chn60_against_raster_integration():
    """Independent check on the real shape: rasterise CHN60 on a 0.25 mm grid
    (matplotlib point-in-polygon), integrate A, z_c, I and the Jourawski integrals by sums."""
    p = chn60_outline()
    h = 2.5e-4
    ys = np.arange(-0.075 + h / 2, 0.075, h)
    zs = np.arange(h / 2, 0.176, h)
    yy, zz = np.meshgrid(ys, zs)
    inside = MplPath(p).contains_points(np.c_[yy.ravel(), zz.ravel()]).reshape(yy.shape)
    da = h * h
    a = inside.sum() * da
    zc = (zz * inside).sum() * da / a
    yc = (yy * inside).sum() * da / a
    iv = ((zz - zc) ** 2 * inside).sum() * da
    il = ((yy - yc) ** 2 * inside).sum() * da

    def kappa(mask, coord, c0, inertia):  # rows of `mask` are slices
        b = mask.sum(axis=1) * h
        m = ((coord - c0) * mask).sum(axis=1) * da
        q = np.cumsum(m[::-1])[::-1] - 0.5 * m  # first moment of the part beyond mid-slice
        ok = b > 0
        return inertia**2 / (a * np.sum(q[ok] ** 2 / b[ok]) * h)

    kv = kappa(inside, zz, zc, iv)
    kl = kappa(inside.T, yy.T, yc, il)
    s = chn60()
    assert s.area_m2 == pytest.approx(a, rel=2e-3)
    assert s.centroid_height_m == pytest.approx(zc, rel=2e-3)
    assert s.i_vertical_m4 == pytest.approx(iv, rel=3e-3)
    assert s.i_lateral_m4 == pytest.approx(il, rel=3e-3)
    assert s.shear_coefficient_vertical == pytest.approx(kv, rel=5e-3)
    assert s.shear_coefficient_lateral == pytest.approx(kl, rel=5e-3)


# --------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "bad, word",
    [
        (np.zeros((5, 3)), "shape"),
        (np.array([[0, 0], [1, 0], [np.nan, 1]]), "NaN"),
        (np.array([[0, 0], [1, 0]]), "at least 3"),
        (np.array([[0, 0], [1, 0], [2, 0]]), "zero area"),
        ("abc", "array"),
    ],
)
def test_bad_outlines_give_one_line_errors(bad, word):
    with pytest.raises(ParameterError) as exc:
        polygon_properties(bad)
    assert word in str(exc.value) and "\n" not in str(exc.value)


def test_clip_rejects_bad_normal():
    with pytest.raises(ParameterError, match="normal"):
        clip_outline(rect(1, 1), (0.0, 0.0), 0.0)
