"""The runner: build once per turnout and vehicle, then simulate many cases.

``Solver(vehicle, turnout)`` (a vehicle preset, alias, file or
:class:`~highfidelity.vehicle.model.Vehicle`) assembles the track model, the stress recovery operator and
the contact geometry tables once; ``Solver.run(case)`` only assembles the 42×42 vehicle
matrices for the case's inputs (microseconds), finds the static equilibrium and calls the
compiled time loop (:func:`highfidelity.solver.integrator.run_coupled`).  ``simulate(case)`` is
the one-call convenience that caches solvers per (vehicle definition, turnout, settings).
"""
from __future__ import annotations

import logging
import math
import time
from functools import cached_property
from pathlib import Path
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .. import __version__
from ..contact.cone import build_cone_contact_geometry
from ..contact.tables import CONTACT_RAILS, build_contact_geometry
from ..geometry.point_rail import PointRailGeometry
from ..geometry.turnout import Turnout
from ..params import ParameterError
from ..track.assembly import build_track
from ..track.beam import hermite_shape
from ..track.model import TrackModel
from ..track.rainflow import rainflow_sections
from ..track.stress import build_point_rail_sections, build_stress_recovery
from ..vehicle.case import Case
from ..vehicle.model import Vehicle, VehicleModel, build_vehicle_model
from ..vehicle.presets import resolve_vehicle, vehicle_digest
from .integrator import (
    STATUS_NONFINITE, STATUS_OK, STATUS_TEXT, Outputs, SimSettings, StressArrays, TrackArrays,
    VehicleArrays, run_coupled,
)
from .numerics import (
    heel_tie_groups, implicit_damping_operator, kernel_mass, stability_limit_s, tie_matrix,
)
from .kernel_arrays import block_permutation, kernel_track_arrays, rail_permutation
from .passage import Passage
from .settings import CONTACT_MODELS, TRACK_INTEGRATORS, SolverSettings
from .table_cache import DiskTables, TrackInputs, WheelInputs, load_section_grid, store_section_grid

log = logging.getLogger(__name__)

__all__ = ["Solver", "SimulationError", "simulate", "SolverSettings", "contact_tables"]


class KernelCall(NamedTuple):
    """The arguments of :func:`.integrator.run_coupled` for one passage (its state
    arrays are advanced in place), and the static wheel loads P (N) it starts from."""
    track: TrackArrays
    veh: VehicleArrays
    cont: object  # ContactArrays
    stress: StressArrays
    sim: SimSettings
    u: np.ndarray
    vt: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    out: Outputs
    static_loads_n: np.ndarray


class SimulationError(RuntimeError):
    """A run that cannot produce valid data (unstable, contact lost ...): never written as data."""


def _nonzero_terms_first(dofs: np.ndarray, coefs: np.ndarray) -> tuple:
    """The stress maps' terms (σ_s = Σ_j coefs[s, j]·u[dofs[s, j]]) with each row's
    non-zero coefficients moved first, in their order, and their count per row: the
    kernel sums those only.  A zero coefficient's term is ±0 for a finite state and
    adding it changes no sum (which starts at +0.0 and so never is −0.0): the stresses'
    bits stay (a non-finite state stops the run as unstable either way)."""
    order = np.argsort(coefs == 0.0, axis=1, kind="stable")
    dofs = np.take_along_axis(np.asarray(dofs, dtype=np.int64), order, axis=1)
    coefs = np.take_along_axis(np.asarray(coefs, dtype=float), order, axis=1)
    dofs[coefs == 0.0] = 0  # never read
    return (np.ascontiguousarray(dofs), np.ascontiguousarray(coefs),
            (coefs != 0.0).sum(axis=1).astype(np.int64))



def _load_lookup(elem_x0: np.ndarray, elem_len: np.ndarray) -> tuple:
    """StressArrays' ``load_order``, ``load_x0``, ``load_len_max``: the sections with a
    load term (element length > 0) in ascending element start (stable), those starts,
    and the longest element (0 where none)."""
    idx = np.flatnonzero(elem_len > 0.0)
    idx = idx[np.argsort(elem_x0[idx], kind="stable")].astype(np.int64)
    return (idx, np.ascontiguousarray(elem_x0[idx], dtype=float),
            float(elem_len[idx].max()) if idx.size else 0.0)

#: The shortest run of sections at consecutive nodes streamed (shorter ones, such as a
#: fine section that falls on a node, stay in the indexed map).
MIN_STREAM = 8


def _section_streams(track: TrackModel, rail_of: np.ndarray, x_of: np.ndarray,
                     dofs: np.ndarray, coefs: np.ndarray, inv: np.ndarray) -> tuple:
    """StressArrays' ``rs_seg`` and ``rs_coef``: the runs of sections at consecutive nodes
    of a rail (at least MIN_STREAM) as streams along the rail's w and θ runs in the IMEX
    loop's numbering ``inv`` (old DOF → kernel DOF).  Sections in the solver's order
    (``rail_of``, ``x_of``; ``dofs`` in the old numbering and ``coefs`` in slot order).
    Each section's non-zero terms go to the stream's slots w, θ of nodes j − 1, j, j + 1
    by their DOF; a run is streamed only if every term finds its slot and in the order
    of the section's own sum (so the stream adds the same terms in the same order)."""
    segs, cols = [], []
    ns, s, col = len(x_of), 0, 0
    while s < ns:
        r = track.rail(str(rail_of[s]))
        nx = r.node_x_m
        k = int(np.searchsorted(nx, x_of[s]))
        e = s
        while (e < ns and rail_of[e] == rail_of[s] and k + e - s < nx.size
               and x_of[e] == nx[k + e - s]):
            e += 1
        if e - s < MIN_STREAM:
            s += 1
            continue
        m = e - s
        da, db = int(inv[r.dof_w[k]]), int(inv[r.dof_theta[k]])
        c = np.zeros((6, m))
        ok = True
        for j in range(m):
            want = [da + j - 1, db + j - 1, da + j, db + j, da + j + 1, db + j + 1]
            last = -1
            for t in np.flatnonzero(coefs[s + j] != 0.0):
                d = int(inv[dofs[s + j, t]])
                slot = want.index(d) if d in want else -1
                if slot <= last:
                    ok = False
                    break
                c[slot, j] = coefs[s + j, t]
                last = slot
            if not ok:
                break
        if ok:
            segs.append([s, m, da, db, col])
            cols.append(c)
            col += m
        s = e
    return (np.array(segs, dtype=np.int64).reshape(-1, 5),
            np.ascontiguousarray(np.concatenate(cols, axis=1) if cols else np.zeros((6, 0))))


class Solver:
    """Compiled solver for one turnout and one vehicle definition."""

    def __init__(self, vehicle: str | Path | Vehicle, turnout: Turnout | None = None,
                 settings: SolverSettings | None = None, *, plain_rail_dip=None):
        """``vehicle``: a preset name (``crh2``, ``c70``, ``c70-empty``), an alias
        (``passenger``, ``freight``), a vehicle TOML file or a
        :class:`~highfidelity.vehicle.model.Vehicle`.  ``plain_rail_dip``: optional
        (x_m, depth_m) vertical irregularity of the plain rail's top for the profile
        contact model (the P2 check against Jenkins et al.)."""
        self.base_vehicle = resolve_vehicle(vehicle)
        self.vehicle_name = self.base_vehicle.name
        self.vehicle_sha256 = vehicle_digest(self.base_vehicle)
        self.turnout = turnout if turnout is not None else Turnout.default()
        self.settings = settings if settings is not None else SolverSettings()
        t0 = time.perf_counter()
        self.geometry = PointRailGeometry.from_file(self.turnout.point_geometry_path)
        # the point rail's section grid from the disk cache where a process built it
        # (the track assembly and the stress recovery read it; bit-identical)
        grid_on_disk = load_section_grid(self.geometry)
        self.track: TrackModel = build_track(self.turnout)
        if self.settings.contact_model != "profile" and plain_rail_dip is not None:
            raise ParameterError("plain_rail_dip: needs settings.contact_model = 'profile'")
        self.contact = _contact_tables(self.track, self.geometry, self.base_vehicle,
                                       self.settings.contact_model, plain_rail_dip)
        rec = build_stress_recovery(self.track, [r for r in self.track.rail_names if r != "point"])
        prec = build_point_rail_sections(self.track, self.geometry)
        if not grid_on_disk:
            store_section_grid(self.geometry)
        # point-rail sections within history_length_m first: their history is recorded
        hist = prec.x_m <= self.settings.history_length_m + 1e-9
        order = np.concatenate([np.flatnonzero(hist), np.flatnonzero(~hist)])
        self.n_hist = int(hist.sum())
        self.n_point = int(prec.x_m.size)  # the point rail's sections come first
        loads = [np.concatenate([v[order], np.zeros(rec.n_sections)]) for v in prec.load_terms()]
        self.section_rail = np.concatenate([prec.rail[order], rec.rail])
        self.section_x_m = np.concatenate([prec.x_m[order], rec.x_m])
        dofs = np.concatenate([prec.dofs[order], rec.dofs])
        coefs = np.concatenate([prec.coefs[order], rec.coefs])
        point_index = CONTACT_RAILS.index("point")
        self._stress_terms = (point_index, *loads)
        # the numerical track model the loop integrates (numerics.py)
        self.mass = kernel_mass(self.track, self.settings.rotary_inertia_scale)
        self.tie_groups = heel_tie_groups(self.track) if self.settings.tie_heel_bolts else []
        self._tie_T = tie_matrix(self.track.ndof, self.tie_groups) if self.tie_groups else None
        imex = self.settings.track_integrator == "imex"
        self.perm = rail_permutation(self.track) if imex else block_permutation(self.track)
        inv = np.empty(self.track.ndof, dtype=np.int64)
        inv[self.perm[self.perm >= 0]] = np.flatnonzero(self.perm >= 0)
        self._inv_perm = inv
        G = implicit_damping_operator(self.mass, self.track.C, self.dt_s, self._tie_T) if imex else None
        self.track_arrays = kernel_track_arrays(self.track, self.perm, self.mass,
                                                [inv[g] for g in self.tie_groups], G)
        # the contact and stress tables in the kernel's numbering
        ca = self.contact.arrays
        self.kernel_contact = ca._replace(vdofs=inv[ca.vdofs], ldofs=inv[ca.ldofs])
        streams = (_section_streams(self.track, self.section_rail, self.section_x_m, dofs,
                                    coefs, inv) if imex else
                   (np.zeros((0, 5), dtype=np.int64), np.zeros((6, 0))))
        self.stress_arrays = StressArrays(*_nonzero_terms_first(inv[dofs], coefs),
                                          *self._stress_terms, *_load_lookup(*loads[:2]),
                                          *streams)
        self.build_s = time.perf_counter() - t0
        log.info("solver for %s built in %.2f s (%d track DOF)", self.vehicle_name, self.build_s,
                 self.track.ndof)

    # ---------------------------------------------------------------- numerics --
    @cached_property
    def _track_lu(self):
        K = sp.csc_matrix(self.track.K)
        if self._tie_T is not None:
            K = sp.csc_matrix(self._tie_T.T @ K @ self._tie_T)
        return spla.splu(K)

    def _static_flexibility(self, loads: np.ndarray) -> np.ndarray:
        """K⁻¹ loads (ndof, n) on the integrated model (the heel ties, where set, as
        constraints: T (TᵀKT)⁻¹ Tᵀ)."""
        if self._tie_T is None:
            return self._track_lu.solve(loads)
        return self._tie_T @ self._track_lu.solve(np.asarray(self._tie_T.T @ loads))

    @cached_property
    def stability_dt_s(self) -> float:
        """Explicit stability limit 2/ω_max of the integrated undamped track (its masses
        and ties, :func:`.numerics.stability_limit_s`).  The default step keeps a margin
        (``dt_stability_fraction``) for the Hertz contact springs and damping."""
        return stability_limit_s(self.track.K, self.mass, self._tie_T)

    @property
    def dt_s(self) -> float:
        if self.settings.dt_s is not None:
            return float(self.settings.dt_s)
        st = self.settings
        return min(st.max_dt_s, st.dt_stability_fraction * self.stability_dt_s)

    # ------------------------------------------------------------------ statics --
    def _static_state(self, vm: VehicleModel, x_ref0: float):
        """Static equilibrium of vehicle + track under gravity, wheels at x_ref0.

        Newton's method on the vehicle's vertical DOF (z, roll, pitch of car body and
        bogies; z, roll of wheelsets) and the 8 wheel loads P, with the track entering
        through its exact static flexibility under the wheels, w = G·P (G from 8 sparse
        solves with the factorised K).  Equations: suspension equilibrium
        K q − g + A P = 0, and for every wheel the contact condition
        z + roll·y_c − g − w = approach of the vertical load P (Hertz, normal load
        P / cos γ, normal approach δ_z cos γ), with the unloaded gap g, contact offset y_c
        and angle γ of the contact tables for a centred wheelset.
        Longitudinal, lateral and yaw DOF stay 0 (symmetric, straight track).
        """
        v = vm.vehicle
        cg = self.contact.arrays
        wheels = []  # (ws, side, candidate index, x)
        for c in range(cg.cand_ws.size):
            r = cg.cand_rail[c]
            ws = int(cg.cand_ws[c])
            x = x_ref0 + vm.axle_x_m[ws]
            if not (cg.x_min[r] <= x <= cg.x_max[r]):
                continue
            if self.contact.labels[c].endswith("point"):
                raise ParameterError("settings.lead_start_m: the vehicle must start before the point-rail tip")
            wheels.append((ws, float(cg.cand_side[c]), c, x))
        if len(wheels) != 8:
            raise ParameterError("turnout: the vehicle does not stand fully on the model at the start; "
                                 "lengthen the model (x_start_m) or move settings.lead_start_m")
        nt = self.track.ndof
        Nmat = np.zeros((nt, 8))  # load distribution of each wheel
        c0 = np.zeros(8)
        ch = np.zeros(8)
        yc = np.zeros(8)
        for i, (ws, side, c, x) in enumerate(wheels):
            r = cg.cand_rail[c]
            off, n = cg.node_off[r], cg.node_n[r]
            nx = cg.node_x[off:off + n]
            e = int(np.clip(np.searchsorted(nx, x, side="right") - 1, 0, n - 2))
            le = nx[e + 1] - nx[e]
            d = [cg.vdofs[off + e, 0], cg.vdofs[off + e, 1], cg.vdofs[off + e + 1, 0],
                 cg.vdofs[off + e + 1, 1]]
            Nmat[d, i] = hermite_shape((x - nx[e]) / le, le, 0.0)
            yc[i], c0[i], ch[i] = self.contact.static_terms(c, x)
        U = self._static_flexibility(Nmat)  # (nt, 8) track displacement per unit wheel load
        G = Nmat.T @ U
        dofs = [6 * b + k for b in range(3) for k in (2, 3, 4)]
        dofs += [6 * (3 + w) + k for w in range(4) for k in (2, 3)]
        dofs = np.array(dofs)
        nq = dofs.size
        A = np.zeros((nq, 8))
        for i, (ws, side, c, x) in enumerate(wheels):
            A[list(dofs).index(6 * (3 + ws) + 2), i] = 1.0
            A[list(dofs).index(6 * (3 + ws) + 3), i] = yc[i]
        K = vm.K[np.ix_(dofs, dofs)]
        g = vm.gravity_force[dofs]
        P = np.full(8, v.static_wheel_load_n)
        qf = np.zeros(nq)
        for _ in range(50):
            approach = (P / ch) ** (2.0 / 3.0)
            r1 = K @ qf - g + A @ P
            r2 = A.T @ qf - G @ P - c0 - approach
            J = np.block([[K, A], [A.T, -G - np.diag((2.0 / 3.0) * approach / P)]])
            step = np.linalg.solve(J, -np.concatenate([r1, r2]))
            qf += step[:nq]
            P = np.maximum(P + step[nq:], 1e-3 * v.static_wheel_load_n)
            if np.max(np.abs(step[nq:])) < 1e-9 * v.static_wheel_load_n:
                break
        else:
            raise SimulationError("static equilibrium did not converge")
        q = np.zeros(42)
        q[dofs] = qf
        return U @ P, q, P

    # -------------------------------------------------------------------- run --
    def kernel_call(self, case: Case) -> "KernelCall":
        """Everything one passage's time loop takes: the kernel's arrays for ``case``
        (its vehicle matrices, the static equilibrium it starts from, the output buffers)
        and what the post-processing needs.  :meth:`run` passes it to
        :func:`.integrator.run_coupled`; ``benchmarks/solver.py`` times the loop's phases
        on it."""
        # Long: the passage's set-up: vehicle, step count, static state, buffers, kernel tuples.
        if case.vehicle_sha256 != self.vehicle_sha256:
            raise ParameterError(f"case.vehicle: {case.vehicle!r} (sha256 {case.vehicle_sha256[:12]}…) "
                                 f"is not this solver's vehicle {self.vehicle_name!r} "
                                 f"(sha256 {self.vehicle_sha256[:12]}…)")
        veh = case.vehicle_params(self.base_vehicle)
        vm = build_vehicle_model(veh)
        st = self.settings
        V = veh.nominal_speed_m_per_s
        dt = self.dt_s
        x_ref0 = st.lead_start_m - vm.axle_x_m[0]
        x_ref1 = st.trail_end_m - vm.axle_x_m[-1]
        if st.duration_s is not None:
            nsteps = int(math.ceil(st.duration_s / dt))
            x_ref1 = x_ref0 + V * nsteps * dt
        else:
            nsteps = int(math.ceil((x_ref1 - x_ref0) / (V * dt)))
        lead_end = x_ref1 + vm.axle_x_m[0]
        plain = self.track.rail("plain")
        if lead_end > plain.node_x_m[-1] - 3.0:
            raise ParameterError(
                f"turnout.x_end_m: the model must extend ≥ 3 m beyond the leading axle's end "
                f"position {lead_end:.1f} m")
        u_old, q, P = self._static_state(vm, x_ref0)
        u = np.zeros(self.perm.size)
        u[self.perm >= 0] = u_old[self.perm[self.perm >= 0]]
        vt = np.zeros_like(u)
        qd = np.zeros(42)
        rec_every = max(1, int(round(st.record_dt_s / dt)))
        nrec = nsteps // rec_every + 1
        nc = self.contact.arrays.cand_ws.size
        ns = self.stress_arrays.dofs.shape[0]
        out = Outputs(
            time=np.zeros(nrec), stress=np.zeros((nrec, self.n_hist)),
            peak_max=np.zeros(ns), peak_min=np.zeros(ns),
            normal=np.zeros((nrec, nc)), lateral=np.zeros((nrec, nc)),
            contact_x=np.zeros((nrec, 4)), vehicle_q=np.zeros((nrec, 42)),
        )
        G = veh.wheel_young_modulus_pa / (2 * (1 + veh.wheel_poisson))
        pattern = sp.csr_matrix((vm.K != 0) | (vm.C != 0))
        pattern.sort_indices()
        va = VehicleArrays(vm.K, vm.C, pattern.indptr.astype(np.int64),
                           pattern.indices.astype(np.int64), 1.0 / vm.mass, vm.gravity_force, q.copy(),
                           vm.axle_x_m.astype(float),
                           veh.wheel_radius_m, veh.wheel_conicity,
                           veh.tape_circle_half_spacing_m, V, veh.friction_coefficient, G)
        # divergence bounds: 20 mm of rail deflection (static ≈ 1 mm), 0.2 m of vehicle
        # motion about its static equilibrium
        sim = SimSettings(dt, nsteps, x_ref0, rec_every, st.tangential_every, st.fastsim_nx,
                          st.fastsim_ny, 0.02, 0.2,
                          max(1, int(round(st.max_lost_contact_s / dt))), self.n_hist,
                          ns if st.all_peaks_every_step else self.n_point,
                          TRACK_INTEGRATORS[st.track_integrator])
        return KernelCall(self.track_arrays, va, self.kernel_contact, self.stress_arrays, sim,
                          u, vt, q, qd, out, P)

    def run(self, case: Case) -> Passage:
        # Long: one passage: the kernel call and the post-processing of its outputs.
        t_wall = time.perf_counter()
        kc = self.kernel_call(case)
        track, va, cont, stress, sim, u, vt, q, qd, out, P = kc
        st = self.settings
        dt, nsteps, rec_every = sim.dt, sim.nsteps, sim.record_every
        t_loop, c_loop = time.perf_counter(), time.thread_time()
        status, steps = run_coupled(track, va, cont, stress, sim, u, vt, q, qd, out)
        loop_s = time.perf_counter() - t_loop
        loop_cpu_s = time.thread_time() - c_loop  # this thread's CPU time: robust to load
        if status == STATUS_OK and not (np.all(np.isfinite(out.peak_max))
                                        and np.all(np.isfinite(out.peak_min))):
            status = STATUS_NONFINITE  # never hand out non-finite peaks as data
        if status != STATUS_OK:
            raise SimulationError(
                f"{case.vehicle} at {case.speed_kmh:g} km/h: {STATUS_TEXT[status]} "
                f"at step {steps} of {nsteps} (t = {steps * dt:.4f} s)")
        hist_mpa = out.stress * 1e-6
        cyc = rainflow_sections(hist_mpa)
        wall = time.perf_counter() - t_wall
        meta = {
            "case": case.to_dict(),
            "vehicle_definition": self.base_vehicle.to_dict(),
            "solver_version": __version__,
            "turnout": self.turnout.to_dict(),
            "settings": {k: getattr(st, k) for k in st.__dataclass_fields__},
            "configuration": st.configuration,
            "dt_s": dt,
            "steps": nsteps,
            "dofs": int(self.track.ndof + 42),
            "track_dofs": int(self.track.ndof),
            "wall_s": round(wall, 4),
            "loop_s": round(loop_s, 4),
            "loop_cpu_s": round(loop_cpu_s, 4),
            "static_wheel_loads_kn": (P / 1e3).round(4).tolist(),
            "max_wheel_flight_ms": _longest_flight_ms(out, self.contact.arrays, rec_every * dt),
            "max_wheelset_lateral_mm": float(np.abs(out.vehicle_q[:, [6 * (3 + w) + 1 for w in range(4)]]).max() * 1e3),
        }
        return Passage(
            meta=meta, time_s=out.time, section_rail=self.section_rail,
            section_x_m=self.section_x_m, stress_mpa=hist_mpa,
            peak_stress_mpa=out.peak_max * 1e-6, min_stress_mpa=out.peak_min * 1e-6,
            contact_labels=np.array(self.contact.labels),
            normal_force_kn=out.normal * 1e-3, lateral_force_kn=out.lateral * 1e-3,
            axle_x_m=out.contact_x,
            cycles_ranges_mpa=cyc.ranges, cycles_means_mpa=cyc.means,
            cycles_counts=cyc.counts, cycles_offsets=cyc.offsets,
        )


def _longest_flight_ms(out: Outputs, cont, record_dt: float) -> float:
    """Longest time any wheel spent off every rail, at the recording resolution."""
    longest = 0
    for ws in range(4):
        for side in (-1.0, 1.0):
            cols = np.flatnonzero((cont.cand_ws == ws) & (cont.cand_side == side))
            off = out.normal[:, cols].sum(axis=1) <= 0.0
            # the longest run of recorded samples off: from the run boundaries
            edges = np.flatnonzero(np.diff(np.concatenate([[0], off.view(np.int8), [0]])))
            if edges.size:
                longest = max(longest, int(np.max(edges[1::2] - edges[0::2])))
    return round(longest * record_dt * 1e3, 3)


#: Contact tables built in this process, by (the track's and the wheel's inputs to them,
#: contact model; :class:`.table_cache.TrackInputs`, :class:`.table_cache.WheelInputs`):
#: solvers of the same vehicle on the same turnout — or of vehicles and turnouts that
#: differ only in values the tables do not read, such as a wagon's load or the pads'
#: stiffness — with any numerical settings (the reference and the fast configuration)
#: share them instead of rebuilding them (≈ 17 s each on the project's
#: 2-core machine, 2026-12-21; 5.5 s in solver 0.2.0), and kept on disk for the next
#: process (:mod:`.table_cache`: a fresh process loads them in ≈ 0.05 s).
_CONTACT_TABLES: dict = DiskTables()


def _contact_tables(track: TrackModel, geometry, vehicle, model: str, plain_rail_dip):
    """The contact tables of ``vehicle`` on ``track`` (profile or cone model), built once
    per process and key; a plain-rail dip (a test input) is never cached."""
    def build():
        if model == "profile":
            return build_contact_geometry(track, geometry, vehicle, plain_rail_dip=plain_rail_dip)
        return build_cone_contact_geometry(track, geometry, vehicle)

    if plain_rail_dip is not None:
        return build()
    # what the build reads of the track and of the vehicle (table_cache's notes)
    key = (TrackInputs.of(track), WheelInputs.of(vehicle), model)
    if key not in _CONTACT_TABLES:
        if len(_CONTACT_TABLES) >= 8:  # a long study over many turnouts: keep the newest
            _CONTACT_TABLES.pop(next(iter(_CONTACT_TABLES)))
        _CONTACT_TABLES[key] = build()
    return _CONTACT_TABLES[key]


def contact_tables(turnout: Turnout, vehicle: Vehicle, model: str = "profile"):
    """The contact tables of ``vehicle`` on ``turnout`` as a solver gets them — from this
    process's memo, else the disk cache, else built (and kept in both): for ``frog
    geometry``, which needs the tables without a passage."""
    geom = PointRailGeometry.from_file(turnout.point_geometry_path)
    return _contact_tables(build_track(turnout), geom, vehicle, model, None)


_SOLVERS: dict = {}


def simulate(case: Case, turnout: Turnout | None = None,
             settings: SolverSettings | None = None, *, vehicle: Vehicle | None = None) -> Passage:
    """Simulate one passage; solvers are built once per (vehicle definition, turnout,
    settings).  ``vehicle``: the case's vehicle definition where it is not a preset
    (default: the preset the case names)."""
    key = (case.vehicle_sha256, turnout, settings)
    solver = _SOLVERS.get(key)
    if solver is None:
        solver = _SOLVERS[key] = Solver(case.vehicle if vehicle is None else vehicle,
                                        turnout, settings)
    return solver.run(case)
