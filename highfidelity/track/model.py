"""The assembled track model — its rails' meshes (:class:`RailMesh`) and the matrices
(:class:`TrackModel`) that :func:`highfidelity.track.assembly.build_track` builds — and the
static solve on it (:func:`static_solve`, :func:`load_vector`, :func:`gravity_force`).

May import: the core, :mod:`highfidelity.geometry.turnout`, :mod:`.beam`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..geometry.turnout import Turnout
from ..params import ParameterError, check_number, did_you_mean
from .beam import hermite_shape

__all__ = ["RailMesh", "TrackModel", "static_solve", "load_vector", "gravity_force",
           "GRAVITY_M_PER_S2"]

GRAVITY_M_PER_S2 = 9.81


@dataclass(frozen=True, eq=False)
class RailMesh:
    """One rail's mesh: nodes, global DOF indices and per-element section properties.

    Node arrays have length n, element arrays n − 1 (element e joins nodes e and e + 1).
    Element properties are the section at the element mid-point (constant per element).
    """

    name: str
    y_m: float  # lateral position of the rail centre (+y right)
    node_x_m: np.ndarray
    dof_w: np.ndarray
    dof_theta: np.ndarray
    dof_v: np.ndarray
    dof_psi: np.ndarray
    elem_length_m: np.ndarray
    elem_area_m2: np.ndarray
    elem_i_vertical_m4: np.ndarray
    elem_i_lateral_m4: np.ndarray
    elem_shear_area_vertical_m2: np.ndarray
    elem_shear_area_lateral_m2: np.ndarray
    elem_centroid_height_m: np.ndarray
    elem_phi_vertical: np.ndarray  # Przemieniecki shear parameter, vertical bending
    elem_phi_lateral: np.ndarray
    node_i_vertical_m4: np.ndarray  # section at each node (for stress recovery)
    node_centroid_height_m: np.ndarray

    def __repr__(self) -> str:
        return f"RailMesh({self.name!r}, x {self.node_x_m[0]:g}..{self.node_x_m[-1]:g} m, {self.n_elements} elements)"

    @property
    def n_nodes(self) -> int:
        return int(self.node_x_m.size)

    @property
    def n_elements(self) -> int:
        return int(self.node_x_m.size - 1)

    def element_vertical_dofs(self) -> np.ndarray:
        """(ne, 4) global DOFs ``[w_e, θ_e, w_e+1, θ_e+1]`` of each element."""
        return np.stack([self.dof_w[:-1], self.dof_theta[:-1], self.dof_w[1:], self.dof_theta[1:]], axis=1)

    def element_lateral_dofs(self) -> np.ndarray:
        """(ne, 4) global DOFs ``[v_e, ψ_e, v_e+1, ψ_e+1]`` of each element."""
        return np.stack([self.dof_v[:-1], self.dof_psi[:-1], self.dof_v[1:], self.dof_psi[1:]], axis=1)


@dataclass(frozen=True, eq=False)
class TrackModel:
    """The assembled track: matrices (CSR, SI units) and the rails' meshes.

    ``mass_lumped`` is the diagonal mass for explicit integration; ``M`` the consistent
    mass; ``K`` stiffness; ``C`` damping (dampers of the springs plus the end absorbing
    layers).  ``vertical_dofs`` lists every vertical-translation DOF (rails' w and
    baseplates' w), used for gravity.
    """

    turnout: Turnout
    rails: tuple[RailMesh, ...]
    ndof: int
    mass_lumped: np.ndarray
    M: sp.csr_matrix
    K: sp.csr_matrix
    C: sp.csr_matrix
    vertical_dofs: np.ndarray
    sleeper_x_m: np.ndarray
    n_baseplate_dofs: int
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __repr__(self) -> str:
        return (f"TrackModel(ndof={self.ndof}, rails={self.rail_names}, nnz(K)={self.K.nnz}, "
                f"sleepers={self.sleeper_x_m.size})")

    @property
    def rail_names(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.rails)

    def rail(self, name: str) -> RailMesh:
        """The mesh of rail ``name`` (ParameterError naming the choices if unknown)."""
        for r in self.rails:
            if r.name == name:
                return r
        raise ParameterError(
            f"rail: unknown rail {name!r}{did_you_mean(name, self.rail_names)}; "
            f"choose one of {', '.join(self.rail_names)}"
        )

    def locate(self, rail_name: str, x_m: float) -> tuple[int, float]:
        """Element index (within the rail) and local coordinate ξ ∈ [0, 1] of position x."""
        r = self.rail(rail_name)
        x0, x1 = float(r.node_x_m[0]), float(r.node_x_m[-1])
        x = check_number(f"position on rail {rail_name!r} (m)", x_m, x0, x1)
        e = int(np.searchsorted(r.node_x_m, x, side="right") - 1)
        e = min(max(e, 0), r.n_elements - 1)
        xi = (x - r.node_x_m[e]) / r.elem_length_m[e]
        return e, float(min(max(xi, 0.0), 1.0))

    def bandwidth(self) -> int:
        """Half-bandwidth of K: max |i − j| over its non-zeros."""
        coo = self.K.tocoo()
        return int(np.max(np.abs(coo.row - coo.col))) if coo.nnz else 0


# ------------------------------------------------------------------------------ helpers --


def load_vector(track: TrackModel, loads: Sequence[tuple[str, float, float]]) -> np.ndarray:
    """Nodal load vector (ndof,) of vertical point loads ``(rail, x_m, force_n)`` (down +).

    A load inside an element is distributed with the element's interdependent
    (Timoshenko) shape functions, the work-equivalent nodal load.
    """
    f = np.zeros(track.ndof)
    for i, item in enumerate(loads):
        try:
            rail, x, force = item
        except (TypeError, ValueError):
            raise ParameterError(f"load {i}: expected (rail, x_m, force_n), got {item!r}") from None
        force = check_number(f"load {i} force (N)", force)
        e, xi = track.locate(rail, x)
        r = track.rail(rail)
        n = hermite_shape(xi, float(r.elem_length_m[e]), float(r.elem_phi_vertical[e]))
        dofs = r.element_vertical_dofs()[e]
        np.add.at(f, dofs, force * n)
    return f


def _factor(track: TrackModel):
    lu = track._cache.get("K_lu")
    if lu is None:
        lu = spla.splu(track.K.tocsc())
        track._cache["K_lu"] = lu
    return lu


def static_solve(track: TrackModel, loads: Sequence[tuple[str, float, float]]) -> np.ndarray:
    """Static displacements u (ndof,) under vertical point loads (sparse direct solve).

    Parameters
    ----------
    track : TrackModel
    loads : sequence of (rail name, x_m, force_n)
        Vertical forces, positive **down**, at any x on the named rail.
    """
    return _factor(track).solve(load_vector(track, loads))


def gravity_force(track: TrackModel, g_m_per_s2: float = GRAVITY_M_PER_S2, *, consistent: bool = True) -> np.ndarray:
    """Self-weight load vector (ndof,) of rails and baseplates (down +).

    ``consistent=True`` uses ``M @ e_z g`` (work-equivalent, for the static equilibrium
    the dynamics starts from); ``False`` the lumped masses.  The two give the same total.
    """
    ez = np.zeros(track.ndof)
    ez[track.vertical_dofs] = 1.0
    if consistent:
        return track.M @ ez * g_m_per_s2
    return track.mass_lumped * ez * g_m_per_s2
