"""Wheel and rail-head profiles for the contact geometry (DESIGN §3.3).

Two kinds of profile, both as smooth functions of the lateral coordinate with exact or
spline first and second derivatives (the contact tables need the contact angle and the
transverse curvatures for Hertz):

* **Wheel profiles** (:class:`WheelProfile`) are data files of points ``(s_m, h_m)``:
  ``s`` the lateral coordinate outward from the tape circle (negative toward the flange),
  ``h`` the height of the wheel surface above its tape-circle point (the flange hangs
  below, ``h < 0``).  The rolling radius at ``s`` is ``r0 − h(s)``.  Loaded into a
  not-a-knot cubic spline.  Packaged: ``data/wheel_lma.csv`` (CRH2) and
  ``data/wheel_lm.csv`` (C70), reconstructed by :func:`reconstruct_wheel` from defining
  dimensions (see :data:`LMA_DIMENSIONS_MM`, :data:`LM_DIMENSIONS_MM`; which of them are
  published and which are estimates is said there), and the conical tread
  (:meth:`WheelProfile.cone`) kept as the simplification to compare against.
* **Rail heads** (:class:`RailHead`): the CHN60 running top from its drawing arcs (crown
  R300, shoulders R80, gauge corners R13, exact), and the point rail's head at each x =
  the CHN60 head with its gauge face on the gauge line, planed on the field side to the
  top width w(x), lowered by L(w), the planed edge rounded with radius
  :data:`PLANED_EDGE_RADIUS_M` *(estimate)*.

Frames: rail-local ``y_l`` from the rail's head centre, positive toward the **field**
side (away from the track centre), ``z`` up with 0 at the full head's crown top.  The
contact tables (:mod:`highfidelity.contact.tables`) map these to the track frame.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Mapping

import numpy as np

from ..params import ParameterError, atomic_write_text
from .sections import CHN60_DRAWING_MM, chn60_head_arcs

__all__ = [
    "WheelProfile", "RailHead", "reconstruct_wheel", "wheel_profile", "WHEEL_PROFILES",
    "LMA_DIMENSIONS_MM", "LM_DIMENSIONS_MM", "PLANED_EDGE_RADIUS_M", "HEAD_HALF_WIDTH_M",
    "flange_dimensions_mm",
]

#: Half width of the CHN60 head at its widest point (GB/T 2585: 73 mm head).
HEAD_HALF_WIDTH_M = 0.0365
#: Radius of the rounded field-side edge of the planed point-rail head *(estimate: planed
#: edges of switch and point rails are rounded with a few millimetres; 5 mm assumed)*.
PLANED_EDGE_RADIUS_M = 0.005

#: Defining dimensions of the LMA tread (CRH2), mm / rad.  Published (TB/T 449 and the
#: LMA drawings as quoted in the Chinese literature): flange height 27, flange thickness
#: 32 measured 10 mm below the tread datum, tape circle 70 mm from the inner face
#: (back-to-back 1353 mm), tread slope 1:40 at the tape circle (LMA is designed for
#: 1:40 rail cant).  *Estimates* (no drawing radii found): flange flank angle 70°, flange
#: tip radius 13, flange root radius 14 (larger than the rail corner R13, as it must be for
#: a point contact there), field-side roll-off radius 100 to a 1:8 outer
#: slope from s = 30 mm, 5 mm × 45° chamfer at the outer face (wheel width 135).
LMA_DIMENSIONS_MM: Mapping[str, float] = {
    "flange_height": 27.0, "flange_thickness": 32.0, "thickness_depth": 10.0,
    "back_to_tape": 70.0, "tread_slope": 1.0 / 40.0, "flank_angle_deg": 70.0,
    "tip_radius": 13.0, "root_radius": 14.0, "outer_start": 30.0, "outer_radius": 100.0,
    "outer_slope": 1.0 / 8.0, "outer_face": 65.0, "chamfer": 5.0,
}
#: Defining dimensions of the LM tread (C70), mm / rad.  Published: flange height 27,
#: flange thickness 32 (10 mm below the datum), tape circle 70 mm from the inner face.
#: *Estimates*: the LM's worn-shape tread represented by a 1:20 slope at the tape circle,
#: root radius 13 (the largest that keeps the 32 mm thickness point on the flank with the
#: steeper tread), the rest as the LMA estimates.
LM_DIMENSIONS_MM: Mapping[str, float] = {**LMA_DIMENSIONS_MM, "tread_slope": 1.0 / 20.0,
                                         "root_radius": 13.0}

#: Packaged wheel profiles by name.
WHEEL_PROFILES = {"lma": "wheel_lma.csv", "lm": "wheel_lm.csv"}

_SAMPLE_MM = 0.25


def _flank(d: Mapping[str, float]):
    tb = math.tan(math.radians(d["flank_angle_deg"]))
    s_t = -(d["back_to_tape"] - d["flange_thickness"])  # flank point at h = -depth
    # flank line: h = -depth + tb (s - s_t)
    return tb, s_t


def reconstruct_wheel(dims_mm: Mapping[str, float]) -> np.ndarray:
    """Points (n, 2) of (s, h) in metres of a wheel profile built from its dimensions.

    From the flange tip to the outer face: flange tip arc (convex, lowest point at
    ``h = −flange_height``), straight flank at ``flank_angle_deg`` passing through the
    thickness point (``s = −(back_to_tape − flange_thickness)`` at ``h = −thickness_depth``),
    concave root arc tangent to the flank and the tread line, the tread line of slope
    ``tread_slope`` through the tape-circle point (0, 0), a convex roll-off arc to the
    ``outer_slope`` line, and a 45° chamfer ending at ``outer_face``.  Points lie exactly on
    the curves every 0.25 mm.  Raises :class:`ParameterError` if the pieces do not fit
    (e.g. a root radius so large that it swallows the thickness point).
    """
    d = dict(dims_mm)
    lam = d["tread_slope"]
    tb, s_t = _flank(d)
    dep = d["thickness_depth"]
    qb, ql = math.sqrt(1 + tb * tb), math.sqrt(1 + lam * lam)
    # root arc centre below the surface, R from the tread line and the flank line
    R = d["root_radius"]
    s_c = (-R * qb + R * ql - dep - tb * s_t) / (lam - tb)
    h_c = lam * s_c - R * ql
    t1 = np.array([s_c - R * lam / ql, h_c + R / ql])  # on the tread line
    t2 = np.array([s_c - R * tb / qb, h_c + R / qb])  # on the flank
    if t2[1] < -dep:
        raise ParameterError(f"wheel profile: root_radius {R:g} mm covers the flange-thickness point")
    # tip arc centre inside the flange, lowest point at -flange_height
    Rt = d["tip_radius"]
    hf = d["flange_height"]
    s_tc = ((-hf + Rt) + dep + tb * s_t - Rt * qb) / tb
    h_tc = -hf + Rt
    t3 = np.array([s_tc + Rt * tb / qb, h_tc - Rt / qb])  # on the flank
    if not (t3[1] < t2[1]):
        raise ParameterError("wheel profile: flange tip and root arcs overlap on the flank")
    # roll-off arc (convex, centre above) tangent to the tread line at outer_start
    so, Ro, lo = d["outer_start"], d["outer_radius"], d["outer_slope"]
    ho = lam * so
    c_o = np.array([so - Ro * lam / ql, ho + Ro / ql])
    # tangent point where the arc's slope reaches lo: slope = (s - c_s)/sqrt(R^2-(s-c_s)^2)
    s_o2 = c_o[0] + Ro * lo / math.sqrt(1 + lo * lo)
    h_o2 = c_o[1] - math.sqrt(Ro * Ro - (s_o2 - c_o[0]) ** 2)
    face, ch = d["outer_face"], d["chamfer"]
    s_ch = face - ch
    if s_ch <= s_o2:
        raise ParameterError("wheel profile: the roll-off arc runs past the chamfer")
    h_ch = h_o2 + lo * (s_ch - s_o2)

    def h_of(s):
        s = np.asarray(s, dtype=float)
        out = np.empty_like(s)
        m = s <= t3[0]
        out[m] = h_tc - np.sqrt(np.maximum(Rt * Rt - (s[m] - s_tc) ** 2, 0.0))
        m = (s > t3[0]) & (s <= t2[0])
        out[m] = -dep + tb * (s[m] - s_t)
        m = (s > t2[0]) & (s <= t1[0])
        out[m] = h_c + np.sqrt(np.maximum(R * R - (s[m] - s_c) ** 2, 0.0))
        m = (s > t1[0]) & (s <= so)
        out[m] = lam * s[m]
        m = (s > so) & (s <= s_o2)
        out[m] = c_o[1] - np.sqrt(np.maximum(Ro * Ro - (s[m] - c_o[0]) ** 2, 0.0))
        m = (s > s_o2) & (s <= s_ch)
        out[m] = h_o2 + lo * (s[m] - s_o2)
        m = s > s_ch
        out[m] = h_ch + (s[m] - s_ch)
        return out

    knots = [s_tc, t3[0], t2[0], t1[0], so, s_o2, s_ch, face]
    s = np.unique(np.concatenate([np.arange(s_tc, face, _SAMPLE_MM), knots]))
    return np.c_[s, h_of(s)] / 1000.0


def flange_dimensions_mm(profile: "WheelProfile", back_to_tape_mm: float = 70.0) -> dict[str, float]:
    """Measured flange height, thickness (10 mm below the datum) and qR (EN 15313).

    qR: lateral distance between the flange-face point 2 mm above the flange tip and the
    thickness point.  Measured on the profile's spline, independently of how it was made.
    """
    s = np.linspace(profile.s_m[0], 0.0, 200001)
    h = profile.height_m(s)
    height = -float(h.min()) * 1e3
    # the flank is monotonic between the tip and the tread: invert it there
    i_tip = int(np.argmin(h))
    hs, ss = h[i_tip:], s[i_tip:]

    def s_at(h_mm):
        j = int(np.flatnonzero(hs * 1e3 >= h_mm)[0])
        return float(np.interp(h_mm, [hs[j - 1] * 1e3, hs[j] * 1e3], [ss[j - 1], ss[j]])) * 1e3

    s10 = s_at(-10.0)
    s2 = s_at(-height + 2.0)
    return {"flange_height_mm": height, "flange_thickness_mm": s10 + back_to_tape_mm,
            "qr_mm": s10 - s2}


@dataclass(frozen=True, eq=False)
class WheelProfile:
    """A wheel's transverse profile: ``h(s)`` with its slope and curvature.

    ``s_m`` strictly increasing; ``h_m`` finite.  Outside ``[s_m[0], s_m[-1]]`` the wheel
    has no surface (:meth:`height_m` returns +inf there: no contact).
    """

    name: str
    s_m: np.ndarray
    h_m: np.ndarray
    conicity: float | None = None  # set for the analytic cone

    def __post_init__(self):
        s = np.asarray(self.s_m, dtype=float)
        h = np.asarray(self.h_m, dtype=float)
        if s.ndim != 1 or s.shape != h.shape or s.size < 4:
            raise ParameterError(f"wheel profile {self.name}: expected ≥ 4 (s, h) points")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(h))):
            raise ParameterError(f"wheel profile {self.name}: non-finite coordinates")
        if np.any(np.diff(s) <= 0):
            raise ParameterError(f"wheel profile {self.name}: s must be strictly increasing")
        if not (s[0] < 0.0 < s[-1]):
            raise ParameterError(f"wheel profile {self.name}: s must span the tape circle (s = 0)")
        object.__setattr__(self, "s_m", s)
        object.__setattr__(self, "h_m", h)

    @classmethod
    def cone(cls, conicity: float, inner_m: float = -0.030, outer_m: float = 0.065) -> "WheelProfile":
        """The conical tread ``h = λ s`` (no flange): the simplification to compare with."""
        s = np.linspace(inner_m, outer_m, 9)
        return cls(f"cone 1:{1 / conicity:g}", s, conicity * s, conicity=float(conicity))

    @classmethod
    def from_file(cls, path: str | Path, name: str | None = None) -> "WheelProfile":
        """Load ``s_m,h_m`` rows (CSV, ``#`` comments)."""
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise ParameterError(f"{p}: cannot read wheel profile ({type(exc).__name__})") from None
        return cls._from_text(text, name or p.stem)

    @classmethod
    def _from_text(cls, text: str, name: str) -> "WheelProfile":
        try:
            data = np.loadtxt(text.splitlines(), delimiter=",", comments="#", ndmin=2)
        except ValueError as exc:
            raise ParameterError(f"wheel profile {name}: not a CSV of numbers ({exc})") from None
        if data.shape[1] != 2:
            raise ParameterError(f"wheel profile {name}: expected 2 columns s_m,h_m")
        return cls(name, data[:, 0], data[:, 1])

    @functools.cached_property
    def _spline(self):
        from scipy.interpolate import CubicSpline

        return CubicSpline(self.s_m, self.h_m, bc_type="not-a-knot")

    def height_m(self, s):
        """h(s) [m]; +inf outside the profile."""
        s = np.asarray(s, dtype=float)
        inside = (s >= self.s_m[0]) & (s <= self.s_m[-1])
        if self.conicity is not None:
            h = self.conicity * s
        else:
            h = self._spline(np.clip(s, self.s_m[0], self.s_m[-1]))
        return np.where(inside, h, np.inf)

    def slope(self, s):
        s = np.clip(np.asarray(s, dtype=float), self.s_m[0], self.s_m[-1])
        if self.conicity is not None:
            return np.full_like(s, self.conicity)
        return self._spline(s, 1)

    def curvature_per_m(self, s):
        """Transverse curvature, positive where the wheel is convex toward the rail."""
        s = np.clip(np.asarray(s, dtype=float), self.s_m[0], self.s_m[-1])
        if self.conicity is not None:
            return np.zeros_like(s)
        d1 = self._spline(s, 1)
        return self._spline(s, 2) / (1.0 + d1 * d1) ** 1.5

    def table(self, step_m: float = 2e-5) -> tuple[float, float, np.ndarray]:
        """h on a uniform grid (s0, ds, values) for fast vectorised search."""
        s = np.arange(self.s_m[0], self.s_m[-1], step_m)
        return float(s[0]), step_m, np.asarray(self.height_m(s), dtype=float)


def wheel_profile(name: str, conicity: float | None = None) -> WheelProfile:
    """A packaged profile (``"lma"``, ``"lm"``), ``"cone"`` (needs ``conicity``) or a CSV path."""
    if name == "cone":
        if conicity is None or not conicity > 0:
            raise ParameterError("vehicle.wheel_profile: 'cone' needs wheel_conicity > 0")
        return WheelProfile.cone(conicity)
    if name in WHEEL_PROFILES:
        return _packaged(name)
    p = Path(name)
    if p.suffix.lower() == ".csv":
        if not p.is_file():
            raise ParameterError(f"vehicle.wheel_profile: {name}: file not found")
        return WheelProfile.from_file(p)
    from ..params import did_you_mean

    raise ParameterError(f"vehicle.wheel_profile: unknown profile {name!r}; expected one of "
                         f"{sorted(WHEEL_PROFILES) + ['cone']} or a .csv file"
                         f"{did_you_mean(name, list(WHEEL_PROFILES) + ['cone'])}")


@functools.lru_cache(maxsize=None)
def _packaged(name: str) -> WheelProfile:
    text = resources.files("highfidelity.data").joinpath(WHEEL_PROFILES[name]).read_text()
    return WheelProfile._from_text(text, name)


# ---------------------------------------------------------------------------- rails --
@dataclass(frozen=True)
class RailHead:
    """Running top of a rail head, ``z(y_l)`` with slope and curvature (vectorised).

    ``top_width_m`` None: the full CHN60 head.  Otherwise the planed point-rail head:
    only ``y_l ≤ −HEAD_HALF_WIDTH_M + top_width_m`` remains (gauge face kept), the
    field-side edge rounded with ``edge_radius_m`` tangent to the top, and everything
    lowered by ``lowering_m``.  Outside the head, ``z = −inf`` (no material).
    """

    top_width_m: float | None = None
    lowering_m: float = 0.0
    edge_radius_m: float = PLANED_EDGE_RADIUS_M

    @property
    def y_min_m(self) -> float:
        """Gauge-side end of the running-top description (slope ≈ 3, 72°)."""
        return -_chn60()["y_corner_end"]

    @property
    def y_max_m(self) -> float:
        if self.top_width_m is None:
            return _chn60()["y_corner_end"]
        return -HEAD_HALF_WIDTH_M + self.top_width_m

    @functools.cached_property
    def _edge(self):
        """Tangency of the edge arc with the top: (y_t, centre y, centre z)."""
        if self.top_width_m is None:
            return None
        r = self.edge_radius_m
        y_cut = self.y_max_m
        target = y_cut - r
        lo, hi = self.y_min_m, y_cut

        def centre_y(yt):
            m = _base(np.array([yt]), 1)[0]
            return yt + r * m / math.sqrt(1 + m * m)

        if centre_y(lo) > target:  # narrower than the edge: the arc spans the whole top
            yt = lo
        else:
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if centre_y(mid) < target:
                    lo = mid
                else:
                    hi = mid
            yt = 0.5 * (lo + hi)
        z_t = float(_base(np.array([yt]), 0)[0])
        m = float(_base(np.array([yt]), 1)[0])
        cz = z_t - r / math.sqrt(1 + m * m)
        return yt, target, cz

    def z(self, y_l, deriv: int = 0):
        """Height (deriv 0), slope dz/dy_l (1) or d²z/dy_l² (2) at rail-local y_l."""
        y = np.asarray(y_l, dtype=float)
        out = _base(np.clip(y, self.y_min_m, _chn60()["y_corner_end"]), deriv)
        if deriv == 0:
            out = out - self.lowering_m
        e = self._edge
        if e is not None:
            yt, cy, cz = e
            r = self.edge_radius_m
            m = (y > yt) & (y <= self.y_max_m)
            dy = np.clip(y[m] - cy, -r, r)
            root = np.sqrt(np.maximum(r * r - dy * dy, 1e-30))
            if deriv == 0:
                out[m] = cz + root - self.lowering_m
            elif deriv == 1:
                out[m] = -dy / root
            else:
                out[m] = -(r * r) / root ** 3
        outside = (y < self.y_min_m) | (y > self.y_max_m)
        if deriv == 0:
            out = np.where(outside, -np.inf, out)
        return out

    def curvature_per_m(self, y_l):
        """Transverse curvature, positive where the head is convex (crowned)."""
        d1 = self.z(y_l, 1)
        return -self.z(y_l, 2) / (1.0 + d1 * d1) ** 1.5


@functools.lru_cache(maxsize=1)
def _chn60() -> dict:
    a = chn60_head_arcs()
    d = CHN60_DRAWING_MM
    # the corner arc is described down to slope 3 (72°): steeper parts never carry load.
    # On a circle's upper right the slope at polar angle t is -cot t.
    t_end = math.atan2(1.0, 3.0)  # -cot t = -3  ->  t = atan(1/3)
    t_end = max(t_end, a["a3s"])
    y_end = (a["c3"][0] + a["r3"] * math.cos(t_end)) / 1000.0
    return {**a, "t_end": t_end, "y_corner_end": y_end, "H": d["height"]}


def _base(y, deriv: int):
    """CHN60 running top (right half mirrored), z = 0 at the crown top; y in metres."""
    a = _chn60()
    ya = np.abs(np.asarray(y, dtype=float)) * 1000.0
    sgn = np.sign(np.asarray(y, dtype=float))
    H = a["H"]
    out = np.empty_like(ya)
    # junction abscissae
    y12 = a["c1"][0] + a["r1"] * math.cos(a["a12"])
    y23 = a["c2"][0] + a["r2"] * math.cos(a["a23"])
    for (c, r, lo, hi) in ((a["c1"], a["r1"], -1.0, y12), (a["c2"], a["r2"], y12, y23),
                           (a["c3"], a["r3"], y23, np.inf)):
        m = (ya > lo) & (ya <= hi)
        dy = np.minimum(ya[m] - c[0], r * (1 - 1e-12))
        root = np.sqrt(r * r - dy * dy)
        if deriv == 0:
            out[m] = (c[1] + root - H) / 1000.0
        elif deriv == 1:
            out[m] = -dy / root * sgn[m]
        else:
            out[m] = -(r * r) / root ** 3 * 1000.0
    return out


def write_packaged_profiles(directory: str | Path | None = None) -> list[Path]:
    """(Re)write ``data/wheel_lma.csv`` and ``data/wheel_lm.csv`` from the dimensions."""
    base = Path(directory) if directory is not None else Path(__file__).parent.parent / "data"
    paths = []
    for name, dims in (("lma", LMA_DIMENSIONS_MM), ("lm", LM_DIMENSIONS_MM)):
        pts = reconstruct_wheel(dims)
        head = (f"# {name.upper()} wheel profile reconstructed by highfidelity.geometry.profiles."
                f"reconstruct_wheel from {'LMA' if name == 'lma' else 'LM'}_DIMENSIONS_MM\n"
                "# (published: flange height 27 mm, thickness 32 mm, tape circle 70 mm from the\n"
                "# inner face, tread slope at the tape circle; the arc radii are estimates).\n"
                "# s_m: lateral, outward from the tape circle; h_m: height above the tape-circle\n"
                "# point (the flange below, h < 0).  Replace with measured or drawing points.\n"
                "# s_m,h_m\n")
        body = "\n".join(f"{s:.7f},{h:.8f}" for s, h in pts)
        paths.append(atomic_write_text(base / WHEEL_PROFILES[name], head + body + "\n"))
    return paths


if __name__ == "__main__":  # python -m highfidelity.geometry.profiles  → rewrite the packaged CSVs
    for p in write_packaged_profiles():
        print(p)
