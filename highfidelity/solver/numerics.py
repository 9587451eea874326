"""The numerical track model the time loop integrates (issue 21): the stability limit,
the implicit–explicit step's operator, the rotary inertia scaling and the heel bolts as
rigid ties.

What limits the step.  Zhai's explicit method (and the central differences of the IMEX
step) are stable for Δt·ω_max < 2.  On the default turnout ω_max is the shear–rotation
mode of single 0.15 m Timoshenko elements (the rails' θ and ψ, highest at the model's
ends where the semi-infinite end stiffness acts on half a node's inertia: 10.6 kHz,
limit 2.99e-5 s), then the heel bolts (10 MN/mm between point and wing rails: 9.7 kHz,
3.29e-5 s) and the multi-rail baseplates' roll.  With the damping explicit (Zhai's
method) a lower limit comes first: a dashpot c on a mass m needs c Δt/m < 1, and the rail
pad's 75 kN·s/m on the point rail's 2.5 kg tip node (and its baseplate) makes that
≈ 2e-5 s — why the reference keeps Δt = 1e-5 s, a third of the undamped limit.  The fast
configuration removes the three in turn:

* the **IMEX step** (:func:`implicit_damping_operator`,
  :func:`highfidelity.solver.integrator.imex_predict`) takes the damping implicitly, so
  no dashpot limits it (alone, on the unchanged model: limit 2.99e-5 s, Δt = 2.5e-5 s;
  its passages agree with the reference to 0.05 % of the peak);
* **rotary inertia scaling** (``rotary_inertia_scale``; the selective mass scaling
  explicit codes apply to beams, e.g. LS-DYNA's rotational inertia scaling): the lumped
  rotary inertia of every rotational DOF (rails' θ, ψ; baseplates' roll φ) times the
  scale, translational masses and the statics exact.  The flexural waves the contact
  excites (below ≈ 2 kHz) feel rotary inertia only through the Rayleigh term
  (k r)² ≈ 0.08 at 1 kHz for CHN60 (r = √(I/A) = 64 mm), next to the shear term
  E/(κG)·(k r)² that is 6.5× larger and unchanged; the second (shear) spectrum's
  cut-off moves from ≈ 5 kHz to 5 kHz/√scale.  Scale 2 (fast): the rotations' modes at
  7.5 kHz; scale 4 would allow 5.2e-5 s but moves the passenger's impact after its wheel
  flight by −1.35 % (against −0.15 % at scale 2; docs/notes.md Issue 21);
* the **heel bolts as rigid ties** (``tie_heel_bolts``): the spacer-block bolts (DESIGN
  Table 1: 10 MN/mm, vertical and lateral) are 6× stiffer than a 0.15 m rail element in
  shear (≈ 1.6 MN/mm), their own compliance (µm under the forces they carry, against the
  rails' ≈ 1 mm deflection) below what the outputs resolve; tied, the point rail's and
  the wing rails' w (and v) at a bolt station move as one (masses summed), which removes
  the bolt mode.  The bolt springs stay in K and carry no force while tied.  Alone it
  moves one section's peak by 0.36 % of the passage's highest and nothing else measured.

Solver 0.4.0's fast configuration used all three: limit 4.04e-5 s (the rails' end
rotations), Δt = 1e-4/3 s.  Solver 0.5.0's uses the IMEX step alone (Δt = 2.5e-5 s, 0.84
of the unchanged model's 2.99e-5 s): the rotary inertia × 2 moved the point-rail tip's
small peaks after a wheel flight by up to 1.08 % of the passage's highest on the support
of issue 24 (the accuracy goal: 1 %), and the ties buy no step without it (the bolt mode's
3.29e-5 s lies above the ends' 2.99e-5 s).  Both levers stay selectable.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["rotational_dofs", "kernel_mass", "heel_tie_groups", "tie_matrix",
           "stability_limit_s"]


def rotational_dofs(track) -> np.ndarray:
    """Boolean mask (ndof,) of the rotational DOFs: every rail node's θ and ψ and every
    multi-rail baseplate node's roll φ (the DOFs that are neither a rail's w or v nor in
    ``track.vertical_dofs``)."""
    rot = np.ones(track.ndof, dtype=bool)
    rot[track.vertical_dofs] = False
    for r in track.rails:
        rot[r.dof_v] = False
        rot[r.dof_theta] = True
        rot[r.dof_psi] = True
    return rot


def kernel_mass(track, rotary_inertia_scale: float) -> np.ndarray:
    """The lumped masses the explicit loop uses: ``track.mass_lumped`` with the rotational
    DOFs' inertia multiplied by ``rotary_inertia_scale`` (1: unchanged, the same array)."""
    if rotary_inertia_scale == 1.0:
        return track.mass_lumped
    m = np.array(track.mass_lumped, dtype=float)
    m[rotational_dofs(track)] *= rotary_inertia_scale
    return m


def heel_tie_groups(track) -> list[np.ndarray]:
    """The DOF groups the heel bolts join: at every ``heel_block_x_m`` station the point
    rail's w with the w of each wing rail present there, and likewise v.

    The stations and the rails are those of the bolts in
    :func:`highfidelity.track.assembly._add_frog_connections` (the mesh node nearest the
    nominal x, a bolt to every wing rail that has a node there)."""
    point = track.rail("point")
    others = [track.rail(n) for n in ("wing", "wing_far") if n in track.rail_names]
    groups = []
    for x in track.turnout.heel_block_x_m:
        k = int(np.argmin(np.abs(point.node_x_m - x)))
        xk = point.node_x_m[k]
        for attr in ("dof_w", "dof_v"):
            group = [int(getattr(point, attr)[k])]
            for o in others:
                j = np.flatnonzero(np.isclose(o.node_x_m, xk, atol=1e-9))
                if j.size:
                    group.append(int(getattr(o, attr)[j[0]]))
            if len(group) > 1:
                groups.append(np.array(group, dtype=np.int64))
    return groups


def tie_matrix(ndof: int, groups: list[np.ndarray]) -> sp.csr_matrix:
    """T (ndof × n_reduced): u = T ũ, every tie group sharing one reduced coordinate."""
    col = np.arange(ndof)
    for g in groups:
        col[g] = g[0]
    _, red = np.unique(col, return_inverse=True)
    return sp.csr_matrix((np.ones(ndof), (np.arange(ndof), red)), shape=(ndof, int(red.max()) + 1))


def stability_limit_s(K, mass: np.ndarray, T: sp.csr_matrix | None = None) -> float:
    """Explicit stability limit 2/ω_max of the undamped track (ω_max by Lanczos on
    M⁻¹K, on the tied coordinates where ``T`` is given): Zhai's method with
    ψ = φ = 1/2 is stable for Δt·ω_max < 2 (its amplification matrix;
    tests/highfidelity/test_integrator.py)."""
    K = sp.csr_matrix(K)
    if T is not None:
        K = sp.csr_matrix(T.T @ K @ T)
        mass = T.T @ mass
    minv_sqrt = sp.diags(1.0 / np.sqrt(mass))
    A = minv_sqrt @ K @ minv_sqrt
    lam = spla.eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-3)[0]
    return 2.0 / math.sqrt(lam)


def implicit_damping_operator(mass: np.ndarray, C, dt_s: float,
                              T: sp.csr_matrix | None = None) -> sp.csr_matrix:
    """G = T (Tᵀ (M + Δt/2·C) T)⁻¹ Tᵀ (ndof × ndof, CSR): the track's accelerations of the
    IMEX step from its force residual, a = G (f − K u − C v_½).

    The damping matrix couples only DOFs at one station (pads, plate pads, fasteners,
    rail-head contacts, bolts; the end layers are diagonal) and the ties join DOFs of
    one station, so M + Δt/2·C is block-diagonal in small blocks: each connected block is
    inverted exactly (dense), the rest is 1/m.  ``T``: the tie matrix
    (:func:`tie_matrix`), or None.
    """
    from scipy.sparse.csgraph import connected_components

    n = mass.size
    A = sp.diags(np.asarray(mass, dtype=float)) + 0.5 * dt_s * sp.csr_matrix(C)
    if T is not None:
        A = sp.csr_matrix(T.T @ A @ T)
    A = sp.csr_matrix(A)
    A.sum_duplicates()
    ncomp, label = connected_components(A, directed=False)
    order = np.argsort(label, kind="stable")
    bounds = np.flatnonzero(np.diff(label[order])) + 1
    blocks = np.split(order, bounds)
    # each block's dense matrix from A's entries (an entry joins two DOFs of one block):
    # local index of every DOF within its block, then the blocks of one size as one stack
    # (np.linalg.inv inverts a stack matrix by matrix: the same LAPACK call per block)
    local = np.empty(A.shape[0], dtype=np.int64)
    for block in blocks:
        local[block] = np.arange(block.size)
    coo = A.tocoo()
    sizes = np.array([b.size for b in blocks])
    rows, cols, vals = [], [], []
    for size in np.unique(sizes):
        group = [blocks[k] for k in np.flatnonzero(sizes == size)]
        slot = np.full(A.shape[0], -1, dtype=np.int64)
        for g, block in enumerate(group):
            slot[block] = g
        dense = np.zeros((len(group), size, size))
        mine = slot[coo.row] >= 0
        dense[slot[coo.row[mine]], local[coo.row[mine]], local[coo.col[mine]]] = coo.data[mine]
        inv = 1.0 / dense[:, 0, 0] if size == 1 else np.linalg.inv(dense)
        for g, block in enumerate(group):
            rows.append(np.repeat(block, size))
            cols.append(np.tile(block, size))
            vals.append(np.array([inv[g]]) if size == 1 else inv[g].ravel())
    Ginv = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=A.shape)
    if T is not None:
        Ginv = sp.csr_matrix(T @ Ginv @ T.T)
    Ginv.sort_indices()
    assert Ginv.shape == (n, n)
    return Ginv
