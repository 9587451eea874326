"""The wing rail's running top in the frog against the drawing (issue 11).

Reference: the wing-rail sections of drawing 07(009) (the long point rail's frog of the
Chinese No. 18 high-speed turnout) as listed, numbers only, in the public research code
github zzh158shallow-tech/JBG_SDITT (SDITT-RW-FT-250728/WRProfile-07(009)-1_18/
07(009)-zgyg-20200509/07(009)-zgyg-20200509-cxg-40.txt and -cxg-50.txt: the wing section
where the point rail's top is 40 and 50 mm wide; the -50 section is the -40 one moved by
exactly 10 mm).  In that listing's frame the gauge line lies 35.5 mm gauge-side of the
point rail's head centre, the wing rail's gauge face (23 mm below the top) at +3.452 mm
at w = 40 mm, i.e. 38.952 mm outward of the gauge line.  Below: the listed depth of the
wing top below the running plane at distances d from that gauge face, over the part of
the top that can carry a wheel (0–2.2 mm below the crown).
"""
import numpy as np
import pytest

from highfidelity.contact.tables import GAUGE_M, rail_heads_at, wing_offset_m, wing_top_offset_m
from highfidelity.geometry.point_rail import PointRailGeometry

#: (d from the wing rail's gauge face, mm; depth below the running plane, mm)
DRAWING_WING_TOP_MM = np.array([
    (4.624, 2.195), (6.558, 1.799), (8.618, 1.432), (11.548, 1.004), (13.623, 0.768),
    (16.578, 0.526), (21.624, 0.264), (26.564, 0.091), (31.618, 0.002), (34.348, -0.011),
])
#: gauge face of the listed wing section, outward of the gauge line, at w = 40 mm
DRAWING_WING_FACE_AT_W40_MM = 38.952


def _model_depth_mm(geom, x_m, face_from_gauge_line_mm):
    head, centre = rail_heads_at("wing", x_m, geom)
    y_track = GAUGE_M / 2.0 + (face_from_gauge_line_mm + DRAWING_WING_TOP_MM[:, 0]) * 1e-3
    return -head.z(y_track - centre) * 1e3


@pytest.mark.parametrize("width_mm", [40.0, 50.0])
def test_wing_top_matches_drawing_sections(width_mm):
    """The packaged geometry's wing top (CHN60 top moved by wing_top_inset_m) reproduces
    the drawing's listed wing section within 0.1 mm rms and 0.2 mm at any point."""
    geom = PointRailGeometry.from_file()
    x = {40.0: 0.923, 50.0: 1.225}[width_mm]  # drawing stations of those top widths
    assert float(geom.top_width_at(x)) * 1e3 == pytest.approx(width_mm, abs=1e-6)
    face = DRAWING_WING_FACE_AT_W40_MM + (width_mm - 40.0)
    err = _model_depth_mm(geom, x, face) - DRAWING_WING_TOP_MM[:, 1]
    assert np.sqrt(np.mean(err ** 2)) < 0.10, err
    assert np.abs(err).max() < 0.20, err


def test_plain_chn60_wing_is_far_from_the_drawing():
    """The former estimate (a plain CHN60 head with its gauge face on the point rail's
    top-width line, inset 0) misses the listed section by more than 1 mm near the wing's
    gauge side — the reason the inset is there."""
    geom = PointRailGeometry.from_file()
    plain = _with_inset(geom, 0.0)
    err = _model_depth_mm(plain, 0.923, DRAWING_WING_FACE_AT_W40_MM) - DRAWING_WING_TOP_MM[:, 1]
    assert np.abs(err).max() > 1.0


def _with_inset(geom, inset):
    import dataclasses

    return dataclasses.replace(geom, wing_top_inset_m=inset)


def test_wing_top_offset_is_continuous_and_never_inside_the_gauge_line():
    """C¹ blend: no step in the offset or its slope along x (checked on a 0.1 mm grid
    against the largest change an exact C¹ function of this slope can make), and the
    offset equals the face offset minus the inset where that is clear of the blend.  Up to
    x = 1.8 m: the face follows the point rail's top width, whose table ends at the full
    width (x = 1.86 m) with its last slope (a kink there, under a wheel that the point
    rail carries alone)."""
    geom = PointRailGeometry.from_file()
    x = np.arange(-0.5, 1.8, 1e-4)
    o = wing_top_offset_m(x, geom)
    assert o.min() >= 0.0
    step = np.abs(np.diff(o))
    assert step.max() < 1e-4 * 0.04  # slope below 40 mm/m everywhere: no jump
    slope = np.diff(o) / 1e-4
    assert np.abs(np.diff(slope)).max() < 2e-3  # the slope changes smoothly
    far = wing_offset_m(x, geom) - geom.wing_top_inset_m > 2e-3
    assert np.allclose(o[far], wing_offset_m(x, geom)[far] - geom.wing_top_inset_m)
    zero_inset = _with_inset(geom, 0.0)
    assert np.array_equal(wing_top_offset_m(x, zero_inset), wing_offset_m(x, zero_inset))


def test_wing_top_inset_is_validated():
    geom = PointRailGeometry.from_file()
    from highfidelity.params import ParameterError

    with pytest.raises(ParameterError, match="wing_top_inset_m"):
        _with_inset(geom, -0.001)
    with pytest.raises(ParameterError, match="wing_top_inset_m"):
        _with_inset(geom, 0.05)
