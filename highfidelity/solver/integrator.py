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
all input.  The track's own kernels (its arrays, the stiffness and damping products, the
IMEX step's accelerations, the rigid ties) live in :mod:`.track_kernels`, the contact
forces in :mod:`.contact_kernel`.

References
----------
Zhai W. (1996) Two simple fast integration methods for large-scale dynamic problems in
engineering. Int. J. Numer. Meth. Engng 39, 4199–4214.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..kernel_cache import guard
from ..track.stress import fixed_end_moment_kernel
from .contact_kernel import contact_forces
from .track_kernels import (
    G_LANES, TrackArrays, apply_ties, imex_accelerations, track_forces,
)

guard(__file__)  # numba's cache current for every kernel this file calls

__all__ = [
    "ZHAI_PSI", "ZHAI_PHI", "TRACK_ZHAI", "TRACK_IMEX", "imex_predict", "imex_accelerations",
    "TrackArrays", "VehicleArrays", "StressArrays",
    "SimSettings", "Outputs", "zhai_predict", "integrate_linear", "run_coupled", "track_forces",
    "vehicle_forces", "loaded_candidates", "section_peaks", "rail_section_map", "wheel_positions",
    "wheels_off",
    "record_step",
    "STATUS_OK", "STATUS_NONFINITE", "STATUS_DIVERGED", "STATUS_CONTACT_LOST", "STATUS_TEXT",
]

ZHAI_PSI = 0.5
ZHAI_PHI = 0.5

#: Track integrators (SimSettings.track_scheme): Zhai's explicit two-step method for
#: everything (solver 0.3.0, the reference), or an implicit–explicit step (issue 21):
#: explicit central differences for the stiffness and the contact forces, the track's
#: linear damping implicit (trapezoidal), see :func:`imex_predict`.
TRACK_ZHAI = 0
TRACK_IMEX = 1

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


class VehicleArrays(NamedTuple):
    K: np.ndarray  # (42, 42)
    C: np.ndarray
    kc_indptr: np.ndarray  # (43,) per row, the columns where K or C is non-zero ...
    kc_indices: np.ndarray  # ... in ascending order (CSR pattern of |K| + |C|)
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
    coefs: np.ndarray  # (ns, nd) σ = Σ coef·u[dof], over the first nterms[s] terms
    nterms: np.ndarray  # (ns,) the non-zero terms, first in each row (in their order)
    load_rail: int  # contact-rail index whose wheel loads enter the sections' elements
    elem_x0: np.ndarray  # (ns,) element start x; elem_len 0 = no load term
    elem_len: np.ndarray
    local_x: np.ndarray  # (ns,) section's distance from the element start
    z_over_i: np.ndarray  # (ns,) z/I at the section, 1/m³
    # the sections with a load term (elem_len > 0) in ascending elem_x0 (stable), their
    # elem_x0 so ordered, and the longest such element: where to look for the sections
    # whose element a wheel stands on (:func:`section_peaks`)
    load_order: np.ndarray
    load_x0: np.ndarray
    load_len_max: float
    # the IMEX loop's sections at consecutive nodes of a rail (every node of the rails
    # other than the point rail, the point rail's nodes after its fine sections) as
    # streams along the rail's w and θ runs (:func:`rail_section_map`): per stream its
    # first section, section count, the w and θ of its first node (kernel DOFs) and its
    # first column in rs_coef, ascending; rs_coef (6, n) the sections' coefficients in
    # slot order (w, θ of nodes j − 1, j, j + 1; 0 where a term is zero).  Empty for
    # Zhai's loop.
    rs_seg: np.ndarray  # (n_streams, 5)
    rs_coef: np.ndarray  # (6, n)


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
    n_every_step: int  # the first n_every_step sections' peaks over every step, the
    # others' over the recorded steps
    track_scheme: int  # TRACK_ZHAI or TRACK_IMEX


class Outputs(NamedTuple):
    time: np.ndarray  # (nrec,)
    stress: np.ndarray  # (nrec, n_hist)
    peak_max: np.ndarray  # (ns,) over every step (the first n_every_step sections)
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
def imex_predict(x, v, a, scale, dt, first):
    """The implicit–explicit track step's explicit part, in place (leapfrog form):
    v_½ ← v_½ + a_n Δt (the first step: v_½ = v_0 + a_0 Δt/2), x_{n+1} = x_n + v_½ Δt,
    with ``a_n = scale · a`` per DOF (:func:`imex_accelerations` leaves G's diagonal
    factor of the DOFs G does not couple to this pass, ``scale = track.g_post``; ones
    for a complete ``a``).

    The step (explicit Newmark, β = 0, γ = 1/2, with the damping in the effective mass):
    ``x_{n+1} = x_n + v_n Δt + a_n Δt²/2``, ``v_½ = v_n + a_n Δt/2``,
    ``(M + Δt/2 C) a_{n+1} = f(x_{n+1}) − K x_{n+1} − C v_½`` (:func:`imex_accelerations`),
    ``v_{n+1} = v_½ + a_{n+1} Δt/2``; the two velocity half-steps of consecutive steps
    are merged, so ``v`` holds v_½ (only the damping reads the track's velocity).
    Central differences for the stiffness and the contact forces, so the step is stable
    for Δt·ω_max < 2 as Zhai's method is; the trapezoidal rule for the linear damping, so
    no dashpot limits it (Zhai's explicit damping needs c Δt/m < 1: the rail pad's
    75 kN·s/m on the point rail's 2.5 kg tip node and its baseplate limit it to
    ≈ 2e-5 s).  Second order, as Zhai's method.  References: Hughes, *The Finite Element
    Method* (1987), §9.1.3; Belytschko, Liu & Moran, *Nonlinear Finite Elements for
    Continua and Structures* (2000), §6.2.
    """
    h = 0.5 * dt if first else dt
    for i in range(x.size):
        v[i] += h * (a[i] * scale[i])
        x[i] += dt * v[i]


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
def vehicle_forces(veh, q, qd, av):
    """av ← g − K q − C q̇ of the vehicle, over the non-zero columns of K and C only (the
    skipped terms are exact zeros: the same sum as the dense product)."""
    for i in range(av.size):
        acc = veh.gravity[i]
        for k in range(veh.kc_indptr[i], veh.kc_indptr[i + 1]):
            j = veh.kc_indices[k]
            acc -= veh.K[i, j] * q[j] + veh.C[i, j] * qd[j]
        av[i] = acc


@njit(cache=True)
def _accelerations(u, vt, q, qd, t, track, veh, cont, sim, at, fs, av, normal, lateral,
                   tang, update_tangential):
    """Track and vehicle accelerations at time t (Zhai: from v; IMEX: vt holds v_½ and
    the track's forces go through G, ``fs`` its scratch of the coupled DOFs' forces)."""
    track_forces(track, u, vt, at)
    vehicle_forces(veh, q, qd, av)
    contact_forces(u, q, qd, t, veh, cont, sim, at, av, normal, lateral, tang,
                   update_tangential)
    if sim.track_scheme == TRACK_IMEX:
        imex_accelerations(track, at, fs)
    else:
        apply_ties(track, at)
        for i in range(at.size):
            at[i] *= track.minv[i]
    for i in range(av.size):
        av[i] *= veh.minv[i]


@njit(cache=True)
def wheel_positions(q, t, veh, cont, sim, wx):
    """wx ← the x of every candidate's wheel at time t."""
    for c in range(cont.cand_ws.size):
        wx[c] = sim.x_ref0 + veh.speed * t + veh.axle_x[cont.cand_ws[c]] + q[6 * (3 + cont.cand_ws[c])]


@njit(cache=True)
def loaded_candidates(stress, cont, normal, active):
    """The candidates on the sections' load rail that carry a wheel now, in ascending
    order, into ``active``; returns how many."""
    na = 0
    for c in range(cont.cand_ws.size):
        if cont.cand_rail[c] == stress.load_rail and normal[c] > 0.0:
            active[na] = c
            na += 1
    return na


@njit(cache=True)
def rail_section_map(stress, u, sig, s0, s1):
    """sig ← the nodal map of the streamed sections in [s0, s1) (:class:`StressArrays`'
    ``rs_*``: sections at consecutive nodes of a rail); returns the first section from
    which on every section of [first, s1) is mapped (s1: none).  Per stream one pass
    along the rail's w and θ runs, six contiguous coefficient rows, no index array (the
    loop the compiler vectorises; the kernel's numbering puts each rail's w and θ in
    runs between ghosts, :func:`.kernel_arrays.rail_permutation`).  The streams taken are
    the last ones of [s0, s1), back to the first gap, so that [first, s1) is whole.

    Per section the terms of :func:`section_peaks`' map in its order, the zero ones
    included: a term 0·u = ±0 added to a sum that started at +0.0 changes no bit (the
    map skips them), so the same numbers."""
    seg = stress.rs_seg
    first = s1
    for q in range(seg.shape[0] - 1, -1, -1):
        b = seg[q, 0]
        m = seg[q, 1]
        if b >= s1:
            continue
        if b + m != first or b < s0:
            break
        first = b
        da = seg[q, 2]
        db = seg[q, 3]
        k = seg[q, 4]
        xa = u[da - 1:da + m + 1]  # w_{j−1}, w_j, w_{j+1} at xa[j], xa[j + 1], xa[j + 2]
        xb = u[db - 1:db + m + 1]
        c0 = stress.rs_coef[0, k:k + m]
        c1 = stress.rs_coef[1, k:k + m]
        c2 = stress.rs_coef[2, k:k + m]
        c3 = stress.rs_coef[3, k:k + m]
        c4 = stress.rs_coef[4, k:k + m]
        c5 = stress.rs_coef[5, k:k + m]
        o = sig[b:b + m]
        for j in range(m):
            o[j] = (((((0.0 + c0[j] * xa[j]) + c1[j] * xb[j]) + c2[j] * xa[j + 1])
                     + c3[j] * xb[j + 1]) + c4[j] * xa[j + 2]) + c5[j] * xb[j + 2]
    return first


@njit(cache=True)
def section_peaks(stress, s0, s1, u, normal, wx, active, na, out, rec, recording, n_hist,
                  sig, mapped_from=-1):
    """Rail-bottom stress of sections s0 … s1 − 1 at this step — the nodal map plus the
    moment of the wheels standing on the section's element (statics of the loaded
    element; ``active[:na]`` the loaded candidates on the load rail,
    :func:`loaded_candidates`) — into their peaks and, when recording, the history
    (``sig``: scratch, one per section).

    The map first, for every section; then, per loaded wheel, the moment at the sections
    whose element holds it — found in ``stress.load_order`` by the element starts (a
    superset: those that start at most ``load_len_max`` + 1 mm before the wheel and not
    after it), each kept by the element's own test ``0 ≤ x − x0 < L`` — so that a
    section's terms are added in the order of the wheels, as in one loop over the
    sections and the wheels (the same bits), without testing every section against
    every wheel.  No call per section: a numba call per section passes the tuples'
    arrays as arguments and cost 20× the arithmetic (measured).  ``mapped_from`` (≥ 0):
    ``sig[mapped_from:s1]`` holds the nodal map already (:func:`rail_section_map`'s
    return), the map runs over [s0, mapped_from) only."""
    for s in range(s0, s1 if mapped_from < 0 else mapped_from):
        acc = 0.0
        for j in range(stress.nterms[s]):  # the zero terms, skipped, add ±0: no bit
            acc += stress.coefs[s, j] * u[stress.dofs[s, j]]
        sig[s] = acc
    for i in range(na):
        c = active[i]
        x = wx[c]
        lo = np.searchsorted(stress.load_x0, x - stress.load_len_max - 1e-3)
        hi = np.searchsorted(stress.load_x0, x, side="right")
        for k in range(lo, hi):
            s = stress.load_order[k]
            if s < s0 or s >= s1:
                continue
            le = stress.elem_len[s]
            a = x - stress.elem_x0[s]
            if a >= 0.0 and a < le:
                sig[s] += (stress.z_over_i[s] * normal[c]
                           * fixed_end_moment_kernel(stress.local_x[s], a, le))
    for s in range(s0, s1):
        v = sig[s]
        if v > out.peak_max[s]:
            out.peak_max[s] = v
        if v < out.peak_min[s]:
            out.peak_min[s] = v
        if recording and s < n_hist:
            out.stress[rec, s] = v


@njit(cache=True)
def wheels_off(cont, normal, wheel_n, lost):
    """Count the steps each wheel has been off every rail; returns the longest count."""
    for k in range(8):
        wheel_n[k] = 0.0
    for c in range(cont.cand_ws.size):
        wheel_n[2 * cont.cand_ws[c] + (1 if cont.cand_side[c] > 0 else 0)] += normal[c]
    longest = 0
    for k in range(8):
        if wheel_n[k] <= 0.0:
            lost[k] += 1
            if lost[k] > longest:
                longest = lost[k]
        else:
            lost[k] = 0
    return longest


@njit(cache=True)
def record_step(out, rec, t, q, normal, lateral, veh, sim):
    out.time[rec] = t
    for c in range(normal.size):
        out.normal[rec, c] = normal[c]
        out.lateral[rec, c] = lateral[c]
    for w in range(4):
        out.contact_x[rec, w] = sim.x_ref0 + veh.speed * t + veh.axle_x[w] + q[6 * (3 + w)]
    for i in range(q.size):
        out.vehicle_q[rec, i] = q[i]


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
    the first ``sim.n_every_step`` output sections (the point rail's) is evaluated every
    step for the peaks, at the others every recorded step; the history is recorded every
    ``record_every`` steps.
    """
    ns = stress.dofs.shape[0]
    nc = cont.cand_ws.size
    at = np.zeros(u.size)
    av = np.zeros(q.size)
    at_prev = np.zeros(u.size)
    fs = np.zeros(track.g_dofs.size + G_LANES)  # imex_accelerations' scratch
    av_prev = np.zeros(q.size)
    normal = np.zeros(nc)
    lateral = np.zeros(nc)
    tang = np.zeros((nc, 3))
    lost = np.zeros(8, dtype=np.int64)
    wheel_n = np.zeros(8)
    wx = np.zeros(nc)
    active = np.zeros(nc, dtype=np.int64)
    sig = np.zeros(ns)
    for s in range(ns):
        out.peak_max[s] = -np.inf
        out.peak_min[s] = np.inf
    _accelerations(u, vt, q, qd, 0.0, track, veh, cont, sim, at, fs, av, normal, lateral,
                   tang, True)
    rec = 0
    for step in range(sim.nsteps + 1):
        t = step * sim.dt
        if step > 0:
            psi = ZHAI_PSI if step > 1 else 0.0
            phi = ZHAI_PHI if step > 1 else 0.0
            if sim.track_scheme == TRACK_IMEX:
                imex_predict(u, vt, at, track.g_post, sim.dt, step == 1)
            else:
                zhai_predict(u, vt, at, at_prev, sim.dt, psi, phi)
            zhai_predict(q, qd, av, av_prev, sim.dt, psi, phi)
            _accelerations(u, vt, q, qd, t, track, veh, cont, sim, at, fs, av, normal,
                           lateral, tang, step % sim.tangential_every == 0)
        # stresses: peaks every step (the first n_every_step sections) or at the
        # recorded steps (the rest)
        recording = step % sim.record_every == 0 and rec < out.time.size
        wheel_positions(q, t, veh, cont, sim, wx)
        na = loaded_candidates(stress, cont, normal, active)
        # (the sections at consecutive nodes of a rail as streams along its runs first)
        mapped = rail_section_map(stress, u, sig, 0, sim.n_every_step)
        section_peaks(stress, 0, sim.n_every_step, u, normal, wx, active, na, out, rec,
                      recording, sim.n_hist, sig, mapped)
        if recording:
            mapped = rail_section_map(stress, u, sig, sim.n_every_step, ns)
            section_peaks(stress, sim.n_every_step, ns, u, normal, wx, active, na, out, rec,
                          recording, sim.n_hist, sig, mapped)
        # loss of contact per wheel (wheel 2·ws + 1 is the right one)
        if wheels_off(cont, normal, wheel_n, lost) > sim.max_lost_steps:
            # an unstable run also throws wheels off: report the cause
            status = _state_status(u, q, veh.q_static, sim)
            if status == STATUS_OK:
                status = STATUS_CONTACT_LOST
            return status, step
        if recording:
            record_step(out, rec, t, q, normal, lateral, veh, sim)
            rec += 1
        # every 50 steps, and at the last one: an instability growing after the last
        # periodic check must not end as status OK with a diverged state
        if step % 50 == 0 or step == sim.nsteps:
            status = _state_status(u, q, veh.q_static, sim)
            if status != STATUS_OK:
                return status, step
    return STATUS_OK, sim.nsteps
