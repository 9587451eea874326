"""The track's kernels of the time loop: the arrays it reads (:class:`TrackArrays`), the
stiffness and damping products in both layouts (:func:`track_forces`), the IMEX step's
accelerations (:func:`imex_accelerations`) and the rigid ties (:func:`apply_ties`).

Moved from :mod:`.integrator` (the file had passed 500 lines); the operations and their
order are unchanged (tools/passage_regression.py: every array of the five regression
passages bit-identical).  Numba kernels and the NamedTuple only; the arrays are built by
:mod:`.kernel_arrays`.  May import: numpy, numba.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from ..kernel_cache import guard

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = ["TrackArrays", "track_forces", "imex_accelerations", "apply_ties", "G_LANES",
           "G_SMALL"]


class TrackArrays(NamedTuple):
    """Track matrices in the kernel's DOF numbering (even-aligned 2×2 node blocks)."""
    k_indptr: np.ndarray  # BSR stiffness, 2×2 blocks
    k_indices: np.ndarray
    k_data: np.ndarray  # (nblocks, 2, 2)
    # the IMEX loop's stiffness: each rail as a three-point stencil along its w, θ, v, ψ
    # runs (seg: per rail its first coefficient column, node count and the runs' first
    # DOFs; coef: 16 coefficient rows, see .kernel_arrays.stencil_layout); the other
    # stiffness entries and the damping as one row list: the rows (xr_rows), per row r
    # the union of its stiffness and damping columns, ascending, at xr_ptr[r] …
    # xr_ptr[r + 1] − 1 (xr_cols) with both values (xr_vals[:, 0] stiffness, [:, 1]
    # damping; 0 where one of them has no entry).  Empty for Zhai's loop, which keeps
    # solver 0.3.0's BSR and COO arrays.
    st_seg: np.ndarray  # (n_rails, 6)
    st_coef: np.ndarray  # (16, n_nodes + n_rails)
    xr_rows: np.ndarray  # (n_rows,)
    xr_ptr: np.ndarray  # (n_rows + 1,)
    xr_cols: np.ndarray
    xr_vals: np.ndarray  # (n_entries, 2)
    c_rows: np.ndarray  # COO damping (few entries: the discrete dampers)
    c_cols: np.ndarray
    c_vals: np.ndarray
    minv: np.ndarray  # inverse lumped mass (ndof,); 0 for padding DOFs; 1/Σm for a tie
    tie_ptr: np.ndarray  # (ngroups + 1,) rigid ties: DOF groups moving as one (may be empty)
    tie_dofs: np.ndarray  # the groups' DOFs, group g at tie_dofs[tie_ptr[g]:tie_ptr[g + 1]]
    # TRACK_IMEX: G = T (Tᵀ(M + Δt/2 C)T)⁻¹ Tᵀ as the factor imex_predict applies to
    # imex_accelerations' result (g_post: G's diagonal at the DOFs G does not couple, 1
    # at those it does, whose acceleration is complete) and, for the few rows the damping
    # or the ties couple, its diagonal there and its off-diagonal entries: the coupled
    # DOFs (g_dofs), the rows (g_rows), their diagonal (g_rdiag), CSR pointers, columns
    # as positions in g_dofs, values; empty for Zhai's method
    g_post: np.ndarray
    g_dofs: np.ndarray
    g_rows: np.ndarray
    g_rdiag: np.ndarray
    g_ptr: np.ndarray
    g_cols: np.ndarray
    g_vals: np.ndarray
    # ... and of the groups of more than G_SMALL coupled DOFs (a baseplate with the rail
    # nodes its pads damp) as dense blocks: group b's DOFs ascending at
    # gb_dofs[gb_ptr[b]:gb_ptr[b + 1]], their positions in g_dofs (gb_fs), and
    # gb_vals[b, l, j] = G[dof l, dof j] for l ≠ j (0 on the diagonal and the padding)
    gb_ptr: np.ndarray
    gb_dofs: np.ndarray
    gb_fs: np.ndarray
    gb_diag: np.ndarray  # G's diagonal at gb_dofs
    gb_vals: np.ndarray  # (n_blocks, G_LANES, G_LANES)


#: G's coupled groups of at most this many DOFs stay in its row list (a rail node and
#: the baseplate its pad damps: one entry per row)
G_SMALL = 3

#: the largest coupled group G holds as a dense block (the default turnout's largest:
#: 13 DOFs); larger ones stay in the row list
G_LANES = 16


@njit(cache=True)
def imex_accelerations(track, a, fs):
    """The IMEX step's accelerations from the force residual in ``a``, in place, less
    the diagonal factor of the uncoupled DOFs: ``a ← G a`` at the DOFs G couples (the
    rows of its off-diagonal part), the force left as it is at the others, whose
    acceleration is ``g_post · a`` (``g_post`` = G's diagonal there, 1 at the coupled
    DOFs): :func:`.integrator.imex_predict` takes that factor in its pass over every DOF,
    which saves a pass over the ≈ 4,300 DOFs here (solver 0.5.0 scaled every DOF here).
    The forces of the coupled DOFs are kept in ``fs`` first (``fs``: scratch of
    ``g_dofs.size + G_LANES``); then the off-diagonal entries: the small groups' rows as
    a row list, each larger group as a dense block (its forces gathered into the tail of
    ``fs``, each row a sum over contiguous values, no column index to load), each row's
    sum starting from its diagonal term.

    Per row the same terms in the same order as one sum over its entries in column
    order (a block's DOFs ascending), so the same numbers: a block's diagonal term
    0·f = ±0 changes no value (at most an exact zero's sign); an uncoupled DOF's
    ``(g · f)`` is formed in the predictor as here before, and a coupled one's ``s · 1``
    is ``s``."""
    ng = track.g_dofs.size
    for k in range(ng):  # unsigned indices: no negative-index checks
        fs[k] = a[np.uint64(track.g_dofs[k])]
    for r in range(track.g_rows.size):
        i = np.uint64(track.g_rows[r])
        s = a[i] * track.g_rdiag[r]
        for k in range(track.g_ptr[r], track.g_ptr[r + 1]):
            s += track.g_vals[k] * fs[np.uint64(track.g_cols[k])]
        a[i] = s
    fb = fs[ng:ng + G_LANES]
    for b in range(track.gb_ptr.size - 1):
        o = track.gb_ptr[b]
        m = track.gb_ptr[b + 1] - o
        for j in range(m):
            fb[j] = fs[np.uint64(track.gb_fs[o + j])]
        for row in range(m):
            i = np.uint64(track.gb_dofs[o + row])
            s = a[i] * track.gb_diag[o + row]
            vals = track.gb_vals[b, row]
            for j in range(m):
                s += vals[j] * fb[j]
            a[i] = s


@njit(cache=True)
def _bsr_sub_matvec(indptr, indices, data, x, out):
    """out −= A·x for A in block-sparse-row form with 2×2 blocks.

    The track's DOFs are numbered so that each node's (w, θ) and (v, ψ) pairs form a
    block; one index load then serves four multiply–adds (≈2× a scalar CSR loop).
    """
    for bi in range(indptr.size - 1):
        s0 = 0.0
        s1 = 0.0
        for k in range(indptr[bi], indptr[bi + 1]):
            j = 2 * indices[k]
            x0 = x[j]
            x1 = x[j + 1]
            s0 += data[k, 0, 0] * x0 + data[k, 0, 1] * x1
            s1 += data[k, 1, 0] * x0 + data[k, 1, 1] * x1
        out[2 * bi] -= s0
        out[2 * bi + 1] -= s1


@njit(cache=True)
def _stencil_matvec(seg, coef, x, out):
    """out ← 0 − S·x at the rails' rows, for the rails' three-point stencils of
    :class:`TrackArrays` (the IMEX loop's numbering: each rail's w, θ, v, ψ contiguous,
    between ghost DOFs); ``out`` is not read (the bits of ``out −= S·x`` on a zeroed
    ``out``, the caller zeroes the other rows).

    No index arrays and a fixed pattern per node: per rail and pair of rows ((w, θ),
    then (v, ψ)), one pass over the run that streams the pair's eight coefficient rows
    (:func:`.kernel_arrays.stencil_layout`: the node's block and the couplings to the
    left neighbour, whose right coupling is the next column of the same row, K being
    symmetric there) and, once for both rows, the two runs of x they couple (views: no index
    arithmetic, so no negative-index checks, and a loop the compiler vectorises).  Per
    element the same operations in the same order as solver 0.4.0's pass over the 24
    coefficient rows — the same coefficients, read from fewer bytes (2 / 3 of the
    stream) — and the same product as the rails' part of :func:`_bsr_sub_matvec`,
    summed in another order.  Both rows in one pass: 12–16 % less time than a pass per
    row (the x runs loaded once; docs/performance.md), the same bits."""
    for r in range(seg.shape[0]):
        c0 = seg[r, 0]
        m = seg[r, 1]
        for pair in range(2):  # (w, θ) rows, then (v, ψ)
            da = seg[r, 2 + 2 * pair]
            db = seg[r, 3 + 2 * pair]
            xa = x[da - 1:da + m + 1]  # the run with its two ghosts
            xb = x[db - 1:db + m + 1]
            oa = out[da:da + m]
            ob = out[db:db + m]
            b = 8 * pair
            daa = coef[b, c0:c0 + m]  # K[a_i, a_i]
            dab = coef[b + 1, c0:c0 + m]  # K[a_i, b_i]
            dba = coef[b + 2, c0:c0 + m]  # K[b_i, a_i]
            dbb = coef[b + 3, c0:c0 + m]
            faa = coef[b + 4, c0:c0 + m + 1]  # faa[i] = K[a_{i−1}, a_i] = K[a_i, a_{i−1}]
            fab = coef[b + 5, c0:c0 + m + 1]  # K[a_{i−1}, b_i]
            fba = coef[b + 6, c0:c0 + m + 1]  # K[b_{i−1}, a_i]
            fbb = coef[b + 7, c0:c0 + m + 1]
            for i in range(m):
                a0 = xa[i]
                a1 = xa[i + 1]
                a2 = xa[i + 2]
                b0 = xb[i]
                b1 = xb[i + 1]
                b2 = xb[i + 2]
                oa[i] = 0.0 - ((faa[i] * a0 + daa[i] * a1 + faa[i + 1] * a2)
                               + (fba[i] * b0 + dab[i] * b1 + fab[i + 1] * b2))
                ob[i] = 0.0 - ((fab[i] * a0 + dba[i] * a1 + fba[i + 1] * a2)
                               + (fbb[i] * b0 + dbb[i] * b1 + fbb[i + 1] * b2))


@njit(cache=True)
def _rows_sub_matvec2(rows, ptr, cols, vals, x, y, out):
    """out −= A·x + B·y for A and B as one list of their non-empty rows: row r's columns,
    the union of A's and B's, at ptr[r] … ptr[r + 1] − 1, with A's value in vals[:, 0]
    and B's in vals[:, 1] (0 where one has no entry; rows of equal length together keep
    the trip counts predictable).  Each row's two sums are subtracted in turn,
    ``out[i] = (out[i] − a) − b``: the bits of a pass over A's rows and then one over
    B's — a term 0·x = ±0 changes no sum (which starts at +0.0 and so never is −0.0),
    and a row without entries of A subtracts +0.0 — with one column index for both
    products, one load and store of ``out[i]`` and one loop.  The indices are taken as
    unsigned: they are never negative, and no negative-index check runs.

    Rows of one and two entries (the default turnout: 463 and 459 of 1,094 — a rail
    DOF's own damping, a rail DOF and its pad's baseplate) are written out, without the
    inner loop's overhead; their sums keep the loop's first ``0.0 +`` (it turns a −0.0
    product into +0.0, as the loop does), so every row gives the loop's bits."""
    for r in range(rows.size):
        k = ptr[r]
        n = ptr[r + 1] - k
        i = np.uint64(rows[r])
        if n == 1:
            c = np.uint64(cols[k])
            a = 0.0 + vals[k, 0] * x[c]
            b = 0.0 + vals[k, 1] * y[c]
        elif n == 2:
            c = np.uint64(cols[k])
            d = np.uint64(cols[k + 1])
            a = (0.0 + vals[k, 0] * x[c]) + vals[k + 1, 0] * x[d]
            b = (0.0 + vals[k, 1] * y[c]) + vals[k + 1, 1] * y[d]
        else:
            a = 0.0
            b = 0.0
            for kk in range(k, k + n):
                c = np.uint64(cols[kk])
                a += vals[kk, 0] * x[c]
                b += vals[kk, 1] * y[c]
        out[i] = (out[i] - a) - b


@njit(cache=True)
def _zero_outside_stencil(seg, out):
    """out ← 0 at the rows the stencil does not write: each run's two ghosts and every DOF
    after the rails' runs (the baseplates'; :func:`.kernel_arrays.rail_permutation`
    numbers them last)."""
    end = 0
    for r in range(seg.shape[0]):
        m = seg[r, 1]
        for k in range(2, 6):
            d = seg[r, k]
            out[d - 1] = 0.0
            out[d + m] = 0.0
            if d + m + 1 > end:
                end = d + m + 1
    out[end:] = 0.0


@njit(cache=True)
def _coo_sub_matvec(rows, cols, vals, x, out):
    """out −= A·x for A in coordinate form."""
    for k in range(rows.size):
        out[rows[k]] -= vals[k] * x[cols[k]]


@njit(cache=True)
def track_forces(track, u, vt, at):
    """at ← −K u − C v̇ of the track (the stiffness and damping products, in the IMEX
    loop's layout where the arrays hold it, else solver 0.3.0's block-sparse one)."""
    if track.st_seg.shape[0] > 0:  # the IMEX loop's layout
        _zero_outside_stencil(track.st_seg, at)  # the stencil writes the rest
        _stencil_matvec(track.st_seg, track.st_coef, u, at)
        _rows_sub_matvec2(track.xr_rows, track.xr_ptr, track.xr_cols, track.xr_vals, u, vt,
                          at)
    else:
        at[:] = 0.0
        _bsr_sub_matvec(track.k_indptr, track.k_indices, track.k_data, u, at)
        _coo_sub_matvec(track.c_rows, track.c_cols, track.c_vals, vt, at)


@njit(cache=True)
def apply_ties(track, at):
    """Rigidly tied DOF groups share one acceleration: each member takes the group's total
    force (its inverse mass is 1/Σm), so the group moves as one rigid connection."""
    for g in range(track.tie_ptr.size - 1):
        total = 0.0
        for k in range(track.tie_ptr[g], track.tie_ptr[g + 1]):
            total += at[track.tie_dofs[k]]
        for k in range(track.tie_ptr[g], track.tie_ptr[g + 1]):
            at[track.tie_dofs[k]] = total
