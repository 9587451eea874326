# Size: over 500 lines: the point-rail geometry and its file format, kept whole (another branch edits it).
"""Geometry of the movable point rail of the frog: running-top tables and variable section.

The point rail of a 1:N movable-point frog is planed from a full rail (CHN60 by default):
near its actual tip the head is planed on both sides down to the running-top width, its
top is planed lower than the wing rail's, and its foot is planed narrower; going back from
the tip all three relax until the full section is reached at the end of the transition.

``x_m`` is measured along the track from the point rail's **actual tip** (its front end);
the theoretical point (where the two running edges would meet) lies ``tip_offset_m`` in
front of it, at ``x_m = -tip_offset_m``.

The tables live in a TOML data file (default: the packaged ``data/point_rail.toml``, whose
header says where every default number comes from; the defaults are *estimates*).  An
engineer replaces them with drawing values; :meth:`PointRailGeometry.from_file` validates
the file and answers a bad one with a one-line :class:`~highfidelity.params.ParameterError`.

The section at ``x`` is the base outline cut by half-planes (Sutherland–Hodgman,
:func:`highfidelity.geometry.sections.clip_outline`)::

    upper part (z >= head_planing_bottom_z_m):  |y| <= head_width/2,  z <= H - head_cut
    lower part (z <  head_planing_bottom_z_m):  |y| <= foot_width/2

and its properties come from :func:`highfidelity.geometry.sections.polygon_properties`.
Assumptions: the planing is symmetric about the rail axis (so the section stays symmetric
and its principal axes stay horizontal/vertical); the planed top is flat for the section
properties (the few-mm crown lost is negligible) while the contact crown radius is its own
table; the head planing stops at ``head_planing_bottom_z_m`` (the head's underside).
"""
from __future__ import annotations

import dataclasses
import functools
import logging
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import tomli_w

from ..params import ParameterError, atomic_write_text, check_number, did_you_mean
from .sections import (
    SECTION_FIELDS,
    SectionProperties,
    _as_outline,
    chn60,
    chn60_outline,
    clip_outline,
    polygon_properties,
)

__all__ = ["PointRailGeometry", "TABLE_FIELDS"]

logger = logging.getLogger(__name__)

#: The per-station tables, in file order.
TABLE_FIELDS: tuple[str, ...] = (
    "x_m",
    "top_width_m",
    "top_lowering_m",
    "top_crown_radius_m",
    "head_width_m",
    "head_cut_m",
    "foot_width_m",
)
_SCALAR_FIELDS: tuple[str, ...] = ("crossing_number", "tip_offset_m", "head_planing_bottom_z_m")
#: Optional scalars (key: default).  ``wing_top_inset_m``: how far the wing rail's running
#: top lies toward the point rail compared with a CHN60 top whose gauge face lay on the
#: point rail's top-width line (see :func:`highfidelity.contact.tables.wing_top_offset_m`);
#: 0 = a plain CHN60 head against the point rail (the estimating rules).
_OPTIONAL_SCALARS: dict[str, float] = {"wing_top_inset_m": 0.0}
#: How tables are interpolated between stations: "pchip" (shape-preserving C¹ cubic, the
#: default for drawing data) or "linear" (the estimating rules, which are linear).
INTERPOLATIONS = ("pchip", "linear")
_TABLE_DOC = {
    "x_m": "stations from the actual tip of the point rail (m), strictly increasing",
    "top_width_m": "running-top width (m)",
    "top_lowering_m": "how far the point-rail top lies below the wing-rail top (m, + = lower)",
    "top_crown_radius_m": "transverse crown radius of the running top, for Hertz contact (m)",
    "head_width_m": "head width after planing (outline parameter, m)",
    "head_cut_m": "material planed off the head top (outline parameter, m)",
    "foot_width_m": "foot width after planing (outline parameter, m)",
}
#: Sub-intervals per table segment of the cached grid used by ``sections_along``.
_GRID_PER_SEGMENT = 8
_ON_LINE_TOL_M = 1e-12


#: The section grids computed in this process (:attr:`PointRailGeometry._grid`), by the
#: geometry's values (:meth:`PointRailGeometry._grid_key`).
_GRIDS: dict[str, dict[str, Any]] = {}


def _remember_grid(key: str, grid: dict[str, Any]) -> None:
    """Keep ``grid`` in :data:`_GRIDS` (the 8 newest: a long study over many geometries)."""
    if len(_GRIDS) >= 8:
        _GRIDS.pop(next(iter(_GRIDS)))
    _GRIDS[key] = grid


def _packaged_path_text() -> tuple[str, str]:
    ref = resources.files("highfidelity.data").joinpath("point_rail.toml")
    return "point_rail.toml (packaged)", ref.read_text()


@dataclasses.dataclass(frozen=True, eq=False)
class PointRailGeometry:
    """Tables along the point rail and the variable section they define.

    Parameters
    ----------
    x_m, top_width_m, top_lowering_m, top_crown_radius_m, head_width_m, head_cut_m,
    foot_width_m : 1-D arrays of equal length (see :data:`TABLE_FIELDS`); values between
        stations are interpolated linearly, beyond the last station they stay at the last
        station's values.  The last station must describe the full section (no planing).
    crossing_number : N of the 1:N crossing (N = cot α of the crossing angle α)
    tip_offset_m : distance from the theoretical point back to the actual tip
    head_planing_bottom_z_m : height above the rail bottom where the head planing stops
    base_outline_m : the unplaned outline (default CHN60, :func:`chn60_outline`)
    interpolation : "pchip" or "linear" (:data:`INTERPOLATIONS`)
    wing_top_inset_m : how far the wing rail's running top lies toward the point rail,
        compared with a CHN60 top whose gauge face lay on the point rail's top-width line
        (0: a plain CHN60 wing head; used by the contact tables only)
    """

    x_m: np.ndarray
    top_width_m: np.ndarray
    top_lowering_m: np.ndarray
    top_crown_radius_m: np.ndarray
    head_width_m: np.ndarray
    head_cut_m: np.ndarray
    foot_width_m: np.ndarray
    crossing_number: float = 18.0
    tip_offset_m: float = 0.18
    head_planing_bottom_z_m: float = 0.1275
    base_outline_m: np.ndarray | None = None
    interpolation: str = "pchip"
    wing_top_inset_m: float = 0.0

    # ---------------------------------------------------------------- validation
    def __post_init__(self) -> None:
        if self.interpolation not in INTERPOLATIONS:
            raise ParameterError(f"point_rail.interpolation: {self.interpolation!r} is not one of "
                                 f"{list(INTERPOLATIONS)}{did_you_mean(self.interpolation, INTERPOLATIONS)}")
        n = None
        for name in TABLE_FIELDS:
            arr = self._table(name, getattr(self, name))
            if n is None:
                n = len(arr)
            elif len(arr) != n:
                raise ParameterError(
                    f"point_rail.{name}: has {len(arr)} values but x_m has {n}"
                )
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        x = self.x_m
        if n < 2:
            raise ParameterError(f"point_rail.x_m: needs at least 2 stations, got {n}")
        if x[0] < 0.0:
            raise ParameterError(f"point_rail.x_m: starts at {x[0]:g} m; x is measured from the actual tip, so x_m[0] >= 0")
        bad = np.flatnonzero(np.diff(x) <= 0.0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ParameterError(
                f"point_rail.x_m: must be strictly increasing, but x_m[{i}] = {x[i]:g} <= x_m[{i - 1}] = {x[i - 1]:g}"
            )
        for name in ("top_width_m", "top_crown_radius_m", "head_width_m", "foot_width_m"):
            self._require(name, lambda a: a > 0.0, "> 0")
        for name in ("top_lowering_m", "head_cut_m"):
            self._require(name, lambda a: a >= 0.0, ">= 0")
        object.__setattr__(self, "crossing_number",
                           check_number("point_rail.crossing_number", self.crossing_number, 1.0, None, lo_open=True))
        object.__setattr__(self, "tip_offset_m",
                           check_number("point_rail.tip_offset_m", self.tip_offset_m, 0.0, None))
        object.__setattr__(self, "wing_top_inset_m",
                           check_number("point_rail.wing_top_inset_m", self.wing_top_inset_m, 0.0, 0.03))
        base = chn60_outline() if self.base_outline_m is None else _as_outline(self.base_outline_m, "point_rail.base_outline_m")
        base.setflags(write=False)
        object.__setattr__(self, "_base", base)
        if self.base_outline_m is not None:
            object.__setattr__(self, "base_outline_m", base)
        zmin, zmax = float(base[:, 1].min()), float(base[:, 1].max())
        object.__setattr__(self, "head_planing_bottom_z_m",
                           check_number("point_rail.head_planing_bottom_z_m", self.head_planing_bottom_z_m,
                                        zmin, zmax, lo_open=True, hi_open=True))
        zs = self.head_planing_bottom_z_m
        max_cut = zmax - zs
        i = int(np.argmax(self.head_cut_m))
        if self.head_cut_m[i] >= max_cut:
            raise ParameterError(
                f"point_rail.head_cut_m[{i}] = {self.head_cut_m[i]:g} m reaches below "
                f"head_planing_bottom_z_m (at most {max_cut:g} m)"
            )
        # the last station must leave the base outline untouched
        y_head = float(np.abs(base[base[:, 1] >= zs, 0]).max())
        y_foot = float(np.abs(base[base[:, 1] <= zs, 0]).max())
        tol = 1e-9
        last = f"the last station (x_m = {x[-1]:g}) must be the full section"
        if self.head_cut_m[-1] > tol:
            raise ParameterError(f"point_rail.head_cut_m: {last}, i.e. head_cut_m = 0, got {self.head_cut_m[-1]:g}")
        if self.head_width_m[-1] / 2.0 < y_head - tol:
            raise ParameterError(
                f"point_rail.head_width_m: {last}, i.e. head_width_m >= {2 * y_head:g}, got {self.head_width_m[-1]:g}"
            )
        if self.foot_width_m[-1] / 2.0 < y_foot - tol:
            raise ParameterError(
                f"point_rail.foot_width_m: {last}, i.e. foot_width_m >= {2 * y_foot:g}, got {self.foot_width_m[-1]:g}"
            )

    @staticmethod
    def _table(name: str, value: Any) -> np.ndarray:
        if isinstance(value, (str, bytes)) or value is None:
            raise ParameterError(f"point_rail.{name}: expected a list of numbers, got {value!r}")
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"point_rail.{name}: expected a list of numbers, got {value!r}") from None
        if arr.ndim != 1:
            raise ParameterError(f"point_rail.{name}: expected a 1-D list of numbers, got shape {arr.shape}")
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"point_rail.{name}[{i}]: expected a finite number, got {float(arr[i])!r}")
        return arr.copy()

    def _require(self, name: str, ok, text: str) -> None:
        arr = getattr(self, name)
        bad = np.flatnonzero(~ok(arr))
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"point_rail.{name}[{i}] = {arr[i]:g} must be {text}")

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_crossing_rules(
        cls,
        *,
        crossing_number: float = 18.0,
        tip_width_m: float = 0.010,
        lowering_at_20mm_m: float = 0.003,
        level_width_m: float = 0.050,
        full_head_width_m: float = 0.073,
        full_foot_width_m: float = 0.150,
        foot_overhang_m: float = 0.02825,
        crown_radius_m: float = 0.300,
        head_planing_bottom_z_m: float = 0.1275,
    ) -> "PointRailGeometry":
        """Tables from the estimating rules of the packaged defaults (see its header).

        * running-edge spacing ``w(d) = d / N`` at distance d behind the theoretical point
          (the two running edges diverge at the crossing angle, tan α = 1/N);
          actual tip where ``w = tip_width_m``, so ``tip_offset_m = N · tip_width_m``;
        * top width = head width = ``min(w, full_head_width_m)``;
        * lowering linear in w: ``lowering_at_20mm_m`` at 20 mm, 0 from
          ``level_width_m`` on (extrapolated linearly below 20 mm); head cut = lowering
          (point and wing rails seated at the same level);
        * foot width ``min(full_foot_width_m, w + 2 · foot_overhang_m)``: the foot edge may
          reach under the closed wing rail's head as far as that rail's web face;
        * crown radius constant;
        * stations at the key widths (tip, 20, 35, 50 mm, full head, full foot) and midway
          between them; the transition ends where the foot is no longer planed.
        """
        n = float(crossing_number)
        w_foot_full = full_foot_width_m - 2.0 * foot_overhang_m
        keys = sorted({tip_width_m, 0.020, 0.035, 0.050, full_head_width_m, w_foot_full})
        keys = [k for k in keys if tip_width_m <= k <= max(w_foot_full, full_head_width_m)]
        w = np.array(sorted(set(keys) | {0.5 * (a + b) for a, b in zip(keys[:-1], keys[1:])}))
        tip_offset = n * tip_width_m
        x = n * w - tip_offset
        top = np.minimum(w, full_head_width_m)
        low = np.maximum(0.0, lowering_at_20mm_m * (level_width_m - w) / (level_width_m - 0.020))
        foot = np.minimum(full_foot_width_m, w + 2.0 * foot_overhang_m)
        return cls(
            x_m=np.round(x, 12), top_width_m=np.round(top, 12), top_lowering_m=np.round(low, 12),
            top_crown_radius_m=np.full_like(x, crown_radius_m), head_width_m=np.round(top, 12),
            head_cut_m=np.round(low, 12), foot_width_m=np.round(foot, 12),
            crossing_number=n, tip_offset_m=round(tip_offset, 12),
            head_planing_bottom_z_m=head_planing_bottom_z_m, interpolation="linear",
        )

    @classmethod
    def from_file(cls, path: str | Path | None = None) -> "PointRailGeometry":
        """Load the geometry from a TOML file (default: the packaged ``data/point_rail.toml``).

        Raises
        ------
        ParameterError
            One line naming the file and the problem: missing or unknown key (with a
            "did you mean" hint), non-increasing x, negative width, NaN, wrong lengths ...
        """
        if path is None:
            label, text = _packaged_path_text()
        else:
            label = str(path)
            try:
                text = Path(path).read_text()
            except FileNotFoundError:
                raise ParameterError(f"{label}: file not found") from None
            except (OSError, UnicodeDecodeError) as exc:  # a directory, no permission, binary
                raise ParameterError(f"{label}: cannot be read as a TOML text file "
                                     f"({type(exc).__name__})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{label}: not valid TOML ({exc})") from None
        try:
            return cls._from_mapping(data)
        except ParameterError as exc:
            raise ParameterError(f"{label}: {exc}") from None

    @classmethod
    def _from_mapping(cls, data: Mapping[str, Any]) -> "PointRailGeometry":
        for key in data:
            if key != "point_rail":
                raise ParameterError(f"unknown top-level table {key!r}{did_you_mean(key, ['point_rail'])}")
        if "point_rail" not in data:
            raise ParameterError("missing table [point_rail]")
        pr = data["point_rail"]
        allowed = set(_SCALAR_FIELDS) | set(_OPTIONAL_SCALARS) | {"stations", "base_outline", "interpolation"}
        for key in pr:
            if key not in allowed:
                raise ParameterError(f"point_rail: unknown key {key!r}{did_you_mean(key, sorted(allowed))}")
        for key in _SCALAR_FIELDS + ("stations",):
            if key not in pr:
                raise ParameterError(f"point_rail: missing key {key!r}")
        st = pr["stations"]
        if not isinstance(st, Mapping):
            raise ParameterError("point_rail.stations: expected a table of lists")
        for key in st:
            if key not in TABLE_FIELDS:
                raise ParameterError(f"point_rail.stations: unknown key {key!r}{did_you_mean(key, TABLE_FIELDS)}")
        for key in TABLE_FIELDS:
            if key not in st:
                raise ParameterError(f"point_rail.stations: missing key {key!r}")
        base = None
        if "base_outline" in pr:
            bo = pr["base_outline"]
            if not isinstance(bo, Mapping) or set(bo) != {"y_m", "z_m"}:
                raise ParameterError("point_rail.base_outline: expected keys 'y_m' and 'z_m'")
            yb, zb = cls._table("base_outline.y_m", bo["y_m"]), cls._table("base_outline.z_m", bo["z_m"])
            if len(yb) != len(zb):
                raise ParameterError("point_rail.base_outline: y_m and z_m differ in length")
            base = np.c_[yb, zb]
        return cls(
            **{k: st[k] for k in TABLE_FIELDS},
            **{k: pr[k] for k in _SCALAR_FIELDS},
            base_outline_m=base,
            interpolation=pr.get("interpolation", "pchip"),
            **{k: pr.get(k, default) for k, default in _OPTIONAL_SCALARS.items()},
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {k: float(getattr(self, k)) for k in _SCALAR_FIELDS + tuple(_OPTIONAL_SCALARS)}
        out["interpolation"] = self.interpolation
        out["stations"] = {k: [float(v) for v in getattr(self, k)] for k in TABLE_FIELDS}
        if self.base_outline_m is not None:
            out["base_outline"] = {"y_m": [float(v) for v in self._base[:, 0]],
                                   "z_m": [float(v) for v in self._base[:, 1]]}
        return {"point_rail": out}

    def to_file(self, path: str | Path) -> Path:
        """Write the geometry as TOML (readable by :meth:`from_file`); returns the path."""
        path = Path(path)
        head = "# Point-rail geometry (frog-fatigue).  Keys documented in highfidelity/data/point_rail.toml.\n"
        for k in TABLE_FIELDS:
            head += f"#   {k}: {_TABLE_DOC[k]}\n"
        return atomic_write_text(path, head + tomli_w.dumps(self.to_dict()))

    # ---------------------------------------------------------------- tables
    @property
    def transition_length_m(self) -> float:
        """x of the end of the transition (the last station, where the section is full)."""
        return float(self.x_m[-1])

    @property
    def crossing_angle_rad(self) -> float:
        """Crossing angle α with cot α = N."""
        return math.atan(1.0 / self.crossing_number)

    def _x(self, x_m, name: str = "x_m") -> np.ndarray:
        x = np.asarray(x_m, dtype=float)
        if not np.all(np.isfinite(x)):
            raise ParameterError(f"point_rail {name}: expected finite positions")
        if np.any(x < self.x_m[0]):
            raise ParameterError(
                f"point_rail {name}: {float(np.min(x)):g} m lies before the actual tip (x_m >= {self.x_m[0]:g})"
            )
        return x

    @functools.cached_property
    def _pchip(self) -> dict:
        # Shape-preserving C1 interpolation of every table (never piecewise-linear: a
        # kink in the lowering or the width is a kink in the wheel's path), constant
        # beyond the last station.
        from scipy.interpolate import PchipInterpolator  # lazy: keep the import light

        return {k: PchipInterpolator(self.x_m, getattr(self, k), extrapolate=False)
                for k in TABLE_FIELDS[1:]}

    def _interp(self, name: str, x_m, nu: int = 0):
        x = np.minimum(self._x(x_m), self.x_m[-1])
        if self.interpolation == "linear":
            tab = getattr(self, name)
            if nu == 0:
                v = np.interp(x, self.x_m, tab)
            else:  # slope of the segment (the right one at a station)
                i = np.clip(np.searchsorted(self.x_m, x, side="right") - 1, 0, self.x_m.size - 2)
                v = (tab[i + 1] - tab[i]) / (self.x_m[i + 1] - self.x_m[i])
        else:
            v = self._pchip[name](x, nu)
        return float(v) if np.ndim(v) == 0 else v

    def top_width_slope_at(self, x_m):
        """dw/dx of the running-top width at x."""
        return self._interp("top_width_m", x_m, 1)

    @property
    def full_width_x_m(self) -> float:
        """First station where the running top reaches its largest width."""
        return float(self.x_m[int(np.argmax(self.top_width_m >= self.top_width_m.max() - 1e-12))])

    def top_width_at(self, x_m):
        """Running-top width (m) at x (scalar or array)."""
        return self._interp("top_width_m", x_m)

    def top_lowering_at(self, x_m):
        """Point-rail top below the wing-rail top (m, positive = lower) at x."""
        return self._interp("top_lowering_m", x_m)

    def top_crown_radius_at(self, x_m):
        """Transverse crown radius of the running top (m) at x."""
        return self._interp("top_crown_radius_m", x_m)

    # ---------------------------------------------------------------- sections
    def outline_at(self, x_m: float) -> np.ndarray:
        """The planed outline (n, 2) of (y, z) in metres at x (counter-clockwise, open)."""
        x = float(self._x(x_m))
        base = self._base
        if x >= self.transition_length_m:
            return base.copy()
        hw = self._interp("head_width_m", x)
        cut = self._interp("head_cut_m", x)
        fw = self._interp("foot_width_m", x)
        zs = self.head_planing_bottom_z_m
        ztop = float(base[:, 1].max())
        upper = clip_outline(base, (0.0, -1.0), -zs)
        for n, c in (((1.0, 0.0), hw / 2.0), ((-1.0, 0.0), hw / 2.0), ((0.0, 1.0), ztop - cut)):
            upper = clip_outline(upper, n, c)
        lower = clip_outline(base, (0.0, 1.0), zs)
        for n, c in (((1.0, 0.0), fw / 2.0), ((-1.0, 0.0), fw / 2.0)):
            lower = clip_outline(lower, n, c)
        return _join_at_level(lower, upper, zs)

    def section_at(self, x_m: float) -> SectionProperties:
        """Section properties at x; x at or beyond the transition gives the full section.

        ``head_width_m`` is the planed head width where that is narrower than the
        polygon's widest upper chord (which, below a narrow planed head, is the web top).
        """
        x = float(self._x(x_m))
        if x >= self.transition_length_m:
            return self.full_section
        props = polygon_properties(self.outline_at(x))
        hw = self._interp("head_width_m", x)
        return dataclasses.replace(props, head_width_m=min(props.head_width_m, hw))

    @functools.cached_property
    def full_section(self) -> SectionProperties:
        """Properties of the unplaned base section (CHN60 by default)."""
        return chn60() if self.base_outline_m is None else polygon_properties(self._base)

    def _grid_key(self) -> str:
        """SHA-256 of every field's value: two geometries with equal tables share a grid."""
        import hashlib

        h = hashlib.sha256()
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            h.update(f.name.encode())
            if v is None or isinstance(v, str):
                h.update(repr(v).encode())
            else:
                h.update(np.ascontiguousarray(v, dtype=float).tobytes())
        return h.hexdigest()

    @functools.cached_property
    def _grid(self) -> dict[str, Any]:
        # Exact sections on every table station and _GRID_PER_SEGMENT sub-stations per
        # segment.  The tables are C1 cubics between stations, so the properties are
        # smooth inside a segment and may change curvature only at stations: one not-a-knot cubic spline per
        # segment, joined into a piecewise polynomial (error ~h⁴; the tests bound it).
        # Computed once per process and tables (≈ 1 s): the track assembly and the
        # stress recovery read the same file into two instances.
        key = self._grid_key()
        if key in _GRIDS:
            return _GRIDS[key]
        from scipy.interpolate import CubicSpline, PPoly  # lazy: keep the import light

        segs = list(zip(self.x_m[:-1], self.x_m[1:]))
        xs = [np.linspace(a, b, _GRID_PER_SEGMENT + 1) for a, b in segs]
        rows = {x: self.section_at(x) for x in np.unique(np.concatenate(xs))}
        out = {}
        for f in SECTION_FIELDS:
            coefs, bps = [], [xs[0][:1]]
            for xi in xs:
                sp = CubicSpline(xi, [getattr(rows[x], f) for x in xi], bc_type="not-a-knot")
                coefs.append(sp.c)
                bps.append(sp.x[1:])
            out[f] = PPoly(np.concatenate(coefs, axis=1), np.concatenate(bps), extrapolate=False)
        logger.debug("point rail: cached %d exact sections", len(rows))
        _remember_grid(key, out)
        return out

    def grid_key(self) -> str:
        """The key of this geometry's section grid (every field's value, SHA-256)."""
        return self._grid_key()

    def grid_arrays(self) -> dict[str, dict[str, np.ndarray]]:
        """The section grid as arrays (per field the piecewise cubic's coefficients ``c``
        and breakpoints ``x``), computed if needed: what :meth:`adopt_grid_arrays` takes
        back, e.g. in another process from a disk cache
        (:mod:`highfidelity.solver.table_cache`)."""
        return {f: {"c": pp.c, "x": pp.x} for f, pp in self._grid.items()}

    def adopt_grid_arrays(self, arrays: dict[str, dict[str, np.ndarray]]) -> None:
        """Take a section grid of :meth:`grid_arrays` (of a geometry with this one's
        values) into this process's memo instead of computing it: the same coefficients,
        so the same sections to the last bit."""
        from scipy.interpolate import PPoly

        if set(arrays) != set(SECTION_FIELDS):
            raise ValueError("a section grid needs every section field")
        key = self._grid_key()
        if key not in _GRIDS:
            _remember_grid(key, {f: PPoly(arrays[f]["c"], arrays[f]["x"], extrapolate=False)
                                 for f in SECTION_FIELDS})

    def has_grid(self) -> bool:
        """Whether this process holds the section grid already (computed or adopted)."""
        return self._grid_key() in _GRIDS

    def sections_along(self, x_m) -> dict[str, np.ndarray]:
        """Section properties at many stations, vectorised.

        Returns a dict with the field names of :class:`SectionProperties`, each an array
        shaped like ``x_m``.  Values come from exact sections cached on a grid (table
        stations plus 8 sub-stations per table segment, computed once per geometry, about
        0.2 s) and piecewise-cubic interpolation inside each table segment (relative error
        < 1e-5 on the default geometry); beyond the transition, the full section.
        """
        x = self._x(x_m)
        xc = np.minimum(x, self.transition_length_m)
        out = {f: np.asarray(pp(xc)) for f, pp in self._grid.items()}
        # the running-top width kinks inside a segment where the planed width passes the
        # base head width, so take it from the table (equal to section_at's value)
        out["head_width_m"] = np.minimum(self._interp("head_width_m", xc), self.full_section.head_width_m)
        return out


def _join_at_level(lower: np.ndarray, upper: np.ndarray, z_m: float) -> np.ndarray:
    """Union of two CCW polygons that touch along the horizontal line z = z_m.

    ``upper`` lies above the line and ``lower`` below; the upper's bottom edge must lie
    within the lower's top edge (true here: the head planing only narrows the chord).
    The union is the lower polygon with its top edge replaced by a detour round the upper.
    """
    if len(upper) == 0:
        return lower
    if len(lower) == 0:
        return upper

    def path(p: np.ndarray) -> np.ndarray:
        on = np.abs(p[:, 1] - z_m) <= _ON_LINE_TOL_M
        nxt = np.roll(on, -1)
        last = np.flatnonzero(on & ~nxt)  # last vertex of the run along the line
        first = np.flatnonzero(on & ~np.roll(on, 1))
        if len(last) != 1 or len(first) != 1:
            raise ParameterError("point rail: the planing cut meets the section in more than one chord")
        i, j = int(last[0]), int(first[0])
        idx = (np.arange(i, i + ((j - i) % len(p)) + 1)) % len(p)
        return p[idx]

    return np.vstack([path(lower), path(upper)])
