"""Wheel–rail contact geometry from real profiles, tabulated once per turnout and vehicle.

For every rail a wheel can touch (:data:`CONTACT_RAILS`), on a grid of x (:data:`GRID_DX_M`)
and of the wheelset's lateral displacement relative to that rail (:data:`GRID_Y_M`), the
tables hold, for a rigid wheelset at its reference height:

* ``gap`` — the vertical gap between wheel and rail at zero load (min over the lateral
  coordinate of wheel height − rail height; 0 for a centred wheelset on plain track),
* ``yc`` — the contact point's lateral position relative to the wheelset centre,
* ``tan_gamma`` — the slope dz/dy of the rail surface there (track frame; the contact
  angle), ``radius`` — the wheel's rolling radius there,
* the Hertz constants (exact, from the rolling radius and both transverse curvatures)
  and Kalker's coefficients of the contact ellipse.

The kernel (:func:`highfidelity.solver.integrator.contact_forces`) interpolates them bilinearly:
creepages, the normal direction and the rolling radius come from the tables, not from a
cone.  The gap is a minimum of continuous functions, so it is continuous in x and y: no
step where a rail starts or the table changes; where the contact point jumps (tread to
flange root, or across the planed point-rail head), ``yc``, ``tan_gamma`` and ``radius``
jump with it, as they physically do.

Modelling assumptions (stated here, where they are made):

* Wheel profiles from :mod:`highfidelity.geometry.profiles` (LMA for the CRH2, LM for the C70, or
  the cone option); rail heads: CHN60 for the plain and wing rails, the planed and
  lowered CHN60 head for the point rail.  All rails vertical (no 1:40 cant in the frog
  area) *(assumption)*.
* Lateral layout (track frame, y right, frog on the right): gauge line at ±gauge/2; the
  plain rail's and the point rail's gauge faces on it (head centres 36.5 mm outside);
  the wing rail's gauge face against the point rail's planed field side, i.e. outward of
  the gauge line by the point rail's top width w(x) — and ahead of the actual tip along
  the same line continued back (w extrapolated with its slope at the tip) to the
  theoretical point; the wing's running top a CHN60 top moved toward the point rail by
  the turnout's ``wing_top_inset_m`` (drawing 07(009): 7.05 mm, :func:`wing_top_offset_m`).
* One contact point per wheel and rail: the global minimum of the gap.  Two-point
  contact of one wheel on one rail (tread and flange root at once) is not resolved; on
  the straight through route the wheelset stays within the flange clearance (≈ 9 mm),
  where only the tread and the root's edge can touch.  Multi-point contact across rails
  (wing + point) is resolved: each rail is its own candidate.
* Penetration is measured vertically (δ_z); the normal approach is δ_z·cos γ.
* Transverse curvatures of wheel and rail are their means over ±5 mm around the contact
  point, weighted with Hertz's lateral pressure shape (:data:`CURVATURE_WINDOW_HALF_M`,
  ≈ the contact's lateral semi-axis): the patch spans the tangent points of the
  profiles' arcs and lines, so the Hertz constant does not jump there *(approximation;
  the non-elliptic patch is not resolved)*.
* Relative transverse curvature clamped at ≥ :data:`MIN_LATERAL_CURVATURE_PER_M` where
  the profiles conform (wheel root against a rail corner of almost the same radius), so
  Hertz stays defined; the ellipse is then long and thin (a stated approximation).
* Wheel and rail steel: one effective modulus E with 2/E = 1/E_wheel + 1/E_rail.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.point_rail import PointRailGeometry
from ..geometry.profiles import HEAD_HALF_WIDTH_M, RailHead, WheelProfile, wheel_profile
from ..track.model import TrackModel
from ..vehicle.model import Vehicle
from .arrays import CONTACT_PROFILE, CONTACT_RAILS, ContactArrays, rail_node_arrays, wheel_rail_candidates
from .hertz import hertz_constants
from .kalker import kalker_coefficients

__all__ = ["ContactGeometry", "build_contact_geometry", "CONTACT_RAILS", "GRID_DX_M",
           "GRID_Y_M", "GAUGE_M", "rail_heads_at", "RailTables", "tabulate_rail",
           "wing_offset_m", "wing_top_offset_m"]

GRID_DX_M = 0.005
#: Lateral displacement of the wheelset relative to the rail: ±12 mm in 0.25 mm steps.
GRID_Y_M = np.round(np.arange(-48, 49) * 0.25e-3, 12)
GAUGE_M = 1.435
#: Lateral sampling of the rail top in the minimum-gap search (refined by a parabola).
SEARCH_DY_M = 0.1e-3
MIN_LATERAL_CURVATURE_PER_M = 0.5
#: Half width of the lateral window over which the transverse curvatures of wheel and rail
#: are averaged for Hertz: ≈ the lateral semi-axis of the static contact ellipse on plain
#: track (Hertz, :func:`highfidelity.contact.hertz_constants`: 4.8 mm for the CRH2's
#: 67.4 kN, 5.7 mm for the C70's 115 kN).  A point value would make the Hertz constant
#: jump where a profile changes from a line to an arc (the LMA's tread to its roll-off
#: arc, a planed edge), and the normal force with it, although the contact patch spans
#: the junction.
CURVATURE_WINDOW_HALF_M = 0.005
_CURVATURE_WINDOW_U = np.linspace(-1.0, 1.0, 161)
_CURVATURE_WINDOW_M = _CURVATURE_WINDOW_U * CURVATURE_WINDOW_HALF_M
#: weights of the mean: the Hertz pressure's lateral shape √(1 − (u/b)²)
_CURVATURE_WEIGHTS = np.sqrt(np.maximum(0.0, 1.0 - _CURVATURE_WINDOW_U ** 2))
#: The wing rail's table starts this far ahead of the theoretical point (where its
#: geometry starts to vary); both frog-side tables end 0.1 m past the full top width.
WING_TABLE_MARGIN_M = 0.3


@dataclass(frozen=True)
class RailTables:
    """Tables of one rail on the (x, y) grid; arrays (nx, ny)."""

    x_m: np.ndarray
    gap_m: np.ndarray
    yc_m: np.ndarray
    tan_gamma: np.ndarray
    radius_m: np.ndarray
    curv_wheel_per_m: np.ndarray
    curv_rail_per_m: np.ndarray


@dataclass(frozen=True)
class ContactGeometry:
    """Tabulated contact geometry plus the kernel arrays built from it."""

    arrays: ContactArrays
    labels: tuple[str, ...]  # one per candidate
    tables: dict[str, RailTables]
    wheel: WheelProfile
    gap_reference_m: float

    def static_terms(self, candidate: int, x_m: float) -> tuple[float, float, float]:
        """(y_c, unloaded gap, vertical Hertz constant) of a centred wheelset at x:
        the vertical load is P = c_H cos^2.5 γ δ_z^1.5."""
        cg = self.arrays
        r = int(cg.cand_rail[candidate])
        rail = CONTACT_RAILS[r]
        tg = float(self.table_value(rail, "tan_gamma", x_m))
        i = int(np.clip(round((x_m - cg.g_x0[r]) / cg.g_dx), 0, cg.g_nx[r] - 1))
        ch = float(cg.g_ch[cg.g_off[r] + i * cg.g_ny + cg.g_ny // 2])
        return (float(self.table_value(rail, "yc_m", x_m)), float(self.gap_m(rail, x_m)),
                ch / (1.0 + tg * tg) ** 1.25)

    def gap_m(self, rail: str, x_m, y_m=0.0):
        """Unloaded vertical gap of ``rail`` under the wheel at x (wheelset at y)."""
        t = self.tables[rail]
        xi = np.interp(np.asarray(x_m, dtype=float), t.x_m, np.arange(t.x_m.size))
        yi = np.interp(np.asarray(y_m, dtype=float), GRID_Y_M, np.arange(GRID_Y_M.size))
        return _bilinear(t.gap_m, xi, yi)

    def table_value(self, rail: str, name: str, x_m, y_m=0.0):
        t = self.tables[rail]
        xi = np.interp(np.asarray(x_m, dtype=float), t.x_m, np.arange(t.x_m.size))
        yi = np.interp(np.asarray(y_m, dtype=float), GRID_Y_M, np.arange(GRID_Y_M.size))
        return _bilinear(getattr(t, name), xi, yi)


def _bilinear(a, xi, yi):
    xi, yi = np.broadcast_arrays(np.asarray(xi, float), np.asarray(yi, float))
    i = np.clip(np.floor(xi).astype(int), 0, a.shape[0] - 2) if a.shape[0] > 1 else np.zeros(xi.shape, int)
    j = np.clip(np.floor(yi).astype(int), 0, a.shape[1] - 2)
    tx = xi - i if a.shape[0] > 1 else np.zeros(xi.shape)
    ty = yi - j
    i1 = np.minimum(i + 1, a.shape[0] - 1)
    return ((1 - tx) * (1 - ty) * a[i, j] + tx * (1 - ty) * a[i1, j]
            + (1 - tx) * ty * a[i, j + 1] + tx * ty * a[i1, j + 1])


def wing_offset_m(x, geom: PointRailGeometry) -> np.ndarray:
    """Outward shift of the wing rail's gauge face from the gauge line: the point rail's
    top width behind the actual tip; ahead of it the same line continued back with the
    width's slope at the tip, down to 0 at the theoretical point of that line."""
    x = np.asarray(x, dtype=float)
    w0 = float(geom.top_width_at(0.0))
    slope = float(geom.top_width_slope_at(0.0))
    ahead = np.maximum(0.0, w0 + slope * np.minimum(x, 0.0))
    behind = geom.top_width_at(np.maximum(x, 0.0))
    return np.where(x < 0.0, ahead, behind)


#: Half width (in gauge-face offset) of the C¹ blend where the wing rail's running top
#: leaves the gauge line (:func:`wing_top_offset_m`).
WING_TOP_BLEND_M = 0.001


def wing_top_offset_m(x, geom: PointRailGeometry) -> np.ndarray:
    """Outward offset of the wing rail's running top, in the frame of a CHN60 top whose
    gauge face lay at that offset from the gauge line.

    ``wing_offset_m(x) − geom.wing_top_inset_m``, never inside the gauge line (a C¹
    quadratic blend over ±:data:`WING_TOP_BLEND_M` where it reaches 0).  With the inset of
    drawing 07(009) (7.05 mm: the wing rail's gauge face 1.05 mm inside the point rail's
    top-width line, and its running top 6.0 mm fuller toward the point than a CHN60 top;
    see data/point_rail.toml) the wheel keeps the wing rail's top under its tread longer
    as the point rail widens.  Ahead of the tip, where the offset is smaller than the
    inset, the wing's top stays on the running line like the plain rail's *(assumption:
    the drawing's upstream wing sections are 1:40-canted CHN60 on the gauge line; the
    cant is not modelled, as for every rail here)*.  Inset 0 returns
    :func:`wing_offset_m` unchanged.
    """
    o = wing_offset_m(x, geom)
    inset = float(geom.wing_top_inset_m) if geom is not None else 0.0
    if inset <= 0.0:
        return o
    u = o - inset
    b = WING_TOP_BLEND_M
    return np.where(u >= b, u, np.where(u <= -b, 0.0, (u + b) ** 2 / (4.0 * b)))


def rail_heads_at(rail: str, x_m: float, geom: PointRailGeometry | None) -> tuple[RailHead, float]:
    """The head of ``rail`` at x and the track-frame y of its gauge face's head centre
    line (rail-local y_l = 0), with y_l pointing to the field side."""
    half = GAUGE_M / 2.0
    if rail == "plain":
        return RailHead(), -(half + HEAD_HALF_WIDTH_M)
    if rail == "wing":
        return RailHead(), half + HEAD_HALF_WIDTH_M + float(wing_top_offset_m(x_m, geom))
    if rail == "point":
        w = float(geom.top_width_at(max(x_m, 0.0)))
        low = float(geom.top_lowering_at(max(x_m, 0.0)))
        full = w >= float(geom.top_width_m.max()) - 1e-9
        return (RailHead() if full else RailHead(top_width_m=w, lowering_m=low),
                half + HEAD_HALF_WIDTH_M)
    raise KeyError(rail)


def tabulate_rail(head: RailHead, centre_y_m: float, side: float, wheel: WheelProfile,
                  tape_half_m: float, wheel_radius_m: float):
    """Contact of ``wheel`` on one rail head for every wheelset displacement in GRID_Y_M.

    ``side`` +1 for the right wheel (rail-local y_l = y − centre), −1 for the left
    (y_l = centre − y).  Returns (gap, yc, tan_gamma, radius, curv_wheel, curv_rail),
    each (ny,), with gap relative to the wheelset's reference height (not yet shifted by
    the plain-track reference).
    """
    yl = np.arange(head.y_min_m, head.y_max_m + 0.5 * SEARCH_DY_M, SEARCH_DY_M)
    z = head.z(yl)
    y_track = centre_y_m + side * yl  # track frame
    s0, ds, htab = wheel.table()
    # s for every (wheelset y, rail sample): outward from the tape circle
    s = side * (y_track[None, :] - GRID_Y_M[:, None]) - tape_half_m
    k = (s - s0) / ds
    inside = (k >= 0) & (k <= htab.size - 1)
    kc = np.clip(k, 0, htab.size - 1.000001)
    k0 = np.floor(kc).astype(np.int64)
    t = kc - k0
    hw = (1 - t) * htab[k0] + t * htab[np.minimum(k0 + 1, htab.size - 1)]
    g = np.where(inside & np.isfinite(z)[None, :], hw - z[None, :], np.inf)
    j = np.argmin(g, axis=1)
    ny = GRID_Y_M.size
    rows = np.arange(ny)
    gmin = g[rows, j]
    # parabolic refinement on the three samples around the minimum
    jm = np.clip(j, 1, yl.size - 2)
    g0, g1, g2 = g[rows, jm - 1], g[rows, jm], g[rows, jm + 1]
    ok = np.isfinite(g0) & np.isfinite(g2)
    den = np.where(ok, g0 - 2 * g1 + g2, 1.0)
    off = np.where(ok & (den > 0), 0.5 * (g0 - g2) / np.where(den > 0, den, 1.0), 0.0)
    off = np.clip(off, -1.0, 1.0)
    ylc = yl[jm] + off * SEARCH_DY_M
    gref = np.where(ok & (den > 0), g1 - 0.25 * (g0 - g2) * off, gmin)
    gap = np.minimum(gmin, gref)
    sc = side * (centre_y_m + side * ylc - GRID_Y_M) - tape_half_m
    yc = centre_y_m + side * ylc - GRID_Y_M  # relative to the wheelset centre
    tan_gamma = side * head.z(ylc, 1)  # track-frame slope
    radius = wheel_radius_m - wheel.height_m(sc)
    kw = _window_mean(wheel.curvature_per_m, sc, float(wheel.s_m[0]), float(wheel.s_m[-1]))
    kr = _window_mean(head.curvature_per_m, ylc, head.y_min_m, head.y_max_m)
    return gap, yc, tan_gamma, radius, kw, kr


def _window_mean(curvature, centre_m, lo_m, hi_m):
    """Pressure-weighted mean of ``curvature`` over ±:data:`CURVATURE_WINDOW_HALF_M`
    around each contact point (weights √(1 − (u/b)²), Hertz's lateral pressure shape),
    over the part of the window that lies on the profile ([lo, hi])."""
    u = np.asarray(centre_m, dtype=float)[:, None] + _CURVATURE_WINDOW_M[None, :]
    w = np.where((u >= lo_m) & (u <= hi_m), _CURVATURE_WEIGHTS[None, :], 0.0)
    vals = curvature(np.clip(u, lo_m, hi_m))
    total = w.sum(axis=1)
    point = curvature(np.clip(np.asarray(centre_m, dtype=float), lo_m, hi_m))
    return np.where(total > 0, (vals * w).sum(axis=1) / np.where(total > 0, total, 1.0), point)


def _rail_x_grid(name: str, track: TrackModel, geom: PointRailGeometry, dip=None) -> np.ndarray:
    rail = track.rail(name)
    x0, x1 = float(rail.node_x_m[0]), float(rail.node_x_m[-1])
    if name == "plain":
        if dip is None:
            return np.array([x0, x1])
        lo, hi = max(x0, float(dip[0][0]) - 0.1), min(x1, float(dip[0][-1]) + 0.1)
        return lo + GRID_DX_M * np.arange(int(round((hi - lo) / GRID_DX_M)) + 1)
    w0 = float(geom.top_width_at(0.0))
    slope = float(geom.top_width_slope_at(0.0))
    lo = max(x0, -w0 / slope - WING_TABLE_MARGIN_M) if name == "wing" else max(x0, 0.0)
    hi = min(x1, geom.full_width_x_m + 0.1)
    n = int(round((hi - lo) / GRID_DX_M))
    return lo + GRID_DX_M * np.arange(n + 1)


def build_contact_geometry(track: TrackModel, geom: PointRailGeometry, vehicle: Vehicle,
                           plain_rail_dip=None) -> ContactGeometry:
    # Long: one pass over the rails that fills every column of a rail's table together.
    """Tabulate the contact geometry of ``vehicle``'s wheel profile on ``track``'s rails.

    ``plain_rail_dip``: optional ``(x_m, depth_m)`` arrays, a prescribed vertical
    irregularity of the plain rail's top (depth positive = lower, linear between the
    points, 0 outside) — the input of the P2 check against Jenkins et al. (1974).
    """
    wheel = wheel_profile(vehicle.wheel_profile, vehicle.wheel_conicity)
    tape = vehicle.tape_circle_half_spacing_m
    r0 = vehicle.wheel_radius_m
    e_contact = 2.0 / (1.0 / vehicle.wheel_young_modulus_pa + 1.0 / track.turnout.youngs_modulus_pa)
    # reference: a centred wheelset on the plain rail touches with zero gap
    head, cy = rail_heads_at("plain", 0.0, geom)
    ref = tabulate_rail(head, cy, -1.0, wheel, tape, r0)[0][GRID_Y_M.size // 2]
    tables: dict[str, RailTables] = {}
    for name in CONTACT_RAILS:
        side = -1.0 if name == "plain" else 1.0
        dip = plain_rail_dip if name == "plain" else None
        xs = _rail_x_grid(name, track, geom, dip)
        cols = [[] for _ in range(6)]
        seen = {}  # the same head at the same place (e.g. the point rail at full width)
        for x in xs:
            head, cy = rail_heads_at(name, float(x), geom)
            if (head, cy) not in seen:
                seen[head, cy] = tabulate_rail(head, cy, side, wheel, tape, r0)
            for c, v in zip(cols, seen[head, cy]):
                c.append(v)
        gap, yc, tg, rad, kw, kr = (np.array(c) for c in cols)
        if dip is not None:
            gap = gap + np.interp(xs, np.asarray(dip[0], float), np.asarray(dip[1], float),
                                  left=0.0, right=0.0)[:, None]
        tables[name] = RailTables(xs, gap - ref, yc, tg, rad, kw, kr)

    # Hertz and Kalker per table entry
    g_cols = {k: [] for k in ("gap", "yc", "tg", "rad", "ch", "a1", "b1", "c11", "c22", "c23")}
    g_off, g_nx, g_x0 = [], [], []
    off = 0
    for name in CONTACT_RAILS:
        t = tables[name]
        curv_lat = np.maximum(t.curv_wheel_per_m + t.curv_rail_per_m, MIN_LATERAL_CURVATURE_PER_M)
        # hertz_constants takes radii; the relative lateral curvature enters as the sum
        h = hertz_constants(np.maximum(t.radius_m, 0.1), 1.0 / curv_lat, math.inf,
                            young_modulus_pa=e_contact, poisson=vehicle.wheel_poisson)
        k = kalker_coefficients(np.asarray(h.a_over_b), vehicle.wheel_poisson)
        g_off.append(off)
        g_nx.append(t.x_m.size)
        g_x0.append(float(t.x_m[0]))
        off += t.x_m.size * GRID_Y_M.size
        for key, val in (("gap", np.where(np.isfinite(t.gap_m), t.gap_m, 1.0)), ("yc", t.yc_m),
                         ("tg", t.tan_gamma), ("rad", t.radius_m), ("ch", h.c_hertz),
                         ("a1", h.a1), ("b1", h.b1), ("c11", k.c11), ("c22", k.c22),
                         ("c23", k.c23)):
            g_cols[key].append(np.ascontiguousarray(val, dtype=float).ravel())

    nodes = rail_node_arrays(track)
    cands, labels = wheel_rail_candidates()
    xmin, xmax = [], []
    for name in CONTACT_RAILS:
        rail = track.rail(name)
        xmin.append(max(float(rail.node_x_m[0]), 0.0) if name == "point" else float(rail.node_x_m[0]))
        xmax.append(float(rail.node_x_m[-1]))

    dummy = np.zeros(1)
    arrays = ContactArrays(
        model=CONTACT_PROFILE,
        **cands,
        **nodes,
        g_off=np.array(g_off, dtype=np.int64),
        g_nx=np.array(g_nx, dtype=np.int64),
        g_x0=np.array(g_x0),
        g_dx=GRID_DX_M,
        g_ny=int(GRID_Y_M.size),
        g_y0=float(GRID_Y_M[0]),
        g_dy=float(GRID_Y_M[1] - GRID_Y_M[0]),
        g_yline=dummy,
        g_lower=dummy,
        g_gap=np.concatenate(g_cols["gap"]),
        g_yc=np.concatenate(g_cols["yc"]),
        g_tan=np.concatenate(g_cols["tg"]),
        g_rad=np.concatenate(g_cols["rad"]),
        g_ch=np.concatenate(g_cols["ch"]),
        g_a1=np.concatenate(g_cols["a1"]),
        g_b1=np.concatenate(g_cols["b1"]),
        g_c11=np.concatenate(g_cols["c11"]),
        g_c22=np.concatenate(g_cols["c22"]),
        g_c23=np.concatenate(g_cols["c23"]),
        x_min=np.array(xmin),
        x_max=np.array(xmax),
    )
    return ContactGeometry(arrays, tuple(labels), tables, wheel, float(ref))
