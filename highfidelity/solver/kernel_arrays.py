"""The track matrices as the time loop reads them (:class:`.track_kernels.TrackArrays`): the
kernel's DOF numbering and the layouts of the stiffness, damping and IMEX operator.

Two numberings, one per loop:

* Zhai's loop (the reference, solver 0.3.0): :func:`block_permutation` — every rail
  node's (w, θ) and (v, ψ) pairs at even positions, K block-sparse (2×2), C in
  coordinate form; the arrays and their order are solver 0.3.0's, so the reference stays
  bit-identical.
* The IMEX loop (the fast default, issue 21): :func:`rail_permutation` — each rail's
  w, θ, v and ψ as four contiguous runs in node order, each run between two inert ghost
  DOFs.  A rail's beam stiffness then is a three-point stencil along the run
  (:func:`stencil_layout`: per node, the entries coupling its w, θ (v, ψ) rows to the
  w, θ (v, ψ) of the node and its two neighbours, as 16 contiguous coefficient rows —
  the 24 entries less the eight the symmetry of K repeats), which the kernel streams
  without index arrays; everything else (the springs to
  baseplates and between rails, the baseplates' own rows) is a short list of rows.

May import: numpy, scipy, :mod:`highfidelity.track.model`, :mod:`.track_kernels`.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..track.model import TrackModel
from .track_kernels import G_LANES, G_SMALL, TrackArrays

__all__ = ["block_permutation", "rail_permutation", "kernel_track_arrays", "stencil_layout"]


def block_permutation(track: TrackModel) -> np.ndarray:
    """Kernel DOF order: new index → old DOF (−1 for padding), with every rail node's
    (w, θ) and (v, ψ) pairs at even positions so that K is 2×2-block sparse.

    Remaining DOFs (baseplates) are paired in their original order; an odd one out is
    padded with an inert DOF (no stiffness, zero inverse mass).
    """
    partner = -np.ones(track.ndof, dtype=np.int64)
    for r in track.rails:
        for a, b in ((r.dof_w, r.dof_theta), (r.dof_v, r.dof_psi)):
            partner[a] = b
            partner[b] = -2  # second of a pair
    order: list[int] = []
    single: list[int] = []
    for d in range(track.ndof):
        if partner[d] >= 0:
            order += [d, int(partner[d])]
        elif partner[d] == -1:
            single.append(d)
            if len(single) == 2:
                order += single
                single = []
    if single:
        order += [single[0], -1]
    return np.array(order, dtype=np.int64)


def rail_permutation(track: TrackModel) -> np.ndarray:
    """The IMEX loop's DOF order: new index → old DOF (−1 for a ghost): per rail, its w,
    θ, v and ψ runs (node order), each between two ghosts, then the other DOFs (the
    baseplates') in their original order."""
    order: list[np.ndarray] = []
    rail = np.zeros(track.ndof, dtype=bool)
    ghost = np.array([-1], dtype=np.int64)
    for r in track.rails:
        for dofs in (r.dof_w, r.dof_theta, r.dof_v, r.dof_psi):
            order += [ghost, np.asarray(dofs, dtype=np.int64), ghost]
            rail[dofs] = True
    order.append(np.flatnonzero(~rail).astype(np.int64))
    return np.concatenate(order)


def stencil_layout(track: TrackModel, perm: np.ndarray, Kp: sp.csr_matrix) -> tuple:
    """The stiffness ``Kp`` (CSR, in the numbering ``perm`` of :func:`rail_permutation`)
    as rail stencils plus the rest.

    Returns ``(seg, coef, rest)``: ``seg`` (n_rails, 6) int64 — each rail's first
    coefficient column, node count, and the first kernel DOF of its w, θ, v and ψ runs;
    ``coef`` (16, n_nodes + n_rails) — per rail m + 1 columns, per pair of rows (a, b) =
    (w, θ), then (v, ψ), eight coefficient rows: the node's own block D_aa, D_ab, D_ba,
    D_bb (D_xy[i] = K[x_i, y_i]; the column m is 0), then the couplings of neighbouring
    nodes F_aa, F_ab, F_ba, F_bb with F_xy[i] = K[x_{i−1}, y_i] for i = 0 … m (0 at both
    ends, where a ghost is the neighbour); ``rest`` the remaining entries (CSR, same
    shape as ``Kp``).

    The couplings of neighbouring nodes are symmetric — K[x_i, y_{i+1}] = K[y_{i+1},
    x_i], to the bit: they come from the beam elements alone, whose matrices are
    mirrored from one triangle (:func:`highfidelity.track.beam.stiffness_matrix`), and
    both entries' duplicates are summed in the same order — so a node's row reads the
    coupling to its left neighbour in the neighbour's column of the same array: 16
    coefficient rows where the full stencil has 24, the same numbers (checked here: an
    asymmetric coupling raises).  The node's own block keeps both D_ab and D_ba: the
    condensed end stiffness (:func:`highfidelity.track.assembly._end_stiffness`) is
    symmetric only to rounding (the elastic-baseplate study's ends differ in the last
    bit).
    """
    n = perm.size
    inv = np.full(track.ndof, -1, dtype=np.int64)
    inv[perm[perm >= 0]] = np.flatnonzero(perm >= 0)
    seg = []
    coef_cols = []
    sr, sc = [], []  # the stencil's entries, removed from K below
    start = 0
    for r in track.rails:
        m = r.n_nodes
        runs = [int(inv[d[0]]) for d in (r.dof_w, r.dof_theta, r.dof_v, r.dof_psi)]
        seg.append([start, m, *runs])
        full = np.zeros((24, m))  # the 24 entries per node: w row to w_{i−1 … i+1}, θ_…
        i = np.arange(m)
        for pair, (ra, rb) in enumerate(((runs[0], runs[1]), (runs[2], runs[3]))):
            for row_k, row_run in enumerate((ra, rb)):
                for col_k, col_run in enumerate((ra, rb)):
                    for shift in (-1, 0, 1):
                        slot = 12 * pair + 6 * row_k + 3 * col_k + (shift + 1)
                        ok = (i + shift >= 0) & (i + shift < m)
                        a, b = row_run + i[ok], col_run + i[ok] + shift
                        full[slot, ok] = np.asarray(Kp[a, b]).ravel()
                        sr.append(a)
                        sc.append(b)
        c = np.zeros((16, m + 1))
        for pair in range(2):
            f, o = 12 * pair, 8 * pair
            c[o, :m], c[o + 1, :m] = full[f + 1], full[f + 4]  # D_aa, D_ab
            c[o + 2, :m], c[o + 3, :m] = full[f + 7], full[f + 10]  # D_ba, D_bb
            c[o + 4, 1:], c[o + 5, 1:] = full[f + 2], full[f + 5]  # a_i to a_{i+1}, b_{i+1}
            c[o + 6, 1:], c[o + 7, 1:] = full[f + 8], full[f + 11]  # b_i to a_{i+1}, b_{i+1}
            mirrors = ((f + 0, c[o + 4, :m]), (f + 3, c[o + 6, :m]), (f + 6, c[o + 5, :m]),
                       (f + 9, c[o + 7, :m]))
            for slot, same in mirrors:
                if not np.array_equal(full[slot], same):
                    raise AssertionError(f"rail {r.name!r}: the stiffness stencil is not "
                                         f"symmetric (entry {slot} of the 24)")
        coef_cols.append(c)
        start += m + 1
    sr, sc = np.concatenate(sr), np.concatenate(sc)
    S = sp.csr_matrix((np.asarray(Kp[sr, sc]).ravel(), (sr, sc)), shape=Kp.shape)
    rest = Kp - S
    assert rest.shape == (n, n)
    return (np.array(seg, dtype=np.int64), np.ascontiguousarray(np.concatenate(coef_cols, axis=1)),
            sp.csr_matrix(rest))


def _row_list(A: sp.csr_matrix, order_by_count: bool = False) -> tuple:
    """The rows of A that have entries: (rows, CSR pointers, columns, values)."""
    A = sp.csr_matrix(A)
    A.eliminate_zeros()
    A.sort_indices()
    count = np.diff(A.indptr)
    rows = np.flatnonzero(count > 0)
    if order_by_count:  # equal trip counts together
        rows = rows[np.argsort(count[rows], kind="stable")]
    ptr = np.concatenate([[0], np.cumsum(count[rows])])
    take = np.concatenate([np.arange(A.indptr[r], A.indptr[r + 1]) for r in rows]
                          + [np.zeros(0, dtype=np.int64)])
    return (rows.astype(np.int64), ptr.astype(np.int64), A.indices[take].astype(np.int64),
            A.data[take].astype(float))


def _paired_row_list(A: sp.csr_matrix, B: sp.csr_matrix) -> tuple:
    """The rows where A or B has entries as one list (:class:`.track_kernels.TrackArrays`'
    ``xr_*``): (rows, pointers, columns, values (n, 2)) — per row the union of A's and B's
    columns, ascending, with A's value and B's (0 where one has no entry) — the rows
    ordered by their number of columns (stable: equal trip counts together)."""
    A, B = sp.csr_matrix(A), sp.csr_matrix(B)
    for M in (A, B):
        M.eliminate_zeros()
        M.sort_indices()
    U = sp.csr_matrix(abs(A) + abs(B))  # the union's pattern (no value cancels)
    U.sort_indices()
    count = np.diff(U.indptr)
    rows = np.flatnonzero(count > 0)
    rows = rows[np.argsort(count[rows], kind="stable")]
    ptr = np.concatenate([[0], np.cumsum(count[rows])]).astype(np.int64)
    cols = np.concatenate([U.indices[U.indptr[r]:U.indptr[r + 1]] for r in rows]
                          + [np.zeros(0, dtype=np.int64)]).astype(np.int64)
    which = np.repeat(rows, count[rows])
    vals = np.zeros((cols.size, 2))
    vals[:, 0] = np.asarray(A[which, cols]).ravel()
    vals[:, 1] = np.asarray(B[which, cols]).ravel()
    return rows.astype(np.int64), ptr, cols, vals


def kernel_track_arrays(track: TrackModel, perm: np.ndarray, mass: np.ndarray,
                        ties: list[np.ndarray], G=None) -> TrackArrays:
    """The track matrices in the kernel's numbering ``perm``, with the lumped ``mass``,
    the tie groups ``ties`` (kernel DOF indices; each member's inverse mass 1/Σm) and
    the IMEX operator ``G`` (original numbering; None for Zhai's loop).

    Zhai's loop (``G`` None, ``perm`` from :func:`block_permutation`): K block-sparse,
    C in coordinate form, the IMEX arrays empty.  The IMEX loop (``perm`` from
    :func:`rail_permutation`): K as rail stencils, the rest of K and C as one row list,
    G as its diagonal and the row list of its off-diagonal entries, the BSR arrays
    empty.
    """
    n = perm.size
    real = perm >= 0
    P = sp.csr_matrix((np.ones(int(real.sum())), (np.flatnonzero(real), perm[real])),
                      shape=(n, track.ndof))
    Kp = sp.csr_matrix(P @ sp.csr_matrix(track.K) @ P.T)
    Cp = sp.csr_matrix(P @ sp.csr_matrix(track.C) @ P.T)
    minv = np.zeros(n)
    m = np.asarray(mass, dtype=float)
    minv[real] = 1.0 / m[perm[real]]
    for g in ties:
        minv[g] = 1.0 / m[perm[g]].sum()
    tie_ptr = np.concatenate([[0], np.cumsum([g.size for g in ties])]).astype(np.int64)
    tie_dofs = (np.concatenate(ties) if ties else np.zeros(0)).astype(np.int64)
    i64, none = np.int64, np.zeros(0)
    empty_rows = (np.zeros(0, dtype=i64), np.zeros(1, dtype=i64), np.zeros(0, dtype=i64), none)
    if G is None:
        K = Kp.tobsr(blocksize=(2, 2))
        K.sort_indices()
        C = Cp.tocoo()
        bsr = (K.indptr.astype(i64), K.indices.astype(i64), np.ascontiguousarray(K.data, dtype=float))
        coo = (C.row.astype(i64), C.col.astype(i64), C.data.astype(float))
        stencil = (np.zeros((0, 6), dtype=i64), np.zeros((16, 0)), *empty_rows[:3],
                   np.zeros((0, 2)))
        g = (none, np.zeros(0, dtype=i64), empty_rows[0], none, *empty_rows[1:],
             np.zeros(1, dtype=i64), np.zeros(0, dtype=i64), np.zeros(0, dtype=i64), none,
             np.zeros((0, G_LANES, G_LANES)))
    else:
        bsr = (np.zeros(1, dtype=i64), np.zeros(0, dtype=i64), np.zeros((0, 2, 2)))
        coo = (np.zeros(0, dtype=i64), np.zeros(0, dtype=i64), none)
        seg, coef, rest = stencil_layout(track, perm, Kp)
        stencil = (seg, coef, *_paired_row_list(rest, Cp))
        Gk = sp.csr_matrix(P @ G @ P.T)
        diag = Gk.diagonal().astype(float)
        g = _imex_operator_layout(diag, sp.csr_matrix(Gk - sp.diags(diag)))
    return TrackArrays(*bsr, *stencil, *coo, minv, tie_ptr, tie_dofs, *g)


def _imex_operator_layout(diag: np.ndarray, off: sp.csr_matrix) -> tuple:
    """TrackArrays' g_* and gb_* fields from G's diagonal and off-diagonal part (kernel
    numbering): the predictor's factor (the diagonal at the DOFs ``off`` has no row
    for, 1 at the others), the coupled DOFs (every column of ``off``), the
    rows of the groups of at most G_SMALL (or more than G_LANES) coupled DOFs as a row
    list, the other groups as dense blocks (:func:`.track_kernels.imex_accelerations`)."""
    off = sp.csr_matrix(off)
    off.eliminate_zeros()
    off.sort_indices()
    i64 = np.int64
    dofs = np.unique(off.indices)  # the coupled DOFs, whose forces the kernel keeps first
    pattern = sp.csr_matrix((np.ones(off.nnz), off.indices, off.indptr), shape=off.shape)
    ncomp, label = connected_components(pattern + pattern.T, directed=False)
    size = np.bincount(label, minlength=ncomp)
    in_block = (size[label] > G_SMALL) & (size[label] <= G_LANES)
    small = off.copy()
    small.data[np.repeat(in_block, np.diff(off.indptr))] = 0.0
    rows, ptr, cols, vals = _row_list(small, order_by_count=True)
    groups = [np.flatnonzero(label == c) for c in np.unique(label[in_block])]
    gb_ptr = np.concatenate([[0], np.cumsum([d.size for d in groups])]).astype(i64)
    gb_dofs = (np.concatenate(groups) if groups else np.zeros(0)).astype(i64)
    if not np.isin(gb_dofs, dofs).all():
        raise AssertionError("G: a block's DOF is no column of the off-diagonal part")
    gb_vals = np.zeros((len(groups), G_LANES, G_LANES))
    for b, d in enumerate(groups):
        gb_vals[b, :d.size, :d.size] = off[d][:, d].toarray()  # zero diagonal
    post = np.ascontiguousarray(diag).copy()  # imex_predict's factor (TrackArrays.g_post)
    post[rows] = 1.0
    post[gb_dofs] = 1.0
    if not np.array_equal(np.union1d(rows, gb_dofs), np.unique(off.nonzero()[0])):
        raise AssertionError("G: a row of the off-diagonal part is in neither list")
    return (post, dofs.astype(i64), rows, diag[rows].copy(), ptr,
            np.searchsorted(dofs, cols).astype(i64), vals,
            gb_ptr, gb_dofs, np.searchsorted(dofs, gb_dofs).astype(i64), diag[gb_dofs].copy(),
            gb_vals)
