"""Rail-bottom bending stress recovery (DESIGN §3.4), precomputed as a linear map of u.

The source study's method: the element nodal forces and moments follow from the element
stiffness times the element's nodal displacements, inertia terms neglected,

    [F_i, M_i, F_i+1, M_i+1]ᵀ = K̃_e [w_i, θ_i, w_i+1, θ_i+1]ᵀ,

then the curvature ``∂φ/∂x = −M/(E I(x))``, the strain ``ε = (∂φ/∂x)·z`` and the stress
``σ = E ε`` with z the distance from the rail bottom to the section's centroid.

Signs.  With w positive down and θ ≈ dw/dx (see :mod:`highfidelity.track.beam`), the element
end moments are ``M_i = M_s(x_i)`` and ``M_i+1 = −M_s(x_i+1)``, where ``M_s`` is the
internal **sagging** moment (bottom fibre in tension).  We report the rail-bottom stress
``σ = M_s · z / I(x)``, **tension positive**, so a wheel load produces positive stress
under it.  (In DESIGN's formula ``φ`` is the rotation whose x-derivative is minus the
sagging curvature, so ``ε = −(∂φ/∂x)·z`` reaches the bottom fibre with this sign; E cancels.)

Output sections are mesh nodes.  At an interior node the moments of the elements on its
left and right are **averaged** (they differ only where the discretisation is not exact,
e.g. under distributed inertia forces); at a rail end the single element's moment is used.
``I(x)`` and ``z(x)`` are the section's own properties at the node (the point rail's
variable section from its geometry file), while the moment comes from the elements'
mid-point properties through K̃.

Because σ at a section is linear in u, each section stores six DOF indices (w, θ of the
node and its two neighbours) and six coefficients: ``σ_s = Σ_j coef[s, j]·u[dof[s, j]]``.
End sections pad the unused slots with coefficient 0.

References
----------
.. [1] J. S. Przemieniecki, *Theory of Matrix Structural Analysis*, 1968 (element forces
   from the element stiffness).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np
from numba import njit

from ..kernel_cache import guard
from ..params import ParameterError, check_number
from .beam import stiffness_matrix

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = [
    "StressRecovery",
    "build_stress_recovery",
    "build_point_rail_sections",
    "fixed_end_moment",
    "FINE_LENGTH_M",
    "FINE_STEP_M",
    "section_coefficients",
    "recover_stress",
    "stress_history",
]

#: Sections per node: w, θ of nodes j−1, j, j+1.
WIDTH = 6


def section_coefficients(
    elem_dofs: np.ndarray,
    elem_k: np.ndarray,
    node_centroid_height_m: np.ndarray,
    node_i_m4: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-node DOFs and coefficients of the rail-bottom stress of one beam.

    Parameters
    ----------
    elem_dofs : (ne, 4) int
        Global DOFs ``[w_e, θ_e, w_e+1, θ_e+1]`` of each element, consecutive elements.
    elem_k : (ne, 4, 4)
        Element stiffness matrices K̃_e (vertical bending).
    node_centroid_height_m, node_i_m4 : (ne + 1,)
        Section at each node: centroid height above the rail bottom z and I.

    Returns
    -------
    dofs : (ne + 1, 6) int64
    coefs : (ne + 1, 6) float, units Pa/m or Pa/rad
        ``σ_j = Σ coefs[j] · u[dofs[j]]`` in Pa, rail bottom tension positive.
    """
    elem_dofs = np.asarray(elem_dofs, dtype=np.int64)
    ne = elem_dofs.shape[0]
    n = ne + 1
    dofs = np.empty((n, WIDTH), dtype=np.int64)
    coefs = np.zeros((n, WIDTH))
    # slots 0..3 take the left element's DOFs, slots 2..5 the right element's
    dofs[1:, 0:4] = elem_dofs
    dofs[:-1, 2:6] = elem_dofs
    dofs[0, 0:2] = elem_dofs[0, 0:2]  # padding (coefficient 0)
    dofs[-1, 4:6] = elem_dofs[-1, 2:4]
    weight = np.full(n, 0.5)
    weight[[0, -1]] = 1.0
    # sagging moment at the left end of element e: +row 1; at its right end: −row 3
    coefs[:-1, 2:6] += weight[:-1, None] * elem_k[:, 1, :]
    coefs[1:, 0:4] -= weight[1:, None] * elem_k[:, 3, :]
    coefs *= (np.asarray(node_centroid_height_m) / np.asarray(node_i_m4))[:, None]
    return dofs, coefs


#: The point rail's first FINE_LENGTH_M carry an output section every FINE_STEP_M (so the
#: critical section is not quantised to the 0.15 m node spacing); nodes beyond.
FINE_LENGTH_M = 2.5
FINE_STEP_M = 0.05


def fixed_end_moment(x_m, a_m, length_m):
    """Sagging moment at x of an element clamped at both ends under a unit load at a.

    Euler–Bernoulli fixed–fixed beam (the reactions are the Hermite-consistent nodal
    loads of the load, which the solver applies): M(x) = −a b²/L² + R_A x − ⟨x − a⟩ with
    R_A = b²(3a + b)/L³, b = L − a (per newton of load).
    """
    x, a, L = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x_m, a_m, length_m)))
    b = L - a
    ra = b * b * (3.0 * a + b) / L ** 3
    return -a * b * b / (L * L) + ra * x - np.maximum(x - a, 0.0)


@njit(cache=True)
def fixed_end_moment_kernel(x, a, L):
    """Scalar twin of :func:`fixed_end_moment` for the time loop."""
    b = L - a
    m = -a * b * b / (L * L) + b * b * (3.0 * a + b) / (L * L * L) * x
    if x > a:
        m -= x - a
    return m


@dataclass(frozen=True, eq=False)
class StressRecovery:
    """Linear map u → rail-bottom stress at output sections.

    Attributes
    ----------
    x_m : (ns,) section positions; rail : (ns,) rail name per section;
    dofs : (ns, 6) int64 and coefs : (ns, 6) float — ``σ = Σ coefs·u[dofs]`` (Pa).
    """

    x_m: np.ndarray
    rail: np.ndarray
    dofs: np.ndarray
    coefs: np.ndarray
    #: for sections that take wheel loads inside their element into account (the point
    #: rail's): the element's start x, length, the section's distance from the start and
    #: z/I there; elem_len = 0 marks a node-averaged section (no load term)
    elem_x0_m: np.ndarray | None = None
    elem_len_m: np.ndarray | None = None
    local_x_m: np.ndarray | None = None
    z_over_i: np.ndarray | None = None

    def load_terms(self):
        """The four load-term arrays (zeros where not set)."""
        n = self.n_sections
        z = np.zeros(n)
        return tuple(z.copy() if v is None else np.asarray(v, dtype=float)
                     for v in (self.elem_x0_m, self.elem_len_m, self.local_x_m, self.z_over_i))

    @property
    def n_sections(self) -> int:
        return int(self.x_m.size)

    def select(self, rail: str | None = None, x_min_m: float | None = None, x_max_m: float | None = None) -> "StressRecovery":
        """The sections of one rail and/or an x range (a new object)."""
        keep = np.ones(self.n_sections, dtype=bool)
        if rail is not None:
            names = sorted(set(self.rail.tolist()))
            if rail not in names:
                raise ParameterError(f"stress sections: no rail {rail!r}; choose one of {', '.join(names)}")
            keep &= self.rail == rail
        if x_min_m is not None:
            keep &= self.x_m >= check_number("x_min_m", x_min_m) - 1e-9
        if x_max_m is not None:
            keep &= self.x_m <= check_number("x_max_m", x_max_m) + 1e-9
        return StressRecovery(self.x_m[keep], self.rail[keep], self.dofs[keep], self.coefs[keep],
                              *(v[keep] for v in self.load_terms()))

    def stress(self, u: np.ndarray) -> np.ndarray:
        """Rail-bottom stress (Pa) at every section for one displacement vector."""
        u = np.ascontiguousarray(u, dtype=float)
        if u.ndim != 1 or (self.dofs.size and u.size <= int(self.dofs.max())):
            raise ParameterError(f"stress: expected a displacement vector covering DOF {int(self.dofs.max())}, got shape {u.shape}")
        out = np.empty(self.n_sections)
        recover_stress(u, self.dofs, self.coefs, out)
        return out


def build_stress_recovery(track, rails: Iterable[str] | None = None) -> StressRecovery:
    """Output sections at every node of the given rails (default: all rails).

    This covers every node of the point rail from its tip (DESIGN §3.4 asks for at
    least its first 3 m) and every node along every other rail.
    """
    names = track.rail_names if rails is None else tuple(rails)
    E = track.turnout.youngs_modulus_pa
    xs, rs, ds, cs = [], [], [], []
    for name in names:
        r = track.rail(name)
        k = stiffness_matrix(E, r.elem_i_vertical_m4, r.elem_phi_vertical, r.elem_length_m)
        d, c = section_coefficients(r.element_vertical_dofs(), k, r.node_centroid_height_m, r.node_i_vertical_m4)
        xs.append(r.node_x_m)
        rs.append(np.full(r.n_nodes, name, dtype=object))
        ds.append(d)
        cs.append(c)
    return StressRecovery(
        x_m=np.concatenate(xs),
        rail=np.concatenate(rs).astype(str),
        dofs=np.ascontiguousarray(np.concatenate(ds)),
        coefs=np.ascontiguousarray(np.concatenate(cs)),
    )


def build_point_rail_sections(track, geometry, fine_length_m: float = FINE_LENGTH_M,
                              fine_step_m: float = FINE_STEP_M) -> StressRecovery:
    """Point-rail sections every ``fine_step_m`` over its first ``fine_length_m``, then at
    every node, each with the exact moment inside its element.

    The moment at a section x in element e is the element's sagging moment from its end
    forces K̃_e u_e, linear between its two ends (no distributed load; inertia neglected,
    DESIGN §3.4), plus, for every wheel standing on the element, the moment of the load
    and its consistent nodal reactions (:func:`fixed_end_moment`, added in the time loop
    from the contact forces) — statics of the element, exact for the FE solution.  A
    section on a node belongs to the element on its right (the last node: its left).
    ``z/I`` is the section's own at x (the variable section from ``geometry``).
    """
    r = track.rail("point")
    nx = r.node_x_m
    fine = np.round(np.arange(0.0, fine_length_m + 0.5 * fine_step_m, fine_step_m), 9)
    fine = fine[(fine >= nx[0]) & (fine <= nx[-1])]
    xs = np.unique(np.concatenate([fine, nx[nx > fine_length_m + 1e-9]]))
    e = np.clip(np.searchsorted(nx, xs + 1e-9, side="right") - 1, 0, nx.size - 2)
    L = r.elem_length_m[e]
    loc = np.clip(xs - nx[e], 0.0, L)
    E = track.turnout.youngs_modulus_pa
    k = stiffness_matrix(E, r.elem_i_vertical_m4, r.elem_phi_vertical, r.elem_length_m)[e]
    xi = (loc / L)[:, None]
    row = (1.0 - xi) * k[:, 1, :] - xi * k[:, 3, :]  # sagging moment, linear in the element
    inside = xs < geometry.transition_length_m
    zc = np.full(xs.shape, float(geometry.full_section.centroid_height_m))
    iv = np.full(xs.shape, float(geometry.full_section.i_vertical_m4))
    if np.any(inside):
        sec = geometry.sections_along(xs[inside])
        zc[inside] = sec["centroid_height_m"]
        iv[inside] = sec["i_vertical_m4"]
    zi = zc / iv
    dofs = np.zeros((xs.size, WIDTH), dtype=np.int64)
    coefs = np.zeros((xs.size, WIDTH))
    ed = r.element_vertical_dofs()[e]
    dofs[:, 2:6] = ed
    dofs[:, 0:2] = ed[:, 0:2]  # padding (coefficient 0)
    coefs[:, 2:6] = row * zi[:, None]
    return StressRecovery(xs, np.full(xs.size, "point"), dofs, coefs,
                          nx[e].astype(float), L.astype(float), loc.astype(float), zi)


@njit(cache=True)
def recover_stress(u, dofs, coefs, out):
    """``out[s] = Σ_j coefs[s, j] · u[dofs[s, j]]`` (Pa) — for use inside a time loop."""
    ns, width = dofs.shape
    for s in range(ns):
        acc = 0.0
        for j in range(width):
            acc += coefs[s, j] * u[dofs[s, j]]
        out[s] = acc


def stress_history(recovery: StressRecovery, u_hist: np.ndarray) -> np.ndarray:
    """Rail-bottom stress (nt, ns) in Pa for a displacement history ``u_hist`` (nt, ndof)."""
    u_hist = np.asarray(u_hist, dtype=float)
    if u_hist.ndim != 2 or (recovery.dofs.size and u_hist.shape[1] <= int(recovery.dofs.max())):
        raise ParameterError(f"stress_history: expected u_hist of shape (nt, ndof), got {u_hist.shape}")
    nt = u_hist.shape[0]
    out = np.empty((nt, recovery.n_sections))
    chunk = max(1, 2_000_000 // max(1, recovery.dofs.size))  # bound the gathered temporary
    for t0 in range(0, nt, chunk):
        out[t0 : t0 + chunk] = np.einsum("tsj,sj->ts", u_hist[t0 : t0 + chunk][:, recovery.dofs], recovery.coefs)
    return out
