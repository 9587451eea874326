"""Where a passage's time loop spends its time: each phase of
:func:`highfidelity.solver.integrator.run_coupled` timed on its own, on the state of the
passage half way through (the leading wheels over the frog), and scaled to the number of
calls one passage makes.  Used by ``benchmarks/solver.py``.

Phases: the track's stiffness and damping products, the IMEX step's operator G (its
accelerations from the forces; none for Zhai's method), the vehicle's products, the
contact geometry
(rail under the wheel, table lookups), Hertz and the force distribution (the contact
kernel without FASTSIM, less its geometry), FASTSIM (the kernel with the creep forces,
less without, at the refresh interval), the stress recovery of the point rail's sections
and of the other rails' (every step or at the recorded steps, as configured), the state
update (Zhai's, or the IMEX step's two halves for the track), and the bookkeeping (wheel positions, loss of contact, recording, status
checks).  Their sum is compared with the measured loop: the difference is what the
isolated timings do not see (caches shared between phases, the call overhead).
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from highfidelity.kernel_cache import guard
from highfidelity.solver.contact_kernel import contact_forces
from highfidelity.solver.integrator import (
    TRACK_IMEX, imex_accelerations, imex_predict, loaded_candidates, rail_section_map,
    record_step, run_coupled, section_peaks, track_forces, vehicle_forces, wheel_positions,
    wheels_off, zhai_predict,
)

guard(__file__, depends_on=("highfidelity",))  # its cached kernels compile the solver's in

__all__ = ["phase_breakdown"]


@njit(cache=True)
def _rep_track(track, u, vt, at, n):
    for _ in range(n):
        track_forces(track, u, vt, at)


@njit(cache=True)
def _rep_vehicle(veh, q, qd, av, n):
    for _ in range(n):
        vehicle_forces(veh, q, qd, av)


@njit(cache=True)
def _rep_geometry(u, q, qd, t, veh, cont, sim, at, av, normal, lateral, tang, n):
    for _ in range(n):
        contact_forces(u, q, qd, t, veh, cont, sim, at, av, normal, lateral, tang, False, True)


@njit(cache=True)
def _rep_contact(u, q, qd, t, veh, cont, sim, at, av, normal, lateral, tang, update, n):
    for _ in range(n):
        contact_forces(u, q, qd, t, veh, cont, sim, at, av, normal, lateral, tang, update)


@njit(cache=True)
def _rep_stress(stress, s0, s1, u, normal, wx, cont, out, n):
    active = np.zeros(cont.cand_ws.size, dtype=np.int64)
    sig = np.zeros(stress.dofs.shape[0])
    for _ in range(n):
        na = loaded_candidates(stress, cont, normal, active)
        mapped = rail_section_map(stress, u, sig, s0, s1)  # as the loop does
        section_peaks(stress, s0, s1, u, normal, wx, active, na, out, 0, False, 0, sig, mapped)


@njit(cache=True)
def _rep_imex_operator(track, f, at, n):
    for _ in range(n):
        imex_accelerations(track, f, at)


@njit(cache=True)
def _rep_update(u, vt, at, at_prev, q, qd, av, av_prev, scale, dt, imex, n):
    for _ in range(n):
        if imex:
            imex_predict(u, vt, at, scale, dt, False)
        else:
            zhai_predict(u, vt, at, at_prev, dt, 0.0, 0.0)
        zhai_predict(q, qd, av, av_prev, dt, 0.0, 0.0)


@njit(cache=True)
def _rep_books(q, t, veh, cont, sim, wx, normal, lateral, wheel_n, lost, out, n, n_rec):
    for i in range(n):
        wheel_positions(q, t, veh, cont, sim, wx)
        wheels_off(cont, normal, wheel_n, lost)
        lost[:] = 0
        if i < n_rec:
            record_step(out, 0, t, q, normal, lateral, veh, sim)


def _cpu(fn, *args) -> float:
    t = time.thread_time()
    fn(*args)
    return time.thread_time() - t


def phase_breakdown(solver, case, reps: int = 2000) -> dict:
    """CPU seconds per passage of each phase (module docstring), from ``reps`` calls of
    each on the half-way state, and the measured loop of the same passage."""
    kc = solver.kernel_call(case)
    track, veh, cont, stress, sim, u, vt, q, qd, out, _ = kc
    nsteps = sim.nsteps
    half = sim._replace(nsteps=nsteps // 2)
    run_coupled(track, veh, cont, stress, half, u, vt, q, qd, out)  # to the half-way state
    t = half.nsteps * sim.dt
    nc = cont.cand_ws.size
    ns = stress.dofs.shape[0]
    at, av = np.zeros(u.size), np.zeros(q.size)
    normal, lateral, tang = np.zeros(nc), np.zeros(nc), np.zeros((nc, 3))
    wx, wheel_n, lost = np.zeros(nc), np.zeros(8), np.zeros(8, dtype=np.int64)
    contact_forces(u, q, qd, t, veh, cont, sim, at, av, normal, lateral, tang, True)
    wheel_positions(q, t, veh, cont, sim, wx)
    scratch = out._replace(peak_max=np.full(ns, -np.inf), peak_min=np.full(ns, np.inf))
    calls = nsteps + 1
    nrec = out.time.size
    other_calls = calls if sim.n_every_step >= ns else nrec
    n = int(reps)
    args = {
        "track": (_rep_track, track, u.copy(), vt.copy(), at, n),
        "vehicle": (_rep_vehicle, veh, q.copy(), qd.copy(), av, n),
        "geometry": (_rep_geometry, u, q, qd, t, veh, cont, sim, at, av, normal.copy(),
                     lateral.copy(), tang.copy(), n),
        "contact_no_fastsim": (_rep_contact, u, q, qd, t, veh, cont, sim, at, av, normal,
                               lateral, tang.copy(), False, n),
        "contact_fastsim": (_rep_contact, u, q, qd, t, veh, cont, sim, at, av, normal,
                            lateral, tang.copy(), True, n),
        "stress_point": (_rep_stress, stress, 0, solver.n_point, u, normal, wx, cont, scratch, n),
        "stress_other": (_rep_stress, stress, solver.n_point, ns, u, normal, wx, cont, scratch, n),
        "update": (_rep_update, u.copy(), vt.copy(), at.copy() * 0, at.copy() * 0, q.copy(),
                   qd.copy(), av.copy() * 0, av.copy() * 0,
                   track.g_post if track.g_post.size else np.ones(u.size), sim.dt,
                   sim.track_scheme == TRACK_IMEX, n),
        "books": (_rep_books, q, t, veh, cont, sim, wx, normal, lateral, wheel_n, lost, scratch,
                  n, max(1, n * nrec // calls)),
    }
    imex = sim.track_scheme == TRACK_IMEX
    if imex:
        args["imex_operator"] = (_rep_imex_operator, track, at.copy(), np.zeros(u.size), n)
    for k, a in args.items():  # compile (or load) every timing kernel first
        a[0](*a[1:-2], 1, 1) if k == "books" else a[0](*a[1:-1], 1)
    per_call = {k: _cpu(a[0], *a[1:]) / n for k, a in args.items()}
    tangential_calls = calls // sim.tangential_every + 1
    phases = {
        "track_products": per_call["track"] * calls,
        "vehicle": per_call["vehicle"] * calls,
        "contact_geometry": per_call["geometry"] * calls,
        "hertz_and_forces": max(0.0, per_call["contact_no_fastsim"] - per_call["geometry"]) * calls,
        "fastsim": max(0.0, per_call["contact_fastsim"] - per_call["contact_no_fastsim"])
        * tangential_calls,
        "stress_point_rail": per_call["stress_point"] * calls,
        "stress_other_rails": per_call["stress_other"] * other_calls,
        "imex_operator": per_call.get("imex_operator", 0.0) * calls,
        "state_update": per_call["update"] * nsteps,
        "bookkeeping": per_call["books"] * calls,
    }
    kc2 = solver.kernel_call(case)
    c0 = time.thread_time()
    run_coupled(*kc2[:10])
    loop = time.thread_time() - c0
    total = sum(phases.values())
    return {
        "steps": nsteps,
        "dt_s": sim.dt,
        "loop_cpu_s": round(loop, 4),
        "sum_of_phases_s": round(total, 4),
        "phases_s": {k: round(v, 4) for k, v in phases.items()},
        "phases_share": {k: round(v / total, 3) for k, v in phases.items()},
        "per_step_us": {k: round(v / calls * 1e6, 3) for k, v in phases.items()},
    }
