"""The numba cache guard (highfidelity/kernel_cache.py).

The reference is numba's own behaviour, shown on a two-file package in a fresh cache: a
kernel that calls a kernel of another file keeps the callee's old code from the cache
when only the callee's file changes (the hazard); with the guard the change is seen, and
an unchanged package keeps its cache.  And every kernel module of the project's packages
calls the guard before its kernels."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from highfidelity.kernel_cache import STAMP_PREFIX, kernel_files

ROOT = Path(__file__).resolve().parents[2]

CALLER = '''
import os
if os.environ.get("KPKG_GUARD"):
    from highfidelity.kernel_cache import guard
    print("removed", len(guard(__file__)))
from numba import njit
from .callee import g


@njit(cache=True)
def f():
    return g() + 0
'''

CALLEE = '''
from numba import njit


@njit(cache=True)
def g():
    return {value}
'''


def _run(tmp: Path, guarded: bool) -> list[str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp / "nbcache"),
           "PYTHONPATH": os.pathsep.join([str(tmp), str(ROOT)])}
    env.pop("KPKG_GUARD", None)
    if guarded:
        env["KPKG_GUARD"] = "1"
    out = subprocess.run([sys.executable, "-c", "from kpkg.caller import f; print('f', f())"],
                         env=env, capture_output=True, text=True, check=True, timeout=300)
    return out.stdout.split()


def _write(tmp: Path, value: int) -> None:
    pkg = tmp / "kpkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "callee.py").write_text(CALLEE.format(value=value))


def test_guard_recompiles_a_caller_whose_callee_file_changed(tmp_path):
    """Callee 1 → 2 with the caller's file unchanged: numba alone answers 1 (stale), the
    guard removes the stale entries and the answer is 2; run again, nothing removed (the
    quick check of the files' times and sizes); the callee touched, its contents the
    same, nothing removed either."""
    _write(tmp_path, 1)
    assert _run(tmp_path, guarded=False)[-1] == "1"
    _write(tmp_path, 2)  # the callee's file only changes
    stale = _run(tmp_path, guarded=False)[-1]
    if stale != "1":
        pytest.skip("this numba invalidates a caller's cache when a callee's file changes")
    out = _run(tmp_path, guarded=True)
    assert out[-1] == "2"
    assert out[0] == "removed" and int(out[1]) > 0
    assert list((tmp_path / "nbcache").rglob(f"{STAMP_PREFIX}kpkg.sha256"))
    again = _run(tmp_path, guarded=True)
    assert again[-1] == "2" and again[1] == "0"  # current stamp: the cache is kept
    callee = tmp_path / "kpkg" / "callee.py"
    st = callee.stat()
    os.utime(callee, ns=(st.st_atime_ns, st.st_mtime_ns + 5_000_000_000))  # touched only
    touched = _run(tmp_path, guarded=True)
    assert touched[-1] == "2" and touched[1] == "0"  # the contents decide: cache kept


@pytest.mark.parametrize("package", ["highfidelity", "reliability", "benchmarks"])
def test_every_kernel_module_calls_the_guard(package):
    """A kernel module without the guard could load a stale callee (the test above);
    benchmarks/solver_phases.py's cached kernels compile the solver's in."""
    files = kernel_files(ROOT / package)
    assert files, "no kernel module found: the detection is broken"
    missing = [str(f.relative_to(ROOT)) for f in files
               if "kernel_cache import guard" not in f.read_text()
               or "guard(__file__" not in f.read_text()]
    assert not missing, f"kernel modules without the cache guard: {missing}"
