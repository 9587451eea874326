"""Wheel and rail profiles and the profile contact tables (issue 11).

Independent references: the published flange dimensions of LMA/LM (measured on the
loaded spline, not taken from the construction), the analytic cone (Δr = 2λy), and the
two-circle contact law (a concave wheel arc R_w on a crown R_r: Δr = 2λ R_w/(R_w − R_r) y).
"""
import math

import numpy as np
import pytest

from highfidelity.contact.tables import GRID_Y_M, rail_heads_at, tabulate_rail
from highfidelity.contact.frog_geometry import equivalent_conicity
from highfidelity.params import ParameterError
from highfidelity.geometry.point_rail import PointRailGeometry
from highfidelity.geometry.profiles import (
    LMA_DIMENSIONS_MM, RailHead, WheelProfile, flange_dimensions_mm, reconstruct_wheel,
    wheel_profile,
)

TAPE = 0.7465
R0 = 0.43


def _delta_r(wheel):
    head, cy = rail_heads_at("plain", 0.0, None)
    left = tabulate_rail(head, cy, -1.0, wheel, TAPE, R0)[3]
    right = tabulate_rail(head, -cy, 1.0, wheel, TAPE, R0)[3]
    return right - left


@pytest.mark.parametrize("name", ["lma", "lm"])
def test_packaged_wheels_have_the_published_flange(name):
    """TB/T 449 LM/LMA: flange height 27 mm, thickness 32 mm (10 mm below the datum);
    qR (EN 15313) ≥ 6.5 mm.  Measured on the packaged CSV through its spline."""
    d = flange_dimensions_mm(wheel_profile(name))
    assert d["flange_height_mm"] == pytest.approx(27.0, abs=0.05)
    assert d["flange_thickness_mm"] == pytest.approx(32.0, abs=0.05)
    assert d["qr_mm"] > 6.5


def test_packaged_csv_is_what_the_reconstruction_writes():
    """The data file and the generator agree (regenerate: python -m highfidelity.geometry.profiles)."""
    pts = reconstruct_wheel(LMA_DIMENSIONS_MM)
    w = wheel_profile("lma")
    assert np.allclose(w.s_m, pts[:, 0], atol=1e-7) and np.allclose(w.h_m, pts[:, 1], atol=1e-8)


def test_cone_gives_the_analytic_rolling_radius_difference():
    """Cone of slope λ on the R300 crown: Δr(y) = 2 λ y exactly, equivalent conicity λ."""
    lam = 1 / 40
    dr = _delta_r(WheelProfile.cone(lam))
    small = np.abs(GRID_Y_M) <= 0.003
    assert np.allclose(dr[small], 2 * lam * GRID_Y_M[small], atol=2e-7)
    assert equivalent_conicity(GRID_Y_M, dr) == pytest.approx(lam, rel=1e-3)


def test_concave_arc_on_crown_follows_the_two_circle_law():
    """A hollow wheel arc (radius R_w, slope λ at the tape circle) on the R300 crown: the
    contact slides along both circles and Δr = 2 λ R_w / (R_w − R_r) y for small y."""
    lam, rw, rr = 1 / 40, 0.6, 0.3
    s = np.linspace(-0.03, 0.03, 601)
    cs = lam * rw / math.sqrt(1 + lam * lam)  # centre below, so that h'(0) = λ
    ch = -math.sqrt(rw * rw - cs * cs)
    h = ch + np.sqrt(rw * rw - (s - cs) ** 2)
    dr = _delta_r(WheelProfile("arc", s, h - h[300]))
    expect = lam * rw / (rw - rr)
    assert equivalent_conicity(GRID_Y_M, dr, amplitude_m=0.001) == pytest.approx(expect, rel=0.03)


def test_rail_head_arcs():
    """CHN60 running top: crown R300 at the centre, R80 shoulder, R13 corner (drawing)."""
    r = RailHead()
    assert r.curvature_per_m(np.array([0.0]))[0] == pytest.approx(1 / 0.3, rel=1e-6)
    assert r.curvature_per_m(np.array([-0.02]))[0] == pytest.approx(1 / 0.08, rel=1e-6)
    assert r.curvature_per_m(np.array([-0.033]))[0] == pytest.approx(1 / 0.013, rel=1e-6)
    assert r.z(np.array([0.0]))[0] == 0.0
    planed = RailHead(top_width_m=0.03, lowering_m=0.002)
    y = np.linspace(planed.y_min_m, planed.y_max_m - 1e-5, 2001)
    z = planed.z(y)
    assert np.all(z <= -0.002 + 1e-12) and np.all(np.abs(np.diff(z)) < 2e-4)  # continuous


def test_drawing_geometry_is_interpolated_shape_preserving():
    """PCHIP: through every station, monotone between them, no overshoot of the lowering."""
    from pathlib import Path

    g = PointRailGeometry.from_file(Path(__file__).parents[2] / "highfidelity/data/point_rail.toml")
    assert g.interpolation == "pchip"
    assert np.allclose(g.top_lowering_at(g.x_m), g.top_lowering_m)
    x = np.linspace(0, g.x_m[-1], 3001)
    low = g.top_lowering_at(x)
    assert np.all(np.diff(low) <= 1e-15) and low.min() >= 0.0
    assert np.all(np.diff(g.top_width_at(x)) >= 0.0)
    with pytest.raises(ParameterError, match="point_rail.interpolation"):
        PointRailGeometry(**{k: getattr(g, k) for k in ("x_m", "top_width_m", "top_lowering_m",
                                                         "top_crown_radius_m", "head_width_m",
                                                         "head_cut_m", "foot_width_m")},
                          interpolation="cubic")


def test_unknown_wheel_profile_is_one_line():
    with pytest.raises(ParameterError, match="vehicle.wheel_profile"):
        wheel_profile("lmaa")
