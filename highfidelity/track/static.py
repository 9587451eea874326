"""Static wheel loads on the frog's track model: what ``frog static`` and ``frog track``
report (deflection along each rail, rail-bottom stress along the loaded rail).

Rail-bottom stress at the output sections follows DESIGN §3.4 (:mod:`highfidelity.track.stress`).
For a static load that lies *inside* an element the element's end forces are
``K̃u − P·N(ξ)`` (the element's own load is not a nodal force), so the two nodes of that
element are corrected by the work-equivalent load ``P·N(ξ)``; at the load point itself the
moment follows from the element's corrected end forces by statics.  Loads at nodes (every
sleeper and quarter span by default) need no correction.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..params import ParameterError, check_number
from .beam import hermite_shape, stiffness_matrix
from .model import TrackModel, static_solve
from .stress import build_stress_recovery

__all__ = ["StaticResult", "static_check", "track_stiffness_n_per_m", "track_summary",
           "STIFFNESS_GRID_M"]

#: Where ``frog track`` reports the vertical track stiffness: every 0.25 m over the
#: point rail's first 3 m (the wheel-load transfer and the rail's weakest sections).
STIFFNESS_GRID_M = tuple(0.25 * i for i in range(13))

#: The frog side's running line: a load given on one of these at an x where that rail
#: does not exist goes to the other (wing before the point rail's tip, point behind it).
_RUNNING_PAIR = {"wing": "point", "point": "wing"}


@dataclass(frozen=True, eq=False)
class StaticResult:
    """Static response to wheel loads on one rail.

    Attributes
    ----------
    rail, position_m : the loaded rail and the reported load point.
    loads : tuple of (rail, x_m, load_n) actually applied.
    u : (ndof,) displacement vector, m / rad.
    deflection : dict rail → (x_m (n,), w_m (n,)), vertical deflection (down +) along each rail.
    sections_m, stress_pa : output sections of the loaded rail and their rail-bottom stress
        (Pa, tension +).
    deflection_at_load_m, stress_at_load_pa : values at ``position_m`` on ``rail``.
    load_point_stress_pa, load_point_deflection_m : at each of ``loads`` on ``rail`` (NaN
        for a load on another rail), the rail-bottom stress and deflection under it.
    track_stiffness_n_per_m : vertical track stiffness at ``position_m`` on ``rail``: a
        single load there ÷ the rail's deflection under it (the track's own property,
        whatever ``loads`` are).
    """

    rail: str
    position_m: float
    loads: tuple[tuple[str, float, float], ...]
    u: np.ndarray
    deflection: dict
    sections_m: np.ndarray
    stress_pa: np.ndarray
    deflection_at_load_m: float
    stress_at_load_pa: float
    load_point_stress_pa: np.ndarray
    load_point_deflection_m: np.ndarray
    track_stiffness_n_per_m: float

    def max_stress(self) -> tuple[float, float]:
        """(stress Pa, x m) of the largest rail-bottom stress on the loaded rail, over its
        output sections *and* the load points (a wheel between two sections is where the
        bending moment peaks)."""
        xs, ss = self._sections_and_loads()
        i = int(np.argmax(ss))
        return float(ss[i]), float(xs[i])

    def _sections_and_loads(self) -> tuple[np.ndarray, np.ndarray]:
        """(x m, stress Pa): the output sections, then the load points on the loaded rail."""
        lx, ls = self.load_points()
        return (np.concatenate([np.asarray(self.sections_m, float), lx]),
                np.concatenate([np.asarray(self.stress_pa, float), ls]))

    def load_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(x m, stress Pa) under each load that stands on the loaded rail."""
        on = [(float(x), float(sig)) for (r, x, _), sig
              in zip(self.loads, self.load_point_stress_pa) if r == self.rail]
        return (np.array([x for x, _ in on], dtype=float),
                np.array([v for _, v in on], dtype=float))

    def stress_line(self) -> tuple[np.ndarray, np.ndarray]:
        """(x m, stress Pa) along the loaded rail: its output sections and the load points
        on it, in order of x — the line ``frog static``'s figure draws.  Between two of
        these points no load acts, so the bending moment is linear in x there and the
        polyline is the rail's stress line (up to the section's variation); its maximum is
        :meth:`max_stress`'s."""
        xs, ss = self._sections_and_loads()
        order = np.argsort(xs, kind="stable")
        return xs[order], ss[order]

    @property
    def load_at_position_n(self) -> float:
        return float(sum(f for r, x, f in self.loads if r == self.rail and abs(x - self.position_m) < 1e-9))

    def to_json(self) -> dict:
        """JSON-ready dict (mm, MPa, kN, m)."""
        max_pa, max_x = self.max_stress()

        def _load(r, x, f, sig, w):
            item = {"rail": r, "x_m": float(x), "load_kn": float(f) / 1e3}
            if r == self.rail:
                item["rail_bottom_stress_mpa"] = float(sig) / 1e6
                item["deflection_mm"] = float(w) * 1e3
            return item

        return {
            "rail": self.rail,
            "position_m": float(self.position_m),
            "load_kn": self.load_at_position_n / 1e3,
            "deflection_mm": self.deflection_at_load_m * 1e3,
            "rail_bottom_stress_mpa": self.stress_at_load_pa / 1e6,
            "sections_m": [float(v) for v in self.sections_m],
            "stress_mpa": [float(v) for v in self.stress_pa / 1e6],
            "track_stiffness_kn_per_mm": self.track_stiffness_n_per_m / 1e6,
            "loads": [_load(r, x, f, sig, w) for (r, x, f), sig, w
                      in zip(self.loads, self.load_point_stress_pa, self.load_point_deflection_m)],
            "max_stress_mpa": max_pa / 1e6,
            "max_stress_x_m": max_x,
            "deflection_along": {
                name: {"x_m": [float(v) for v in x], "deflection_mm": [float(v) * 1e3 for v in w]}
                for name, (x, w) in self.deflection.items()
            },
        }


def _on_model(track: TrackModel, rail: str, x: float) -> str:
    """The rail that carries a load given on ``rail`` at x (see _RUNNING_PAIR)."""
    r = track.rail(rail)
    if r.node_x_m[0] - 1e-9 <= x <= r.node_x_m[-1] + 1e-9:
        return rail
    other = _RUNNING_PAIR.get(rail)
    if other is not None:
        o = track.rail(other)
        if o.node_x_m[0] - 1e-9 <= x <= o.node_x_m[-1] + 1e-9:
            return other
    raise ParameterError(
        f"position {x:g} m is outside rail {rail!r} (x = {r.node_x_m[0]:g} .. {r.node_x_m[-1]:g} m)"
    )


def static_check(
    track: TrackModel,
    *,
    rail: str,
    position_m: float,
    load_n: float | None = None,
    axle_loads_n: Sequence[tuple[float, float]] | None = None,
) -> StaticResult:
    # Long: argument checks, the solve and every quantity frog static reports.
    """Static vertical wheel loads on one rail: deflections and rail-bottom stress.

    Parameters
    ----------
    track : TrackModel
    rail : str
        ``plain``, ``wing``, ``point`` or ``wing_far``.  On the frog side's running line a
        wheel of ``axle_loads_n`` that falls where the named rail does not exist is put on
        the other running rail (wing before the tip, point behind the wing rail's end).
    position_m : float
        The load point that the result reports (must lie on ``rail``).
    load_n : float, optional
        One wheel load (N, down +) at ``position_m``.
    axle_loads_n : sequence of (x_m, load_n), optional
        Several wheel loads instead (e.g. a vehicle's static wheel loads).

    Returns
    -------
    StaticResult
    """
    if not isinstance(track, TrackModel):
        raise ParameterError(f"static_check: expected a TrackModel, got {type(track).__name__}")
    track.rail(rail)  # unknown rail → ParameterError
    pos = float(check_number("position_m", position_m))
    e, xi = track.locate(rail, pos)  # outside the rail → ParameterError
    if (load_n is None) == (axle_loads_n is None):
        raise ParameterError("static_check: give exactly one of load_n or axle_loads_n")
    if load_n is not None:
        wheel = [(pos, float(check_number("load_n", load_n, -1e8, 1e8)))]
    else:
        wheel = []
        for i, item in enumerate(axle_loads_n):
            try:
                x, f = item
            except (TypeError, ValueError):
                raise ParameterError(f"axle_loads_n[{i}]: expected (x_m, load_n), got {item!r}") from None
            wheel.append((float(check_number(f"axle_loads_n[{i}] x_m", x)),
                          float(check_number(f"axle_loads_n[{i}] load_n", f, -1e8, 1e8))))
        if not wheel:
            raise ParameterError("axle_loads_n: expected at least one (x_m, load_n)")
    loads = tuple((_on_model(track, rail, x), x, f) for x, f in wheel)
    u = static_solve(track, loads)

    deflection = {r.name: (r.node_x_m.copy(), u[r.dof_w].copy()) for r in track.rails}
    rec = build_stress_recovery(track, [rail])
    mesh = track.rail(rail)
    sigma = rec.stress(u)
    zi = mesh.node_centroid_height_m / mesh.node_i_vertical_m4
    weight = np.full(mesh.n_nodes, 0.5)
    weight[[0, -1]] = 1.0
    for r, x, f in loads:
        if r != rail:
            continue
        le, xe = track.locate(rail, x)
        n = hermite_shape(xe, float(mesh.elem_length_m[le]), float(mesh.elem_phi_vertical[le]))
        sigma[le] -= weight[le] * zi[le] * f * n[1]
        sigma[le + 1] += weight[le + 1] * zi[le + 1] * f * n[3]

    at = [_at_point(track, rail, u, loads, x) if r == rail else (np.nan, np.nan) for r, x, _ in loads]
    w_at, sig_at = _at_point(track, rail, u, loads, pos)
    return StaticResult(
        rail=rail, position_m=pos, loads=loads, u=u, deflection=deflection,
        sections_m=rec.x_m.copy(), stress_pa=sigma, deflection_at_load_m=w_at,
        stress_at_load_pa=sig_at,
        load_point_deflection_m=np.array([a[0] for a in at], dtype=float),
        load_point_stress_pa=np.array([a[1] for a in at], dtype=float),
        track_stiffness_n_per_m=float(track_stiffness_n_per_m(track, rail, [pos])[0]),
    )


def _at_point(track: TrackModel, rail: str, u: np.ndarray, loads, x: float) -> tuple[float, float]:
    """(deflection m, rail-bottom stress Pa) on ``rail`` at ``x`` under the static loads
    ``loads`` with displacements ``u``.

    The deflection is the element's shape functions times its nodal values.  The moment
    follows by statics from the element's end forces ``K̃u`` less its own loads' work-
    equivalent forces (those are not end forces), plus the loads that stand between the
    element's left node and x (a load exactly at x does not lever); σ = M z / I with the
    section taken linearly between the element's nodes.
    """
    mesh = track.rail(rail)
    e, xi = track.locate(rail, x)
    L = float(mesh.elem_length_m[e])
    phi = float(mesh.elem_phi_vertical[e])
    edofs = mesh.element_vertical_dofs()[e]
    w_at = float(hermite_shape(xi, L, phi) @ u[edofs])
    kmat = stiffness_matrix(track.turnout.youngs_modulus_pa, mesh.elem_i_vertical_m4[e], phi, L)
    f_end = kmat @ u[edofs]
    own = []
    for r, xl, f in loads:
        if r == rail:
            le, xe = track.locate(rail, xl)
            if le == e:
                own.append((xe, f))
                f_end -= f * hermite_shape(xe, L, phi)
    s_at = xi * L
    m_at = f_end[1] - f_end[0] * s_at
    for xe, f in own:
        if xe * L < s_at - 1e-12:
            m_at -= f * (s_at - xe * L)
    zi = mesh.node_centroid_height_m / mesh.node_i_vertical_m4
    zi_at = (1.0 - xi) * zi[e] + xi * zi[e + 1]
    return w_at, float(m_at * zi_at)


def track_stiffness_n_per_m(track: TrackModel, rail: str, x_m: Sequence[float]) -> np.ndarray:
    """Vertical track stiffness (N/m) on ``rail`` at each of ``x_m``: a single vertical
    load there ÷ the rail's deflection under it, the loads one at a time (the definition
    of the track's static stiffness, e.g. EN 13481-2's "track stiffness" / the receptance
    at zero frequency).  One factorisation of K, one solve per position."""
    xs = [float(check_number("position_m", x)) for x in x_m]
    mesh = track.rail(rail)
    out = np.empty(len(xs))
    for i, x in enumerate(xs):
        e, xi = track.locate(rail, x)
        u = static_solve(track, [(rail, x, 1.0)])
        edofs = mesh.element_vertical_dofs()[e]
        w = float(hermite_shape(xi, float(mesh.elem_length_m[e]), float(mesh.elem_phi_vertical[e])) @ u[edofs])
        if not w > 0.0:
            raise ParameterError(f"track stiffness: rail {rail!r} at x = {x:g} m does not deflect under a load")
        out[i] = 1.0 / w
    return out


def track_summary(track: TrackModel) -> dict:
    """What ``frog track --json`` prints: rails, elements, DOF count, output sections."""
    rec = build_stress_recovery(track)
    t = track.turnout
    rails = []
    for r in track.rails:
        rails.append({
            "name": r.name,
            "y_m": r.y_m,
            "x_start_m": float(r.node_x_m[0]),
            "x_end_m": float(r.node_x_m[-1]),
            "elements": r.n_elements,
            "nodes": r.n_nodes,
            "output_sections": int(np.count_nonzero(rec.rail == r.name)),
        })
    point = rec.select(rail="point", x_max_m=3.0)
    stiffness: dict = {"x_m": list(STIFFNESS_GRID_M)}
    for name in ("plain", "wing", "point"):  # null where the rail does not exist
        mesh = track.rail(name)
        on = [mesh.node_x_m[0] - 1e-9 <= x <= mesh.node_x_m[-1] + 1e-9 for x in STIFFNESS_GRID_M]
        k = iter(track_stiffness_n_per_m(track, name, [x for x, o in zip(STIFFNESS_GRID_M, on) if o]))
        stiffness[f"{name}_kn_per_mm"] = [round(float(next(k)) / 1e6, 2) if o else None for o in on]
    return {
        "dofs": int(track.ndof),
        "rails": rails,
        "baseplate_dofs": int(track.n_baseplate_dofs),
        "sleepers": int(track.sleeper_x_m.size),
        "sleeper_spacing_m": t.sleeper_spacing_m,
        "elements_per_span": int(t.elements_per_span),
        "element_length_m": t.element_length_m,
        "output_sections": int(rec.n_sections),
        "point_rail_sections_first_3m": int(point.n_sections),
        "nnz_stiffness": int(track.K.nnz),
        "half_bandwidth": int(track.bandwidth()),
        "x_start_m": float(track.sleeper_x_m[0]),
        "x_end_m": float(track.sleeper_x_m[-1]),
        "plate_pad_stiffness_applies_to": t.plate_pad_stiffness_applies_to,
        "track_stiffness": stiffness,
    }

