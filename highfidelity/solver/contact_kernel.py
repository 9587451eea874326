"""The wheel–rail contact forces of the time loop (numba kernel :func:`contact_forces`):
for every candidate (a wheel on a rail it can touch) the contact geometry (the rail under
the wheel, the tables' gap, contact offset, slope, rolling radius), the Hertz normal
force, the FASTSIM creep forces and their distribution on the wheelset and the rail.

Moved from :mod:`highfidelity.solver.integrator` (issue 21), with a ``geometry_only``
switch so that the benchmark can time the geometry lookups apart from the forces; the
operations and their order are those of solver 0.3.0.  May import: :mod:`highfidelity.contact`, :mod:`highfidelity.track.beam`,
numpy, numba.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..kernel_cache import guard
from ..contact.arrays import CONTACT_CONE
from ..contact.fastsim import fastsim
from ..contact.hertz import hertz_force
from ..track.beam import hermite_shape_values

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = ["contact_forces"]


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
                   tang, update_tangential, geometry_only=False):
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
    ``geometry_only``: stop after the geometry of each candidate (its penetration into
    ``normal_out``, no force): ``benchmarks/solver_phases.py`` times the lookups so.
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
        # cubic Hermite interpolation of the rail under the wheel, and the same shape
        # distributes the wheel's force.  The elements' Φ is ≈ 14 at 0.15 m (shear
        # dominated), so the Timoshenko interdependent shape is a different one; but the
        # stress recovery adds the Euler–Bernoulli fixed-end moment of a load inside an
        # element, which is consistent with these Hermite nodal loads: the pair reads the
        # exact static stress within 0.07 % off-centre in an element, the interdependent
        # loads would be 1.2 % off (tests/highfidelity/test_stress.py)
        h0, h1, h2, h3 = hermite_shape_values(xi, le, 0.0)  # a tuple: nothing allocated
        i0 = off + e
        w_r = (h0 * u[cont.vdofs[i0, 0]] + h1 * u[cont.vdofs[i0, 1]]
               + h2 * u[cont.vdofs[i0 + 1, 0]] + h3 * u[cont.vdofs[i0 + 1, 1]])
        v_r = (h0 * u[cont.ldofs[i0, 0]] + h1 * u[cont.ldofs[i0, 1]]
               + h2 * u[cont.ldofs[i0 + 1, 0]] + h3 * u[cont.ldofs[i0 + 1, 1]])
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
        if geometry_only:  # the benchmark's timing of the lookups alone
            normal_out[c] = delta
            continue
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
        ft[cont.vdofs[i0, 0]] -= fz * h0  # the order of the old loop over the two DOFs
        ft[cont.vdofs[i0 + 1, 0]] -= fz * h2
        ft[cont.ldofs[i0, 0]] -= fy * h0
        ft[cont.ldofs[i0 + 1, 0]] -= fy * h2
        ft[cont.vdofs[i0, 1]] -= fz * h1
        ft[cont.vdofs[i0 + 1, 1]] -= fz * h3
        ft[cont.ldofs[i0, 1]] -= fy * h1
        ft[cont.ldofs[i0 + 1, 1]] -= fy * h3
        normal_out[c] = -fz  # the vertical wheel load carried by this rail
        lateral_out[c] = fy
