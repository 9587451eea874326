"""The conical-tread contact model (``SolverSettings.contact_model = "cone"``).

The contact model the shipped datasets were made with, kept as the simplification to
compare the profile model (:mod:`highfidelity.contact.tables`) against.

Wheel–rail contact geometry along the frog, tabulated once per turnout and vehicle.

Which rails a wheel can touch, where their contact lines lie laterally, how far each
rail's top lies below the running level, and the Hertz and Kalker constants of each
contact — all as tables on a uniform x grid (:data:`GRID_DX_M`), so the time loop only
interpolates (DESIGN §3.3: "tabulated once per turnout, not searched every step").

Geometry model (stated assumptions):

* Wheels have a conical tread of conicity λ (the vehicle's ``wheel_conicity``): the
  rolling radius at lateral distance s outward from the tape circle is r0 − λ s, and the
  tread surface there is λ s higher than at the tape circle.  Flange contact is not
  modelled (straight through route; the solver reports the lateral wheelset excursion).
* A cone of slope λ touches a rail top of crown radius R where the crown's slope is λ:
  R·λ from the top's centre toward the track centre, but never closer than
  :data:`EDGE_MARGIN_M` to the top's gauge-side edge (narrow point-rail tops).  So on
  plain track both wheels of a centred wheelset touch at the same rolling radius.
* The far-side wheel rolls on the plain rail, its head centred at −(gauge/2 + 36.5 mm).
* The frog-side wheel rolls on the through-side wing rail, then on the point rail.  The
  point rail is closed against the wing rail; its gauge face lies on the gauge line
  (y = +gauge/2) and its running top, of width w(x), is centred at gauge/2 + w/2.  The
  wing rail's gauge face rests against the point rail's head, so the wing rail's contact
  line moves outward by the point rail's head width — before the actual tip by the
  crossing angle from the theoretical point — and the wheel meets it ever further out on
  its tread, ever higher: that, with the point rail top rising (``top_lowering_m`` → 0),
  is the load transfer.  A wing-rail contact beyond the tread's usable width
  (:data:`TREAD_OUTER_M` outward of the tape circle) is not possible.
* Wheel and rail steel in the Hertz contact: one effective modulus E with
  2/E = 1/E_wheel + 1/E_rail (E* of two identical-ν bodies), ν of the wheel.
* Hertz constants per station from the wheel rolling radius and the rail's transverse
  crown radius (wheel transverse radius ∞ for a cone); Kalker's C11, C22, C23 from the
  ellipse's a/b.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.point_rail import PointRailGeometry
from ..track.model import TrackModel
from ..vehicle.model import Vehicle
from .arrays import CONTACT_CONE, CONTACT_RAILS, ContactArrays, rail_node_arrays, wheel_rail_candidates
from .hertz import hertz_constants
from .kalker import kalker_coefficients

__all__ = ["ConeContactGeometry", "build_cone_contact_geometry", "CONTACT_RAILS", "GRID_DX_M",
           "GAUGE_M", "TREAD_OUTER_M", "RAIL_CROWN_RADIUS_M"]

GRID_DX_M = 0.005
GAUGE_M = 1.435
#: Usable tread outward of the tape circle (wheel width 135 mm, tape circle 70 mm from
#: the inner face → ≈ 65 mm; 5 mm kept for the chamfer).
TREAD_OUTER_M = 0.060
#: Transverse crown radius of the full CHN60 head (GB/T 2585 drawing: R300 top).
RAIL_CROWN_RADIUS_M = 0.300
#: Half width of the full CHN60 head.
HEAD_HALF_WIDTH_M = 0.0365
#: Closest approach of the contact point to the edge of a rail's running top.
EDGE_MARGIN_M = 0.002


def _contact_offset_m(top_width_m, crown_radius_m, conicity: float):
    """Distance of the contact point from the top's centre toward the track centre."""
    return np.minimum(np.asarray(crown_radius_m) * conicity,
                      np.maximum(0.0, 0.5 * np.asarray(top_width_m) - EDGE_MARGIN_M))


@dataclass(frozen=True)
class ConeContactGeometry:
    """Tabulated contact geometry plus the kernel arrays built from it."""

    arrays: ContactArrays
    labels: tuple[str, ...]  # one per candidate
    grid_x_m: dict[str, np.ndarray]
    y_line_m: dict[str, np.ndarray]
    lowering_m: dict[str, np.ndarray]
    conicity: float
    tape_half_m: float

    def static_terms(self, candidate: int, x_m: float) -> tuple[float, float, float]:
        """(y_c, unloaded gap, vertical Hertz constant) of a centred wheelset at x."""
        cg = self.arrays
        r = cg.cand_rail[candidate]
        g0 = cg.g_off[r] + int(round((x_m - cg.g_x0[r]) / cg.g_dx))
        yc = float(cg.g_yline[g0])
        gap = float(cg.g_lower[g0] + self.conicity * (cg.cand_side[candidate] * yc - self.tape_half_m))
        return yc, gap, float(cg.g_ch[g0])

    def profile_gap_m(self, rail: str, side_sign: float, conicity: float, tape_half_m: float):
        """Unloaded vertical gap λ s + lowering between a centred wheel and ``rail``."""
        s = side_sign * self.y_line_m[rail] - tape_half_m
        return conicity * s + self.lowering_m[rail]


def _wing_offset_m(x: np.ndarray, geom: PointRailGeometry) -> np.ndarray:
    """Outward shift of the wing rail's gauge face: the point rail's head width behind
    the actual tip, the crossing angle ahead of it (from the theoretical point)."""
    tan_a = 1.0 / geom.crossing_number
    ahead = np.maximum(0.0, (x + geom.tip_offset_m) * tan_a)
    behind = geom.top_width_at(np.maximum(x, 0.0))
    return np.where(x < 0.0, ahead, behind)


def build_cone_contact_geometry(track: TrackModel, geom: PointRailGeometry, vehicle: Vehicle) -> ConeContactGeometry:
    # Long: one pass over the rails that fills every column of a rail's table together.
    """Tabulate the contact geometry of ``vehicle`` on ``track``'s rails."""
    tape = vehicle.tape_circle_half_spacing_m
    lam = vehicle.wheel_conicity
    half_gauge = GAUGE_M / 2
    e_contact = 2.0 / (1.0 / vehicle.wheel_young_modulus_pa + 1.0 / track.turnout.youngs_modulus_pa)
    grids, ylines, lowers, crowns, xmin, xmax = {}, {}, {}, {}, [], []
    for name in CONTACT_RAILS:
        rail = track.rail(name)
        x0, x1 = float(rail.node_x_m[0]), float(rail.node_x_m[-1])
        x = np.arange(x0, x1 + 0.5 * GRID_DX_M, GRID_DX_M)
        full = _contact_offset_m(2 * HEAD_HALF_WIDTH_M, RAIL_CROWN_RADIUS_M, lam)
        if name == "plain":
            y = np.full_like(x, -(half_gauge + HEAD_HALF_WIDTH_M) + full)
            low = np.zeros_like(x)
            crown = np.full_like(x, RAIL_CROWN_RADIUS_M)
            lo, hi = x0, x1
        elif name == "wing":
            y = half_gauge + HEAD_HALF_WIDTH_M - full + _wing_offset_m(x, geom)
            low = np.zeros_like(x)
            crown = np.full_like(x, RAIL_CROWN_RADIUS_M)
            beyond = np.flatnonzero(y - tape > TREAD_OUTER_M)
            lo, hi = x0, (float(x[beyond[0]]) if beyond.size else x1)
        else:  # point rail
            w = geom.top_width_at(x)
            crown = geom.top_crown_radius_at(x)
            y = half_gauge + 0.5 * w - _contact_offset_m(w, crown, lam)
            low = geom.top_lowering_at(x)
            lo, hi = max(x0, 0.0), x1
        grids[name], ylines[name], lowers[name], crowns[name] = x, y, low, crown
        xmin.append(lo)
        xmax.append(hi)

    # Hertz + Kalker tables, all rails stacked
    g_off, g_n, g_x0 = [], [], []
    cols = {k: [] for k in ("yline", "lower", "ch", "a1", "b1", "c11", "c22", "c23")}
    off = 0
    for name in CONTACT_RAILS:
        x = grids[name]
        h = hertz_constants(vehicle.wheel_radius_m, math.inf, crowns[name],
                            young_modulus_pa=e_contact,
                            poisson=vehicle.wheel_poisson)
        k = kalker_coefficients(np.asarray(h.a_over_b), vehicle.wheel_poisson)
        g_off.append(off)
        g_n.append(x.size)
        g_x0.append(float(x[0]))
        off += x.size
        for key, val in (("yline", ylines[name]), ("lower", lowers[name]), ("ch", h.c_hertz),
                         ("a1", h.a1), ("b1", h.b1), ("c11", k.c11), ("c22", k.c22),
                         ("c23", k.c23)):
            cols[key].append(np.broadcast_to(np.asarray(val, dtype=float), x.shape))

    nodes = rail_node_arrays(track)
    cands, labels = wheel_rail_candidates()

    dummy = np.zeros(1)
    arrays = ContactArrays(
        model=CONTACT_CONE,
        **cands,
        **nodes,
        g_off=np.array(g_off, dtype=np.int64),
        g_nx=np.array(g_n, dtype=np.int64),
        g_x0=np.array(g_x0),
        g_dx=GRID_DX_M,
        g_ny=1,
        g_y0=0.0,
        g_dy=1.0,
        g_yline=np.concatenate(cols["yline"]),
        g_lower=np.concatenate(cols["lower"]),
        g_gap=dummy, g_yc=dummy, g_tan=dummy, g_rad=dummy,
        g_ch=np.concatenate(cols["ch"]),
        g_a1=np.concatenate(cols["a1"]),
        g_b1=np.concatenate(cols["b1"]),
        g_c11=np.concatenate(cols["c11"]),
        g_c22=np.concatenate(cols["c22"]),
        g_c23=np.concatenate(cols["c23"]),
        x_min=np.array(xmin),
        x_max=np.array(xmax),
    )
    return ConeContactGeometry(arrays, tuple(labels), grids, ylines, lowers, lam, tape)
