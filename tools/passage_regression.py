"""Bit-identity check of the solver before its new digest is recorded as giving the old
numbers (``python -m highfidelity.digest --same-numbers-as OLD --bit-identical``,
highfidelity/lineage.py) or the recorded digest is restamped.

A change that moves solver code (a module moved, split or renamed, imports rewritten)
changes :func:`highfidelity.solver_source_digest` without changing a number.  Before the
shipped data are restamped (``python -m highfidelity.digest --restamp``,
docs/model.md "Provenance"), show that every passage is bit-identical:

    python tools/passage_regression.py record before.npz     # on the tree before the change
    python tools/passage_regression.py record after.npz      # on the tree after it
    python tools/passage_regression.py compare before.npz after.npz   # exit 0: identical

A change that adds a parameter whose default keeps the old behaviour (a new turnout key,
say) also adds that key to every passage's metadata; name it so that compare accepts it
as the only difference there (it must be absent before and hold exactly that value after):

    python tools/passage_regression.py compare before.npz after.npz \
        --added-default turnout.plate_pad_stiffness_applies_to=rail_seat

``record --reference PATH`` runs the same passages with the reference configuration
(``SolverSettings.reference()``, solver 0.3.0's numerics; on a tree before issue 21 the
default settings, which were that configuration), to show that the reference stayed
bit-identical to the solver it reproduces.

``record`` runs five passages — passenger and freight at their nominal inputs, freight at
100 km/h with a 60 t car body, the passenger with the conical-tread contact, the passenger
at 180 km/h with μ = 0.25 — and stores every array of each :class:`Passage` (stress
history, peaks, minima, contact forces, axle positions, rainflow cycles, extras) and its
metadata without the timings.  It runs on the flat layout of solver 0.2.0 and on the
subpackages of issue 13.  ``compare`` demands equal dtypes and ``np.array_equal`` (NaN
equal to NaN) for every array and equal metadata.
"""
from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np

#: Metadata keys that are timings (they differ from run to run).
TIMINGS = ("wall_s", "loop_s", "loop_cpu_s")


def _solver():
    try:  # issue 13's layout
        from highfidelity.solver.runner import SolverSettings, simulate
        from highfidelity.vehicle.case import Case
    except ImportError:  # the flat layout before it
        from highfidelity.case import Case
        from highfidelity.simulate import SolverSettings, simulate
    return Case, SolverSettings, simulate


def regression_runs(reference: bool = False) -> dict:
    """The five passages: name → (case, settings or None for the defaults)."""
    Case, SolverSettings, _ = _solver()
    if reference and hasattr(SolverSettings, "reference"):
        make = SolverSettings.reference
    else:  # the defaults (before issue 21 they were the reference)
        make = SolverSettings
    base = make() if reference else None
    return {
        "passenger_nominal": (Case.nominal("passenger"), base),
        "freight_nominal": (Case.nominal("freight"), base),
        "freight_100_mass": (Case.nominal("freight", speed_kmh=100, car_body_mass_kg=60000), base),
        "passenger_cone": (Case.nominal("passenger"), make(contact_model="cone")),
        "passenger_mu": (Case.nominal("passenger", friction_coefficient=0.25, speed_kmh=180), base),
    }


def record(path: str, reference: bool = False) -> None:
    _, _, simulate = _solver()
    arrays, metas = {}, {}
    for name, (case, settings) in regression_runs(reference).items():
        p = simulate(case) if settings is None else simulate(case, settings=settings)
        for f in dataclasses.fields(p):
            value = getattr(p, f.name)
            if f.name == "meta":
                metas[name] = {k: v for k, v in value.items() if k not in TIMINGS}
                if reference:  # the settings' names changed with issue 21; the numbers not
                    metas[name].pop("settings", None)
            elif f.name == "extra":
                arrays.update({f"{name}/extra/{k}": v for k, v in value.items()})
            else:
                arrays[f"{name}/{f.name}"] = value
        print(f"{name}: max peak {float(np.max(p.point_peak_stress_mpa)):.6f} MPa", flush=True)
    arrays["meta_json"] = np.array(json.dumps(metas, sort_keys=True))
    np.savez_compressed(path, **arrays)


def compare(a_path: str, b_path: str, added_defaults: dict[str, str] | None = None) -> int:
    a, b = np.load(a_path, allow_pickle=False), np.load(b_path, allow_pickle=False)
    bad = sorted(set(a.files) ^ set(b.files))
    for k in sorted(set(a.files) & set(b.files)):
        x, y = a[k], b[k]
        if k == "meta_json" and added_defaults:
            if not _meta_equal_but_added(str(x), str(y), added_defaults):
                bad.append(k)
            continue
        if x.dtype != y.dtype or not np.array_equal(x, y, equal_nan=x.dtype.kind in "fc"):
            bad.append(k)
    for k in bad:
        print(f"different: {k}")
    print(f"{len(a.files)} arrays: " + ("all bit-identical" if not bad else f"{len(bad)} differ"))
    return 1 if bad else 0


def _meta_equal_but_added(a_json: str, b_json: str, added: dict[str, str]) -> bool:
    """Every passage's metadata equal once each dotted key of ``added`` is dropped from
    ``b`` — where it must hold exactly the given value (compared as text) — and is absent
    from ``a``."""
    a_meta, b_meta = json.loads(a_json), json.loads(b_json)
    for name, meta in b_meta.items():
        for dotted, value in added.items():
            *path, last = dotted.split(".")
            node_a, node_b = a_meta.get(name, {}), meta
            for part in path:
                node_a, node_b = node_a.get(part, {}), node_b.get(part, {})
            if last in node_a or str(node_b.get(last)) != value:
                print(f"{name}: {dotted} is not a new key with value {value!r}")
                return False
            node_b.pop(last)
    return a_meta == b_meta


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "record":
        record(argv[1])
        return 0
    if len(argv) == 3 and argv[0] == "record" and argv[1] == "--reference":
        record(argv[2], reference=True)
        return 0
    if len(argv) >= 3 and argv[0] == "compare":
        rest, added = argv[3:], {}
        while rest[:1] == ["--added-default"] and len(rest) >= 2 and "=" in rest[1]:
            key, value = rest[1].split("=", 1)
            added[key] = value
            rest = rest[2:]
        if not rest:
            return compare(argv[1], argv[2], added)
    print(__doc__.split("\n\n")[1], file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
