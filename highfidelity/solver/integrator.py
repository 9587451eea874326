"""Explicit time integration of the coupled vehicle–track system (Zhai's two-step method).

Zhai's "new fast explicit two-step method" (Zhai 1996):

    X_{n+1} = X_n + V_n Δt + (1/2 + ψ) A_n Δt² − ψ A_{n−1} Δt²
    V_{n+1} = V_n + (1 + φ) A_n Δt − φ A_{n−1} Δt
    A_{n+1} = M⁻¹ (F_{n+1} − K X_{n+1} − C V_{n+1})

with ψ = φ = 1/2 (the field's standard) and ψ = φ = 0 at the first step, when A_{n−1}
is not known.  The mass matrix must be diagonal (lumped track masses, principal-axis
rigid bodies), so a step costs two sparse mat-vecs and the contact forces.

This module holds only numba kernels and the NamedTuples of arrays they take; the
runner :mod:`highfidelity.solver.runner` builds those once per turnout/vehicle and validates
all input.

References
----------
Zhai W. (1996) Two simple fast integration methods for large-scale dynamic problems in
engineering. Int. J. Numer. Meth. Engng 39, 4199–4214.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..contact.arrays import CONTACT_CONE
from ..contact.fastsim import fastsim
from ..contact.hertz import hertz_force
from ..track.beam import hermite_shape
from ..track.stress import fixed_end_moment_kernel

__all__ = [
    "ZHAI_PSI", "ZHAI_PHI", "TrackArrays", "VehicleArrays", "StressArrays",
    "SimSettings", "Outputs", "zhai_predict", "integrate_linear", "run_coupled",
    "STATUS_OK", "STATUS_NONFINITE", "STATUS_DIVERGED", "STATUS_CONTACT_LOST", "STATUS_TEXT",
]

ZHAI_PSI = 0.5
ZHAI_PHI = 0.5

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_DIVERGED = 2
STATUS_CONTACT_LOST = 3
STATUS_TEXT = {
    STATUS_OK: "ok",
    STATUS_NONFINITE: "numerically unstable: non-finite state",
    STATUS_DIVERGED: "numerically unstable: displacements grew beyond physical bounds",
    STATUS_CONTACT_LOST: "a wheel lost contact with every rail for longer than allowed",
}


class TrackArrays(NamedTuple):
    """Track matrices in the kernel's DOF numbering (even-aligned 2×2 node blocks)."""
    k_indptr: np.ndarray  # BSR stiffness, 2×2 blocks
    k_indices: np.ndarray
    k_data: np.ndarray  # (nblocks, 2, 2)
    c_rows: np.ndarray  # COO damping (few entries: the discrete dampers)
    c_cols: np.ndarray
    c_vals: np.ndarray
    minv: np.ndarray  # inverse lumped mass (ndof,); 0 for padding DOFs


class VehicleArrays(NamedTuple):
    K: np.ndarray  # (42, 42)
    C: np.ndarray
    minv: np.ndarray  # (42,)
    gravity: np.ndarray  # (42,)
    q_static: np.ndarray  # (42,) static equilibrium (divergence is measured from it)
    axle_x: np.ndarray  # (4,) axle offsets from the car body centre, m
    wheel_radius: float
    conicity: float  # the conical-tread contact model only
    tape_half: float
    speed: float  # m/s
    mu: float
    shear_modulus: float  # combined wheel/rail G for FASTSIM, Pa


class StressArrays(NamedTuple):
    dofs: np.ndarray  # (ns, nd)
    coefs: np.ndarray  # (ns, nd) σ = Σ coef·u[dof]
    load_rail: int  # contact-rail index whose wheel loads enter the sections' elements
    elem_x0: np.ndarray  # (ns,) element start x; elem_len 0 = no load term
    elem_len: np.ndarray
    local_x: np.ndarray  # (ns,) section's distance from the element start
    z_over_i: np.ndarray  # (ns,) z/I at the section, 1/m³


class SimSettings(NamedTuple):
    dt: float
    nsteps: int
    x_ref0: float  # car body centre position at t = 0, m
    record_every: int
    tangential_every: int
    fastsim_nx: int
    fastsim_ny: int
    max_track_disp: float  # m; beyond → diverged
    max_vehicle_disp: float
    max_lost_steps: int  # consecutive steps a wheel may be off every rail
    n_hist: int  # the first n_hist sections have their history recorded


class Outputs(NamedTuple):
    time: np.ndarray  # (nrec,)
    stress: np.ndarray  # (nrec, n_hist)
    peak_max: np.ndarray  # (ns,) over every step
    peak_min: np.ndarray  # (ns,)
    normal: np.ndarray  # (nrec, nc) normal force per candidate, N
    lateral: np.ndarray  # (nrec, nc) lateral force on the wheel, N
    contact_x: np.ndarray  # (nrec, 4) axle positions, m
    vehicle_q: np.ndarray  # (nrec, 42)


@njit(cache=True)
def zhai_predict(x, v, a, a_prev, dt, psi, phi):
    """Zhai's displacement/velocity update in place; a_prev ← a."""
    dt2 = dt * dt
    for i in range(x.size):
        x[i] += v[i] * dt + (0.5 + psi) * a[i] * dt2 - psi * a_prev[i] * dt2
        v[i] += (1.0 + phi) * a[i] * dt - phi * a_prev[i] * dt
        a_prev[i] = a[i]


@njit(cache=True)
def integrate_linear(minv, K, C, f, x0, v0, dt, nsteps, psi, phi):
    """Integrate M ẍ + C ẋ + K x = f (dense, diagonal M) with Zhai's method.

    Returns the displacement history (nsteps + 1, n).  Used to test the method's
    stability limit and order of accuracy on oscillators with known solutions.
    """
    n = x0.size
    x = x0.copy()
    v = v0.copy()
    a = minv * (f - K @ x - C @ v)
    a_prev = a.copy()
    hist = np.empty((nsteps + 1, n))
    hist[0] = x
    for step in range(nsteps):
        if step == 0:
            zhai_predict(x, v, a, a_prev, dt, 0.0, 0.0)
        else:
            zhai_predict(x, v, a, a_prev, dt, psi, phi)
        a[:] = minv * (f - K @ x - C @ v)
        hist[step + 1] = x
    return hist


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
def _coo_sub_matvec(rows, cols, vals, x, out):
    """out −= A·x for A in coordinate form."""
    for k in range(rows.size):
        out[rows[k]] -= vals[k] * x[cols[k]]


@njit(cache=True)
def _locate(node_x, off, n, x):
    """Element index (local to the rail) and its length for position x."""
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if node_x[off + mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo, node_x[off + lo + 1] - node_x[off + lo]


@njit(cache=True)
def _interp(table, off, n, x0, dx, x):
    s = (x - x0) / dx
    i = int(np.floor(s))
    if i < 0:
        return table[off]
    if i >= n - 1:
        return table[off + n - 1]
    t = s - i
    return (1.0 - t) * table[off + i] + t * table[off + i + 1]


@njit(cache=True)
def _table_weights(cont, r, x, y):
    """Offset of the lower-left grid node and bilinear weights for rail r at (x, y)."""
    nx = cont.g_nx[r]
    ny = cont.g_ny
    sx = (x - cont.g_x0[r]) / cont.g_dx
    if sx < 0.0:
        sx = 0.0
    if sx > nx - 1.0:
        sx = nx - 1.0
    i = int(sx)
    if i > nx - 2:
        i = nx - 2
    tx = sx - i
    sy = (y - cont.g_y0) / cont.g_dy
    if sy < 0.0:
        sy = 0.0
    if sy > ny - 1.0:
        sy = ny - 1.0
    j = int(sy)
    if j > ny - 2:
        j = ny - 2
    ty = sy - j
    return cont.g_off[r] + i * ny + j, tx, ty


@njit(cache=True)
def _lookup(table, k, ny, tx, ty):
    return ((1.0 - tx) * ((1.0 - ty) * table[k] + ty * table[k + 1])
            + tx * ((1.0 - ty) * table[k + ny] + ty * table[k + ny + 1]))


@njit(cache=True)
def contact_forces(u, q, qd, t, veh, cont, sim, ft, fv, normal_out, lateral_out,
                   tang, update_tangential):
    # Long: a numba kernel, one loop over the contacts: split, it would add calls in the hot path.
    """Wheel–rail contact forces of every candidate, added to ft (track) and fv (vehicle).

    Profile model: geometry from the tables of :mod:`highfidelity.contact.tables`,
    looked up at the wheel's x and the wheelset's lateral displacement relative to the
    rail, y_rel = y_ws − v_rail: the unloaded gap g, the contact's lateral offset y_c, the
    rail-surface slope tan γ and the rolling radius r.
    Cone model (:mod:`highfidelity.contact.cone`): g = λ s + lowering with s the contact
    line's outward distance from the tape circle, γ small (N vertical, λN lateral).
    Normal: vertical penetration δ_z = z_ws + φ_ws·y_c − w_rail − g (z down), normal
    approach δ_z cos γ, Hertz N = c_H (δ_z cos γ)^1.5 along the surface normal: on the
    wheel (−N sin γ) laterally and N cos γ upward.
    Tangential: FASTSIM in the contact plane with creepages from the wheelset motion
    (rail velocities neglected), spin ψ̇/V·cos γ − sin γ / r, refreshed every
    ``tangential_every`` steps (kept in ``tang``: Fx, Fy, Mz per candidate) — creep-force
    time constants are milliseconds.
    """
    V = veh.speed
    r0 = veh.wheel_radius
    nc = cont.cand_ws.size
    for c in range(nc):
        w = cont.cand_ws[c]
        r = cont.cand_rail[c]
        side = cont.cand_side[c]
        ny = cont.g_ny
        b = 6 * (3 + w)
        xc = sim.x_ref0 + V * t + veh.axle_x[w] + q[b]
        normal_out[c] = 0.0
        lateral_out[c] = 0.0
        if xc < cont.x_min[r] or xc > cont.x_max[r]:
            tang[c, 0] = 0.0
            tang[c, 1] = 0.0
            tang[c, 2] = 0.0
            continue
        off = cont.node_off[r]
        e, le = _locate(cont.node_x, off, cont.node_n[r], xc)
        xi = (xc - cont.node_x[off + e]) / le
        # cubic Hermite interpolation of the rail under the wheel (the Timoshenko
        # interdependent shape differs by O(Φ) ≈ 1e-2 at 0.15 m elements)
        hsh = hermite_shape(xi, le, 0.0)
        i0 = off + e
        w_r = (hsh[0] * u[cont.vdofs[i0, 0]] + hsh[1] * u[cont.vdofs[i0, 1]]
               + hsh[2] * u[cont.vdofs[i0 + 1, 0]] + hsh[3] * u[cont.vdofs[i0 + 1, 1]])
        v_r = (hsh[0] * u[cont.ldofs[i0, 0]] + hsh[1] * u[cont.ldofs[i0, 1]]
               + hsh[2] * u[cont.ldofs[i0 + 1, 0]] + hsh[3] * u[cont.ldofs[i0 + 1, 1]])
        y_ws = q[b + 1]
        z_ws = q[b + 2]
        roll = q[b + 3]
        yaw = q[b + 5]
        go = cont.g_off[r]
        gn = cont.g_nx[r]
        gx0 = cont.g_x0[r]
        if cont.model == CONTACT_CONE:
            y_c = _interp(cont.g_yline, go, gn, gx0, cont.g_dx, xc) + v_r - y_ws
            s_out = side * y_c - veh.tape_half
            r_j = r0 - veh.conicity * s_out
            delta = (z_ws + roll * y_c - veh.conicity * s_out - w_r
                     - _interp(cont.g_lower, go, gn, gx0, cont.g_dx, xc))
            cos_g = 1.0
            sin_g = side * veh.conicity  # the cone's normal pushes toward the track centre
            tilt = 0.0  # N vertical, its lateral component λN (small-angle cone)
            k = 0
            tx = 0.0
            ty = 0.0
            ny = 1
            dn = delta
        else:
            k, tx, ty = _table_weights(cont, r, xc, y_ws - v_r)
            y_c = _lookup(cont.g_yc, k, ny, tx, ty)
            delta = z_ws + roll * y_c - w_r - _lookup(cont.g_gap, k, ny, tx, ty)
            tg = _lookup(cont.g_tan, k, ny, tx, ty)
            cos_g = 1.0 / np.sqrt(1.0 + tg * tg)
            sin_g = tg * cos_g
            tilt = 1.0
            r_j = _lookup(cont.g_rad, k, ny, tx, ty)
            dn = delta * cos_g
        if delta <= 0.0:
            tang[c, 0] = 0.0
            tang[c, 1] = 0.0
            tang[c, 2] = 0.0
            continue
        if cont.model == CONTACT_CONE:
            ch = _interp(cont.g_ch, go, gn, gx0, cont.g_dx, xc)
        else:
            ch = _lookup(cont.g_ch, k, ny, tx, ty)
        n_force = hertz_force(dn, ch)
        if update_tangential:
            cube = n_force ** (1.0 / 3.0)
            if cont.model == CONTACT_CONE:
                a_ax = _interp(cont.g_a1, go, gn, gx0, cont.g_dx, xc) * cube
                b_ax = _interp(cont.g_b1, go, gn, gx0, cont.g_dx, xc) * cube
                c11 = _interp(cont.g_c11, go, gn, gx0, cont.g_dx, xc)
                c22 = _interp(cont.g_c22, go, gn, gx0, cont.g_dx, xc)
                c23 = _interp(cont.g_c23, go, gn, gx0, cont.g_dx, xc)
            else:
                a_ax = _lookup(cont.g_a1, k, ny, tx, ty) * cube
                b_ax = _lookup(cont.g_b1, k, ny, tx, ty) * cube
                c11 = _lookup(cont.g_c11, k, ny, tx, ty)
                c22 = _lookup(cont.g_c22, k, ny, tx, ty)
                c23 = _lookup(cont.g_c23, k, ny, tx, ty)
            xi_c = (V * (1.0 - r_j / r0) + qd[b] + qd[b + 4] * r_j - qd[b + 5] * y_c) / V
            eta_c = ((qd[b + 1] - r_j * qd[b + 3]) / V - yaw) * cos_g
            spin = qd[b + 5] / V * cos_g - sin_g / r_j
            fx, fy, mz = fastsim(a_ax, b_ax, xi_c, eta_c, spin, veh.mu * n_force,
                                 veh.shear_modulus, c11, c22, c23,
                                 sim.fastsim_nx, sim.fastsim_ny)
            tang[c, 0] = fx
            tang[c, 1] = fy
            tang[c, 2] = mz
        fx = tang[c, 0]
        # normal force along the surface normal, creep force in the tilted contact plane
        fy = tang[c, 1] * cos_g - n_force * sin_g
        fz = -(n_force * cos_g + tilt * tang[c, 1] * sin_g)  # on the wheel, z down
        # forces and moments on the wheelset about its centre; r = (0, y_c, r_j)
        fv[b] += fx
        fv[b + 1] += fy
        fv[b + 2] += fz
        fv[b + 3] += y_c * fz - r_j * fy
        fv[b + 4] += r_j * fx
        fv[b + 5] += -y_c * fx + tang[c, 2]
        # reactions on the rail: vertical −fz (down), lateral −fy
        for kk in range(2):
            ft[cont.vdofs[i0, kk]] -= fz * hsh[kk]
            ft[cont.vdofs[i0 + 1, kk]] -= fz * hsh[2 + kk]
            ft[cont.ldofs[i0, kk]] -= fy * hsh[kk]
            ft[cont.ldofs[i0 + 1, kk]] -= fy * hsh[2 + kk]
        normal_out[c] = -fz  # the vertical wheel load carried by this rail
        lateral_out[c] = fy


@njit(cache=True)
def _accelerations(u, vt, q, qd, t, track, veh, cont, sim, at, av, normal, lateral, tang,
                   update_tangential):
    at[:] = 0.0
    _bsr_sub_matvec(track.k_indptr, track.k_indices, track.k_data, u, at)
    _coo_sub_matvec(track.c_rows, track.c_cols, track.c_vals, vt, at)
    n = av.size
    for i in range(n):
        acc = veh.gravity[i]
        for j in range(n):
            acc -= veh.K[i, j] * q[j] + veh.C[i, j] * qd[j]
        av[i] = acc
    contact_forces(u, q, qd, t, veh, cont, sim, at, av, normal, lateral, tang,
                   update_tangential)
    for i in range(at.size):
        at[i] *= track.minv[i]
    for i in range(av.size):
        av[i] *= veh.minv[i]


@njit(cache=True)
def _state_status(u, q, q_static, sim):
    """STATUS_OK, or the kind of numerical failure the state shows.

    The vehicle bound applies to the motion about the static equilibrium: soft air
    springs deflect statically by decimetres in this linear model (real ones are
    height-levelled), which is not a sign of instability."""
    for i in range(u.size):
        a = abs(u[i])
        if not (a < np.inf):
            return STATUS_NONFINITE
        if a > sim.max_track_disp:
            return STATUS_DIVERGED
    for i in range(q.size):
        a = abs(q[i] - q_static[i])
        if not (a < np.inf):
            return STATUS_NONFINITE
        if a > sim.max_vehicle_disp:
            return STATUS_DIVERGED
    return STATUS_OK


@njit(cache=True)
def run_coupled(track, veh, cont, stress, sim, u, vt, q, qd, out):
    # Long: a numba kernel, the time loop: split, it would add calls in the hot path.
    """March the coupled system ``sim.nsteps`` steps from the given state (in place).

    Returns ``(status, steps_done)``; status is one of the ``STATUS_*`` codes.  Stress at
    every output section is evaluated every step for the peaks and recorded every
    ``record_every`` steps.
    """
    ns = stress.dofs.shape[0]
    nc = cont.cand_ws.size
    at = np.zeros(u.size)
    av = np.zeros(q.size)
    at_prev = np.zeros(u.size)
    av_prev = np.zeros(q.size)
    normal = np.zeros(nc)
    lateral = np.zeros(nc)
    tang = np.zeros((nc, 3))
    lost = np.zeros(8, dtype=np.int64)
    wheel_n = np.zeros(8)
    wx = np.zeros(nc)
    for s in range(ns):
        out.peak_max[s] = -np.inf
        out.peak_min[s] = np.inf
    _accelerations(u, vt, q, qd, 0.0, track, veh, cont, sim, at, av, normal, lateral, tang,
                   True)
    rec = 0
    for step in range(sim.nsteps + 1):
        t = step * sim.dt
        if step > 0:
            psi = ZHAI_PSI if step > 1 else 0.0
            phi = ZHAI_PHI if step > 1 else 0.0
            zhai_predict(u, vt, at, at_prev, sim.dt, psi, phi)
            zhai_predict(q, qd, av, av_prev, sim.dt, psi, phi)
            _accelerations(u, vt, q, qd, t, track, veh, cont, sim, at, av, normal, lateral,
                           tang, step % sim.tangential_every == 0)
        # stresses: peaks every step
        recording = step % sim.record_every == 0 and rec < out.time.size
        for c in range(nc):
            wx[c] = sim.x_ref0 + veh.speed * t + veh.axle_x[cont.cand_ws[c]] + q[6 * (3 + cont.cand_ws[c])]
        for s in range(ns):
            sig = 0.0
            for j in range(stress.dofs.shape[1]):
                sig += stress.coefs[s, j] * u[stress.dofs[s, j]]
            le = stress.elem_len[s]
            if le > 0.0:
                # wheels standing on this section's element: their moment (statics)
                for c in range(nc):
                    if cont.cand_rail[c] == stress.load_rail and normal[c] > 0.0:
                        a = wx[c] - stress.elem_x0[s]
                        if a >= 0.0 and a < le:
                            sig += (stress.z_over_i[s] * normal[c]
                                    * fixed_end_moment_kernel(stress.local_x[s], a, le))
            if sig > out.peak_max[s]:
                out.peak_max[s] = sig
            if sig < out.peak_min[s]:
                out.peak_min[s] = sig
            if recording and s < sim.n_hist:
                out.stress[rec, s] = sig
        # loss of contact per wheel (wheel 2·ws + 1 is the right one)
        for k in range(8):
            wheel_n[k] = 0.0
        for c in range(nc):
            wheel_n[2 * cont.cand_ws[c] + (1 if cont.cand_side[c] > 0 else 0)] += normal[c]
        for k in range(8):
            if wheel_n[k] <= 0.0:
                lost[k] += 1
                if lost[k] > sim.max_lost_steps:
                    # an unstable run also throws wheels off: report the cause
                    status = _state_status(u, q, veh.q_static, sim)
                    if status == STATUS_OK:
                        status = STATUS_CONTACT_LOST
                    return status, step
            else:
                lost[k] = 0
        if recording:
            out.time[rec] = t
            for c in range(nc):
                out.normal[rec, c] = normal[c]
                out.lateral[rec, c] = lateral[c]
            for w in range(4):
                out.contact_x[rec, w] = sim.x_ref0 + veh.speed * t + veh.axle_x[w] + q[6 * (3 + w)]
            for i in range(q.size):
                out.vehicle_q[rec, i] = q[i]
            rec += 1
        # every 50 steps, and at the last one: an instability growing after the last
        # periodic check must not end as status OK with a diverged state
        if step % 50 == 0 or step == sim.nsteps:
            status = _state_status(u, q, veh.q_static, sim)
            if status != STATUS_OK:
                return status, step
    return STATUS_OK, sim.nsteps
