"""The contact tables on disk (highfidelity/solver/table_cache.py).

Reference: the tables the build returns.  An entry must give back the very arrays (bit for
bit) and a passage on loaded tables must equal the passage on built ones in every array;
a fresh process must load instead of building; a damaged, foreign or unwritable entry must
never give other tables or fail a passage.
"""
from __future__ import annotations

import dataclasses
import logging
import os
import subprocess
import sys

import numpy as np
import pytest

from highfidelity.geometry.turnout import Turnout
from highfidelity.solver import runner, table_cache
from highfidelity.solver.runner import Solver
from highfidelity.track.assembly import build_track
from highfidelity.vehicle.case import Case
from highfidelity.vehicle.presets import resolve_vehicle

from ..passages import SHORT


def _arrays_equal(a, b) -> None:
    """Every field of two ContactArrays equal, bit for bit, with the same dtype."""
    for name in a._fields:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert np.array_equal(x.view(np.uint8), y.view(np.uint8)), name
        else:
            assert x == y, name


@pytest.fixture(scope="module")
def built():
    """The CRH2's profile tables on the default turnout, as this process's solver has them,
    and the default track's inputs to them (the entries' key)."""
    v = resolve_vehicle("crh2")
    t = Turnout.default()
    return table_cache.TrackInputs.of(build_track(t)), v, runner.contact_tables(t, v)


def test_an_entry_gives_back_the_built_tables_and_the_same_passage(built, tmp_path, monkeypatch):
    """Stored and loaded: every kernel array and every rail table bit-identical; a short
    passage on a solver that loaded them equals, array for array, the passage on a solver
    with the built tables."""
    inputs, v, cg = built
    t = Turnout.default()
    key = table_cache.entry_key(inputs, table_cache.WheelInputs.of(v), "profile")
    path = table_cache.store(tmp_path, key, cg)
    assert path is not None and path.parent == tmp_path
    loaded = table_cache.load(tmp_path, key)
    assert loaded is not cg
    _arrays_equal(cg.arrays, loaded.arrays)
    assert loaded.labels == cg.labels and loaded.gap_reference_m == cg.gap_reference_m
    assert loaded.wheel.name == cg.wheel.name and loaded.wheel.conicity == cg.wheel.conicity
    assert np.array_equal(loaded.wheel.s_m, cg.wheel.s_m) and np.array_equal(loaded.wheel.h_m, cg.wheel.h_m)
    for rail, tab in cg.tables.items():
        for f in dataclasses.fields(tab):
            assert np.array_equal(np.asarray(getattr(tab, f.name)), np.asarray(getattr(loaded.tables[rail], f.name))), (rail, f.name)

    case = Case.nominal("crh2")
    a = Solver(v, t, SHORT).run(case)
    monkeypatch.setattr(runner, "_CONTACT_TABLES", table_cache.DiskTables(directory=tmp_path))
    solver = Solver(v, t, SHORT)
    assert solver.contact is not cg  # loaded from disk, not this process's build
    b = solver.run(case)
    for name in ("stress_mpa", "peak_stress_mpa", "min_stress_mpa", "normal_force_kn",
                 "lateral_force_kn", "axle_x_m", "cycles_ranges_mpa", "cycles_counts"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


FRESH = r"""
import sys
from highfidelity.geometry.turnout import Turnout
from highfidelity.solver import runner, table_cache
from highfidelity.vehicle.presets import resolve_vehicle

def no_build(*a, **k):
    raise SystemExit("built the tables instead of loading them")

runner.build_contact_geometry = no_build
cg = runner.contact_tables(Turnout.default(), resolve_vehicle("crh2"))
print(len(cg.labels))
"""


def test_a_fresh_process_loads_the_tables_instead_of_building_them(built, tmp_path):
    """A new process (as ``frog simulate`` or a Dask worker is) with the entry on disk
    gets its tables without calling the build (which would exit it here)."""
    inputs, v, cg = built
    table_cache.store(tmp_path / "contact-tables", table_cache.entry_key(inputs, table_cache.WheelInputs.of(v), "profile"), cg)
    env = {**os.environ, table_cache.ENV_DIR: str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", FRESH], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == str(len(cg.labels))


def test_the_key_names_every_input_of_the_tables(built):
    """A turnout value the tables read (the nodes' layout, the steel's modulus, the
    point-rail file), a wheel value or the contact model is another entry; the same
    inputs, a turnout that differs only in a support's stiffness or damping, or a vehicle
    that differs only off its wheels (masses, speed), are the same entry."""
    inputs, v, _ = built
    t = Turnout.default()
    name = table_cache._entry_name

    def key(turnout, vehicle=v, model="profile"):
        return name(table_cache.entry_key(table_cache.TrackInputs.of(build_track(turnout)),
                                          table_cache.WheelInputs.of(vehicle), model))

    base = key(t)
    assert base == key(Turnout.default(), resolve_vehicle("crh2"))
    for field in ("rail_pad_vertical_stiffness_n_per_m", "plate_pad_vertical_damping_n_s_per_m",
                  "fastener_lateral_stiffness_n_per_m", "bolt_vertical_stiffness_n_per_m"):
        assert key(dataclasses.replace(t, **{field: 2.0 * getattr(t, field)})) == base, field
    for field in ("car_body_mass_kg", "nominal_speed_m_per_s"):
        assert key(t, dataclasses.replace(v, **{field: 0.9 * getattr(v, field)})) == base, field
    assert key(t, resolve_vehicle("c70-empty")) == key(t, resolve_vehicle("c70"))  # same wheels
    others = [key(dataclasses.replace(t, sleeper_spacing_m=0.62)),
              key(dataclasses.replace(t, x_start_m=t.x_start_m - 0.6)),
              key(dataclasses.replace(t, youngs_modulus_pa=0.99 * t.youngs_modulus_pa)),
              key(t, dataclasses.replace(v, wheel_radius_m=v.wheel_radius_m * 0.99)),
              key(t, dataclasses.replace(v, wheel_poisson=0.29)),
              key(t, resolve_vehicle("c70")),
              key(t, v, "cone")]
    assert len({base, *others}) == 1 + len(others)
    k = table_cache.entry_key(inputs, table_cache.WheelInputs.of(v), "profile")
    assert k["solver_sources_sha256"] and "numpy" in k
    assert k["wheel"]["wheel_profile"] == v.wheel_profile


class _OnlyTheInputs:
    """A track that has nothing but what :class:`table_cache.TrackInputs` names: the
    contact rails' node x and DOFs and the turnout's Young's modulus and point-rail file.
    Any other attribute the build would read raises AttributeError."""

    class _Rail:
        def __init__(self, rail):
            for f in ("node_x_m", "dof_w", "dof_theta", "dof_v", "dof_psi"):
                setattr(self, f, getattr(rail, f).copy())

    class _Turnout:
        def __init__(self, t):
            self.youngs_modulus_pa = t.youngs_modulus_pa
            self.point_geometry_path = t.point_geometry_path

    def __init__(self, track):
        from highfidelity.contact.arrays import CONTACT_RAILS

        self._rails = {n: self._Rail(track.rail(n)) for n in CONTACT_RAILS}
        self.turnout = self._Turnout(track.turnout)

    def rail(self, name):
        return self._rails[name]


class _OnlyTheWheel:
    """A vehicle that has nothing but what :class:`table_cache.WheelInputs` names."""

    def __init__(self, v):
        for f in dataclasses.fields(table_cache.WheelInputs):
            setattr(self, f.name, getattr(v, f.name))


def test_the_tables_read_nothing_of_the_track_and_vehicle_but_their_inputs(built):
    """The key's claim (:class:`table_cache.TrackInputs`, :class:`table_cache.WheelInputs`):
    the profile tables built on a stand-in track and vehicle with nothing but those inputs
    are the real ones' tables, bit for bit (reference: this process's tables of the CRH2
    on the default turnout), and so are the cone model's.  A build that read any other
    value — a stiffness, a position, a mass — would fail on the stand-ins."""
    from highfidelity.contact.cone import build_cone_contact_geometry
    from highfidelity.contact.tables import build_contact_geometry
    from highfidelity.geometry.point_rail import PointRailGeometry

    _, v, cg = built
    t = Turnout.default()
    stand_in = _OnlyTheInputs(build_track(t))
    wheel = _OnlyTheWheel(v)
    geom = PointRailGeometry.from_file(t.point_geometry_path)
    got = build_contact_geometry(stand_in, geom, wheel)
    _arrays_equal(cg.arrays, got.arrays)
    assert got.labels == cg.labels and got.gap_reference_m == cg.gap_reference_m
    # the cone model's build, the same way
    _arrays_equal(build_cone_contact_geometry(build_track(t), geom, v).arrays,
                  build_cone_contact_geometry(stand_in, geom, wheel).arrays)


def test_a_damaged_entry_is_removed_and_a_foreign_one_is_not_used(tmp_path, caplog):
    """A file whose bytes no longer match its digest is removed (the tables are then
    built); an entry stored under the same name for another key is not returned."""
    key = {"format": table_cache.CACHE_FORMAT, "k": 1}
    path = table_cache.store(tmp_path, key, {"tables": [1.0, 2.0]})
    assert table_cache.load(tmp_path, key) == {"tables": [1.0, 2.0]}
    data = bytearray(path.read_bytes())
    data[-5] ^= 0xFF
    path.write_bytes(bytes(data))
    with caplog.at_level(logging.WARNING, logger="highfidelity.solver.table_cache"):
        assert table_cache.load(tmp_path, key) is None
    assert not path.exists() and "damaged" in caplog.text
    table_cache.store(tmp_path, key, "x")
    os.replace(path, tmp_path / table_cache._entry_name({"other": 2}))
    assert table_cache.load(tmp_path, {"other": 2}) is None


def test_off_unwritable_and_the_size_limit(tmp_path, monkeypatch, caplog):
    """``FROG_CACHE_DIR=off`` turns the disk off; a directory that cannot be written is
    one warning and no error; beyond MAX_ENTRIES files the least recently used go."""
    monkeypatch.setenv(table_cache.ENV_DIR, "off")
    assert table_cache.cache_dir() is None
    monkeypatch.setenv(table_cache.ENV_DIR, str(tmp_path))
    assert table_cache.cache_dir() == tmp_path / "contact-tables"
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with caplog.at_level(logging.WARNING, logger="highfidelity.solver.table_cache"):
        assert table_cache.store(blocker / "sub", {"k": 0}, "x") is None
    assert "cannot write" in caplog.text
    d = tmp_path / "many"
    for i in range(table_cache.MAX_ENTRIES + 3):
        p = table_cache.store(d, {"k": i}, i)
        os.utime(p, (1_000_000 + i, 1_000_000 + i))  # i is the i-th most recent
    table_cache.store(d, {"k": "last"}, "last")
    kept = sorted(d.glob("*.npz"))
    assert len(kept) == table_cache.MAX_ENTRIES
    assert table_cache.load(d, {"k": 0}) is None and table_cache.load(d, {"k": "last"}) == "last"


def test_the_cone_tables_round_trip_and_nothing_else_is_rebuilt():
    """The cone model's tables (its own class) come back with every array bit-identical;
    a stored structure naming a class outside the fixed list is refused, not built."""
    import json

    from highfidelity.contact.cone import build_cone_contact_geometry
    from highfidelity.geometry.point_rail import PointRailGeometry
    from highfidelity.track.assembly import build_track

    t = Turnout.default()
    cone = build_cone_contact_geometry(build_track(t), PointRailGeometry.from_file(t.point_geometry_path),
                                       resolve_vehicle("crh2"))
    back = table_cache.decode(table_cache.encode(cone))
    assert type(back) is type(cone) and back.labels == cone.labels
    _arrays_equal(cone.arrays, back.arrays)
    for f in ("grid_x_m", "y_line_m", "lowering_m"):
        for rail, a in getattr(cone, f).items():
            assert np.array_equal(a, getattr(back, f)[rail]) and a.dtype == getattr(back, f)[rail].dtype
    assert back.conicity == cone.conicity and back.tape_half_m == cone.tape_half_m
    import io
    buf = io.BytesIO()
    tree = json.dumps({"type": "Popen", "fields": {"args": {"value": "true"}}}).encode()
    np.savez(buf, __tree__=np.frombuffer(tree, dtype=np.uint8))
    with pytest.raises(ValueError, match="unknown type"):
        table_cache.decode(buf.getvalue())


def test_the_point_rails_section_grid_round_trips(tmp_path, monkeypatch):
    """Stored and loaded (in place of a process's own computation): the same
    coefficients, so sections_along gives the very values of the computed grid; the
    entry sits in the cache's section-grids directory."""
    from highfidelity.geometry import point_rail

    geom = point_rail.PointRailGeometry.from_file(Turnout.default().point_geometry_path)
    x = np.linspace(0.0, 8.0, 333)
    computed = geom.sections_along(x)
    monkeypatch.setenv(table_cache.ENV_DIR, str(tmp_path))
    table_cache.store_section_grid(geom)
    assert list((tmp_path / "section-grids").glob("*.npz"))
    monkeypatch.setattr(point_rail, "_GRIDS", {})
    fresh = point_rail.PointRailGeometry.from_file(Turnout.default().point_geometry_path)
    assert not fresh.has_grid()
    assert table_cache.load_section_grid(fresh) and fresh.has_grid()
    loaded = fresh.sections_along(x)
    for f in computed:
        assert np.array_equal(computed[f], loaded[f]), f
    monkeypatch.setenv(table_cache.ENV_DIR, "off")
    monkeypatch.setattr(point_rail, "_GRIDS", {})
    assert not table_cache.load_section_grid(fresh)
