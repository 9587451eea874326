"""Numba's on-disk kernel cache kept consistent across source files.

Numba keys a cached kernel by the source file it is defined in only (its content
stamp), yet the machine code it stores includes every kernel it calls, from whatever
file.  Change a callee's file alone — ``git pull`` in an editable install, an edit while
developing — and the callers in the other files load their old code, the old callee
included, without a word: the solver's time loop (:mod:`.solver.integrator`) would run
yesterday's :mod:`.solver.track_kernels` on today's arrays (seen in issue 21's work: 41
regression arrays changed until the cache was cleared).

:func:`clear_stale` guards a package.  Its key is the SHA-256 of the package's kernel
files and of every project file they import, transitively (a kernel compiles the
constants it reads from another file in, too), kept next to numba's cache files of each
source directory (``frog-kernels-<package>.sha256``); where it differs, that package's
cache files in that directory are removed before any kernel loads, so they compile
again (≈ 40 s for the solver's).  A quick check comes first: a key of every source
file's path, modification time and size beside the package's top-level cache
(``frog-kernels-<package>.stat``, ≈ 5 ms); only when it differs are the contents hashed
(a file touched but unchanged keeps the cache).  Every kernel module calls
:func:`guard` with its own ``__file__`` after its imports (a kernel loads its cache when
first called, after its module's import), once per process and package.  Numba's own
choice of cache directory is followed (``NUMBA_CACHE_DIR``, ``__pycache__`` next to the
source, the user-wide cache) through its locator classes; a numba whose internals differ
gets no guard, only a debug log line.

May import: the standard library, numba.
"""
from __future__ import annotations

import hashlib
import logging
import os
import re
from pathlib import Path

__all__ = ["guard", "clear_stale", "kernel_files", "STAMP_PREFIX"]

log = logging.getLogger(__name__)

STAMP_PREFIX = "frog-kernels-"

_KERNEL = re.compile(rb"^\s*@(?:numba\.)?(?:njit|jit|vectorize|guvectorize)\b", re.M)


def kernel_files(package_dir: Path) -> list[Path]:
    """The package's source files that define numba kernels, in path order."""
    return sorted(p for p in Path(package_dir).rglob("*.py")
                  if "__pycache__" not in p.parts and _KERNEL.search(p.read_bytes()))


def _module_file(name: str, roots: list[Path]) -> Path | None:
    parts = name.split(".")
    for r in roots:
        if parts[0] != r.name:
            continue
        base = r.parent.joinpath(*parts)
        for p in (base.with_suffix(".py"), base / "__init__.py"):
            if p.is_file():
                return p
    return None


_IMPORT = re.compile(rb"^[ \t]*import[ \t]+([\w.]+(?:[ \t]*,[ \t]*[\w.]+)*)", re.M)
_FROM = re.compile(rb"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#]*)", re.M)


def _imported_files(path: Path, roots: list[Path]) -> set[Path]:
    """The files of ``roots``' packages that ``path`` imports, at any indentation
    (``from a import b`` counts a and, where b is a module, a.b).  A scan of the import
    statements, not a parse: ≈ 30× faster, and a match in a docstring only adds a file."""
    root = next(r for r in roots if r in path.parents)
    package = list(path.relative_to(root.parent).parts[:-1])  # the module's package
    text = path.read_bytes()
    names = [n.strip().split()[0] for m in _IMPORT.finditer(text)
             for n in m.group(1).decode().split(",") if n.strip()]
    for m in _FROM.finditer(text):
        level, module = len(m.group(1)), m.group(2).decode()
        base = package[:len(package) - level + 1] if level else []
        mod = ".".join(base + ([module] if module else []))
        names.append(mod)
        for n in m.group(3).decode().strip("()").replace("\\", " ").split(","):
            if n.strip():
                names.append(f"{mod}.{n.strip().split()[0]}")
    return {f for f in (_module_file(n, roots) for n in names if n) if f is not None}


def _sources_digest(package_dir: Path, roots: list[Path]) -> str:
    """SHA-256 over the package's kernel files and every project file they import,
    transitively (a kernel compiles the globals it reads, constants of another file
    included, into its cache entry)."""
    todo = list(kernel_files(package_dir))
    seen: set[Path] = set()
    while todo:
        f = todo.pop()
        if f not in seen:
            seen.add(f)
            todo += sorted(_imported_files(f, roots) - seen)
    h = hashlib.sha256()
    for p in sorted(seen):
        root = next(r for r in roots if r in p.parents)
        h.update(p.relative_to(root.parent).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def _cache_dir(py_file: Path) -> Path | None:
    """The directory numba caches ``py_file``'s kernels in: numba's own choice (its
    locators, in its order, ``NUMBA_CACHE_LOCATOR_CLASSES`` included) for a function
    defined in that file."""
    import types

    from numba.core import caching

    def probe():
        pass

    func = types.FunctionType(probe.__code__.replace(co_filename=str(py_file)), {})
    try:
        impl = caching.CompileResultCacheImpl(func)
    except RuntimeError:  # no locator: numba does not cache this file's kernels
        return None
    return Path(impl.locator.get_cache_path())


def _stat_key(roots: list[Path]) -> str:
    """SHA-256 over every source file of ``roots``: its path, modification time and size
    (a file touched or changed gives a new key, then the contents decide)."""
    h = hashlib.sha256()
    for r in roots:
        for p in sorted(r.rglob("*.py")):
            if "__pycache__" not in p.parts:
                st = p.stat()
                h.update(f"{p.relative_to(r.parent).as_posix()}\0{st.st_mtime_ns}\0{st.st_size}\n"
                         .encode())
    return h.hexdigest()


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")  # processes at once
    tmp.write_text(text + "\n")
    tmp.replace(path)


def clear_stale(package_dir: Path | str, depends_on: tuple = ()) -> list[Path]:
    """Remove the package's numba cache files wherever its kernel sources, or those of
    the packages in ``depends_on`` (directories), changed since they were cached; returns
    the files removed.  Never raises: a failure is logged and the caches are left.

    Quick when nothing changed (≈ 5 ms): a stamp beside the package's top-level cache holds
    a key of every source file's path, time and size; only when that differs are the
    kernel sources' contents hashed and compared with each cache directory's stamp."""
    package_dir = Path(package_dir)
    removed: list[Path] = []
    try:
        roots = [package_dir, *map(Path, depends_on)]
        # the quick check: no source file of the packages touched since the last check
        anchor = min(package_dir.glob("*.py"), default=None)
        top = _cache_dir(anchor) if anchor is not None else None
        quick = top / f"{STAMP_PREFIX}{package_dir.name}.stat" if top is not None else None
        key = _stat_key(roots)
        if quick is not None and quick.is_file() and quick.read_text().strip() == key:
            return removed
        files = kernel_files(package_dir)
        digest = _sources_digest(package_dir, roots)
        by_dir: dict[Path, list[Path]] = {}
        dir_of: dict[Path, Path | None] = {}  # numba's cache directory per source directory
        for f in files:
            if f.parent not in dir_of:
                dir_of[f.parent] = _cache_dir(f)
            d = dir_of[f.parent]
            if d is not None:
                by_dir.setdefault(d, []).append(f)
        for d, sources in by_dir.items():
            stamp = d / f"{STAMP_PREFIX}{package_dir.name}.sha256"
            if stamp.is_file() and stamp.read_text().strip() == digest:
                continue
            for f in sources:  # numba's names: <module>.<qualname>-<line>.pyXY.nb[ic]
                for c in list(d.glob(f"{f.stem}.*.nbi")) + list(d.glob(f"{f.stem}.*.nbc")):
                    c.unlink(missing_ok=True)
                    removed.append(c)
            _write(stamp, digest)
        if quick is not None:
            _write(quick, key)
    except Exception as exc:  # noqa: BLE001 - a guard: the caches as they are
        log.debug("kernel cache guard for %s skipped: %s", package_dir, exc)
    if removed:
        log.info("numba cache: %d stale files of %s removed (a kernel source changed)",
                 len(removed), package_dir.name)
    return removed


_GUARDED: dict[Path, list[Path]] = {}


def guard(module_file: str, depends_on: tuple[str, ...] = ()) -> list[Path]:
    """:func:`clear_stale` for the top-level package holding ``module_file`` (a kernel
    module's ``__file__``) and the packages named in ``depends_on`` (found without
    importing them), once per process; returns the files removed by the first call."""
    package_dir = Path(module_file).resolve().parent
    while (package_dir.parent / "__init__.py").is_file():
        package_dir = package_dir.parent
    if package_dir not in _GUARDED:
        import importlib.util

        deps = []
        for name in depends_on:
            spec = importlib.util.find_spec(name)
            deps += [Path(p) for p in (spec.submodule_search_locations or [])] if spec else []
        _GUARDED[package_dir] = clear_stale(package_dir, tuple(deps))
    return _GUARDED[package_dir]
