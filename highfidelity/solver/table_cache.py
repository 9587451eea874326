"""The contact tables on disk: a solver built in a fresh process loads its wheel–rail
contact tables instead of building them again (and, the same way, the point rail's
section grid and the 20 Hz wheel-load filter's design: :func:`load_section_grid`,
:func:`load_filter_design`, in the ``section-grids`` and ``filter-designs`` directories
beside ``contact-tables``).

Building the tables of one vehicle on one turnout (:func:`highfidelity.contact.tables.
build_contact_geometry`: the real wheel profile against every rail's head at every x and
lateral offset) takes ≈ 17 s on the project's 2-core machine, against ≈ 1 s for the
passage itself; every fresh process paid it — ``frog simulate``, each Dask worker of
``frog generate`` / ``validate`` / ``adapt`` / ``study run``.  The solver keeps the tables
it built in a per-process memo (``highfidelity.solver.runner._CONTACT_TABLES``, keyed by
the track's and the wheel's inputs and the contact model), a :class:`DiskTables`: it also
looks on disk before a build and writes what was built, for every solver of every process.

**What an entry is keyed by** (:func:`entry_key`): what the build reads of the track
(:class:`TrackInputs`: the contact rails' nodes and DOFs, the rail steel's Young's modulus
and the point-rail geometry file by its content — not the pads' or fasteners' stiffness
and damping, which the tables do not depend on) and of the vehicle (:class:`WheelInputs`:
its wheel — profile, radius, tape circles, the wheel steel — not its masses, suspension
or speed), the contact model, the SHA-256 of the solver sources' bytes
(:data:`highfidelity.SOLVER_SOURCES`: the table code and its data files; stricter than
the source digest, which skips comments, and computed in milliseconds) and the numeric
libraries' versions.  A change to any of them is another key: an entry is never reused
for tables it is not, and old entries are left to the size limit.

**Exactness.**  An entry is the :class:`~highfidelity.contact.tables.ContactGeometry` (or
the cone model's) as one ``.npz`` (``allow_pickle=False``: every array with its dtype and
shape, and the structure — which class holds which field — as JSON in a byte array; the
classes rebuilt only from the fixed list :data:`_TYPES`, nothing is unpickled) behind the
SHA-256 of its bytes: a load returns the very arrays the build returned (tests/highfidelity/test_table_cache.py runs a passage on built and on
loaded tables and compares every array bit for bit); a file whose digest does not match
(a truncated or damaged file) is removed and the tables are built.  Files are written to a
temporary name and renamed, so two workers that build the same tables at once both write
a whole file and neither reads a partial one.

**Where.**  ``$FROG_CACHE_DIR/contact-tables`` (default ``$XDG_CACHE_HOME/frog-fatigue``,
else ``~/.cache/frog-fatigue``); ``FROG_CACHE_DIR=off`` turns the disk off (the memo stays).
At most :data:`MAX_ENTRIES` files (≈ 11 MB each) are kept, the least recently used removed.
A directory that cannot be written is told once (a warning) and the solver goes on
building: the cache never fails a passage.

Not in :data:`highfidelity.SOLVER_SOURCES`: the cache decides no number (an entry is the
build's own result, keyed by the digest of the sources that do).

May import: the contact and vehicle layers, the core (the runner imports this module).
"""
from __future__ import annotations

import functools
import hashlib
import json
import logging
import dataclasses
import io
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["ENV_DIR", "MAX_ENTRIES", "DiskTables", "TrackInputs", "WheelInputs", "cache_dir",
           "decode", "encode", "entry_key", "load", "store", "load_section_grid",
           "store_section_grid", "load_filter_design", "store_filter_design"]

log = logging.getLogger(__name__)

#: Environment variable naming the cache's root directory (``off``: no disk cache).
ENV_DIR = "FROG_CACHE_DIR"
#: Files kept in the cache directory (least recently used removed beyond it).
MAX_ENTRIES = 16
#: Layout of an entry file: 32 bytes SHA-256 of the payload, then the payload (an .npz).
CACHE_FORMAT = "frog-fatigue/contact-tables/1"
#: Layout of a section-grid entry (the point rail's sections along x,
#: :meth:`highfidelity.geometry.point_rail.PointRailGeometry.grid_arrays`).
GRID_FORMAT = "frog-fatigue/section-grid/1"
_DIGEST_BYTES = 32
_warned: set[str] = set()


def cache_dir(subdir: str = "contact-tables") -> Path | None:
    """The directory entries live in (``subdir`` of the cache's root: ``contact-tables``,
    ``section-grids`` or ``filter-designs``), or None when the disk cache is off."""
    root = os.environ.get(ENV_DIR)
    if root is not None and root.strip().lower() in ("", "off", "0", "none", "false"):
        return None
    if root is None:
        xdg = os.environ.get("XDG_CACHE_HOME")
        root = str(Path(xdg) / "frog-fatigue") if xdg else str(Path.home() / ".cache" / "frog-fatigue")
    return Path(root).expanduser() / subdir


def _file_sha256(path) -> str | None:
    if path is None:
        return None
    from ..checksums import sha256_file

    return sha256_file(path)


@functools.lru_cache(maxsize=1)
def _process_versions() -> dict[str, str]:
    """The solver sources' bytes and the library versions (once per process: they cannot
    change under a running process)."""
    import numba
    import numpy
    import scipy

    from .. import solver_sources_bytes_digest

    # the raw bytes, not solver_source_digest()'s syntax trees: stricter — a comment
    # edited is a new entry, built once
    return {"solver_sources_sha256": solver_sources_bytes_digest(),
            "python": ".".join(map(str, sys.version_info[:2])),
            "numpy": numpy.__version__, "scipy": scipy.__version__, "numba": numba.__version__}


@dataclasses.dataclass(frozen=True)
class TrackInputs:
    """What the contact tables' build reads of a track — the track's part of an entry's
    key and of the solver's memo key.

    :func:`highfidelity.contact.tables.build_contact_geometry` and the cone model's build
    read of the track only the contact rails' nodes and DOFs
    (:func:`highfidelity.contact.arrays.rail_node_arrays`: the nodes' x, which also bound
    the tables' x grids, and the DOFs the contact forces go to) and the rail steel's
    Young's modulus (the Hertz modulus); the rail heads come from the point-rail geometry
    file (by content; None: the packaged one, which the solver sources' bytes cover).
    Every other turnout value — the pads', fasteners', blocks' and bolts' stiffness and
    damping, the steel's density and Poisson ratio, the rails' lateral positions — is not
    read, so turnouts that differ only there share their tables (a study of softer rail
    pads builds none).  tests/highfidelity/test_table_cache.py builds the tables on a
    stand-in track that has nothing but these inputs and compares them bit for bit with
    the real track's."""

    rail_nodes_sha256: str
    youngs_modulus_pa: float
    point_geometry_sha256: str | None

    @classmethod
    def of(cls, track) -> "TrackInputs":
        import numpy as np

        from ..contact.arrays import rail_node_arrays

        h = hashlib.sha256()
        for name, a in sorted(rail_node_arrays(track).items()):
            a = np.ascontiguousarray(a)
            h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
            h.update(a.tobytes())
        t = track.turnout
        return cls(h.hexdigest(), float(t.youngs_modulus_pa), _file_sha256(t.point_geometry_path))


@dataclasses.dataclass(frozen=True)
class WheelInputs:
    """What the contact tables' build reads of a vehicle — the vehicle's part of an
    entry's key and of the solver's memo key: its wheel (the profile — a packaged one or
    ``cone`` by name, a CSV file by its content —, the cone's conicity, the tape circles'
    half spacing, the rolling radius, the wheel steel's modulus and Poisson ratio).
    Nothing else of the vehicle (masses, suspension, speed, the other inputs) enters the
    tables, so vehicles with the same wheels share them (the empty and the loaded C70,
    a fleet's wagons of other loads).  Checked like :class:`TrackInputs`, on a stand-in
    vehicle that has nothing but these values."""

    wheel_profile: str
    wheel_conicity: float | None
    tape_circle_half_spacing_m: float
    wheel_radius_m: float
    wheel_young_modulus_pa: float
    wheel_poisson: float

    @classmethod
    def of(cls, vehicle) -> "WheelInputs":
        from ..geometry.profiles import WHEEL_PROFILES

        profile = vehicle.wheel_profile
        if profile not in WHEEL_PROFILES and profile != "cone":  # a CSV file: by content
            profile = "sha256:" + _file_sha256(profile)
        c = vehicle.wheel_conicity
        return cls(profile, None if c is None else float(c),
                   float(vehicle.tape_circle_half_spacing_m), float(vehicle.wheel_radius_m),
                   float(vehicle.wheel_young_modulus_pa), float(vehicle.wheel_poisson))


def entry_key(track: TrackInputs, wheel: WheelInputs, model: str) -> dict[str, Any]:
    """What an entry is the tables of (see the module notes): a JSON-able dict of the
    track's and the wheel's inputs (:class:`TrackInputs`, :class:`WheelInputs`), the
    contact model and the process's sources and versions."""
    return {"format": CACHE_FORMAT, "model": model, "track": dataclasses.asdict(track),
            "wheel": dataclasses.asdict(wheel), **_process_versions()}


def _entry_name(key: dict[str, Any]) -> str:
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32] + ".npz"


def _warn_once(what: str, exc: BaseException) -> None:
    if what not in _warned:
        _warned.add(what)
        log.warning("contact-table cache: %s (%s: %s); the tables are built instead",
                    what, type(exc).__name__, exc)


def load(directory: Path, key: dict[str, Any]):
    """The tables stored under ``key`` in ``directory``, or None (absent or damaged)."""
    path = directory / _entry_name(key)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        _warn_once(f"cannot read {path}", exc)
        return None
    digest, payload = data[:_DIGEST_BYTES], data[_DIGEST_BYTES:]
    if hashlib.sha256(payload).digest() != digest:
        log.warning("contact-table cache: %s is damaged (digest mismatch); removed, building", path)
        path.unlink(missing_ok=True)
        return None
    try:
        entry = decode(payload)
    except (ValueError, KeyError, TypeError, OSError) as exc:  # a format this code cannot read
        _warn_once(f"cannot read {path}", exc)
        return None
    if entry.get("key") != key:  # another key under the same name: not these tables
        return None
    try:
        os.utime(path)  # least recently used is removed first
    except OSError:
        pass
    return entry["tables"]


def store(directory: Path, key: dict[str, Any], tables) -> Path | None:
    """Write ``tables`` under ``key`` (atomically); the path, or None where it failed."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        payload = encode({"key": key, "tables": tables})
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(hashlib.sha256(payload).digest())
                f.write(payload)
            path = directory / _entry_name(key)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        _warn_once(f"cannot write to {directory}", exc)
        return None
    _prune(directory)
    return path


def _prune(directory: Path) -> None:
    files = []
    for p in directory.glob("*.npz"):
        try:
            files.append((p.stat().st_mtime, p))
        except OSError:
            pass
    files.sort(reverse=True)
    for _, p in files[MAX_ENTRIES:]:
        p.unlink(missing_ok=True)


def _types() -> dict[str, type]:
    from ..contact.arrays import ContactArrays
    from ..contact.cone import ConeContactGeometry
    from ..contact.tables import ContactGeometry, RailTables
    from ..geometry.profiles import WheelProfile

    return {c.__name__: c for c in (ContactArrays, ConeContactGeometry, ContactGeometry,
                                    RailTables, WheelProfile)}


#: The classes an entry may hold (rebuilt by name from their fields; nothing else is).
_TYPES = ("ContactArrays", "ConeContactGeometry", "ContactGeometry", "RailTables", "WheelProfile")


def encode(obj) -> bytes:
    """``obj`` (the classes of :data:`_TYPES`, dicts with string keys, lists, tuples, NumPy
    arrays and scalars, Python numbers, strings, None) as one ``.npz``'s bytes."""
    import numpy as np

    arrays: dict[str, Any] = {}

    def put(a) -> dict:
        name = f"a{len(arrays)}"
        if a.dtype.hasobject:
            raise TypeError("an object array cannot be stored")
        arrays[name] = a
        return {"array": name}

    def enc(x):
        if isinstance(x, np.ndarray):
            return put(x)
        if isinstance(x, np.generic):
            return {"scalar": put(np.asarray(x))["array"]}
        if type(x).__name__ in _TYPES:
            names = x._fields if isinstance(x, tuple) else [f.name for f in dataclasses.fields(x)]
            return {"type": type(x).__name__, "fields": {n: enc(getattr(x, n)) for n in names}}
        if isinstance(x, dict):
            if not all(isinstance(k, str) for k in x):
                raise TypeError("only string keys can be stored")
            return {"dict": {k: enc(v) for k, v in x.items()}}
        if isinstance(x, (list, tuple)):
            return {"tuple" if isinstance(x, tuple) else "list": [enc(v) for v in x]}
        if x is None or isinstance(x, (bool, int, float, str)):
            return {"value": x}
        raise TypeError(f"cannot store a {type(x).__name__}")

    tree = json.dumps(enc(obj), allow_nan=True).encode()
    tmp_buffer = io.BytesIO()  # in memory: store() writes it to a temporary file, then renames
    np.savez(tmp_buffer, __tree__=np.frombuffer(tree, dtype=np.uint8), **arrays)
    return tmp_buffer.getvalue()


def decode(payload: bytes):
    """What :func:`encode` stored (``allow_pickle=False``; classes only from :data:`_TYPES`)."""
    import numpy as np

    types = _types()
    with np.load(io.BytesIO(payload), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    tree = json.loads(arrays.pop("__tree__").tobytes().decode())

    def dec(n):
        if "array" in n:
            return arrays[n["array"]]
        if "scalar" in n:
            return arrays[n["scalar"]][()]
        if "type" in n:
            if n["type"] not in _TYPES:
                raise ValueError(f"unknown type {n['type']!r}")
            return types[n["type"]](**{k: dec(v) for k, v in n["fields"].items()})
        if "dict" in n:
            return {k: dec(v) for k, v in n["dict"].items()}
        if "tuple" in n:
            return tuple(dec(v) for v in n["tuple"])
        if "list" in n:
            return [dec(v) for v in n["list"]]
        return n["value"]

    return dec(tree)


def _load_from(subdir: str, key: dict[str, Any]):
    """The entry stored under ``key`` in the cache's ``subdir``, or None (absent, damaged
    or the disk cache off)."""
    d = cache_dir(subdir)
    return None if d is None else load(d, key)


def _store_to(subdir: str, key: dict[str, Any], obj) -> None:
    d = cache_dir(subdir)
    if d is not None:
        store(d, key, obj)


def load_section_grid(geometry) -> bool:
    """Give ``geometry`` (a :class:`~highfidelity.geometry.point_rail.PointRailGeometry`)
    its section grid from the disk cache where this process has none yet; True where it
    has one now.  The grid (the exact sections of ≈ 160 polygon clips, ≈ 1.1 s per
    process) is keyed by the geometry's values, the solver sources' bytes and the
    libraries' versions, as the tables are."""
    if geometry.has_grid():
        return True
    arrays = _load_from("section-grids", _grid_entry_key(geometry))
    if arrays is None:
        return False
    geometry.adopt_grid_arrays(arrays)
    return True


def store_section_grid(geometry) -> None:
    """Write ``geometry``'s section grid (computing it if needed) to the disk cache."""
    _store_to("section-grids", _grid_entry_key(geometry), geometry.grid_arrays())


#: Layout of a filter-design entry (:func:`highfidelity.solver.passage._filter_design`).
FILTER_FORMAT = "frog-fatigue/wheel-load-filter/1"


def load_filter_design(fs: float):
    """The 20 Hz wheel-load filter's (sos, zi) at the sampling rate ``fs`` from the disk
    cache, or None (then the caller designs it with scipy and stores it)."""
    return _load_from("filter-designs", _filter_key(fs))


def store_filter_design(fs: float, design) -> None:
    _store_to("filter-designs", _filter_key(fs), tuple(design))


def _filter_key(fs: float) -> dict[str, Any]:
    return {"format": FILTER_FORMAT, "fs": repr(float(fs)), **_process_versions()}


def _grid_entry_key(geometry) -> dict[str, Any]:
    return {"format": GRID_FORMAT, "grid": geometry.grid_key(), **_process_versions()}


class DiskTables(dict):
    """The solver's per-process memo of contact tables (``(TrackInputs, WheelInputs,
    model)`` → tables), backed by the cache directory: a key not in memory is looked for
    on disk (``in``), and tables put in are also written there.  The memo's own eviction
    (``pop``) is the solver's and leaves the disk alone."""

    def __init__(self, *args, directory: Path | None = None):
        super().__init__(*args)
        self.directory = directory

    def _dir(self) -> Path | None:
        return self.directory if self.directory is not None else cache_dir()

    def __contains__(self, key) -> bool:
        if dict.__contains__(self, key):
            return True
        d = self._dir()
        if d is None:
            return False
        t0 = time.perf_counter()
        tables = load(d, entry_key(*key))
        if tables is None:
            return False
        dict.__setitem__(self, key, tables)
        log.info("contact tables of the %s wheel (%s) loaded from %s in %.2f s",
                 key[1].wheel_profile, key[2], d, time.perf_counter() - t0)
        return True

    def __setitem__(self, key, tables) -> None:
        dict.__setitem__(self, key, tables)
        d = self._dir()
        if d is not None:
            store(d, entry_key(*key), tables)

