"""Solvers with the same numbers: which source digests are proven to give bit-identical
passages (``data/solver_lineage.toml``), so that a change that moves solver code without
changing a number does not orphan the data made before it.

Every dataset, run, model, validation and study stage records
:func:`highfidelity.solver_source_digest` of the solver that made it, and data of another
solver is refused where it would be mixed with this one's, a study's stage made by another
solver is stale.  A refactor of a solver source (a module split, a faster kernel with the
same operations in the same order) changes that digest and would orphan every such
artifact — the shipped ones (which :mod:`highfidelity.digest` can restamp) and a user's own
studies, which no tool of ours can reach.  Instead, the change records its proof here:

    python -m highfidelity.digest --same-numbers-as OLD_DIGEST --bit-identical \\
        --evidence "tools/passage_regression.py compare …: all arrays of the five passages equal"

adds ``this solver's digest → OLD_DIGEST`` to the lineage file (refused where it would
form a cycle or the entry is there).  :func:`numbers_digest` follows the entries to the
earliest solver with the same numbers; every comparison and every study key uses it
(:func:`same_numbers`), while every artifact goes on recording the digest of the solver
that actually made it.  A change of a number is never recorded here: it is a new solver,
and its data are made anew.

The lineage file is not one of :data:`highfidelity.SOLVER_SOURCES` (an entry names the
digest of the sources it is added to).  Imports only :mod:`highfidelity.params` and the
standard library.
"""
from __future__ import annotations

import functools
import tomllib
from importlib import resources
from pathlib import Path

from .params import ParameterError

__all__ = ["LINEAGE_FILE", "lineage", "numbers_digest", "current_numbers_digest", "same_numbers",
           "records_agree", "add_entry"]

#: The lineage file, in the package's data.
LINEAGE_FILE = "data/solver_lineage.toml"
_HEX = set("0123456789abcdef")


def _path() -> Path:
    return Path(str(resources.files(__package__).joinpath(LINEAGE_FILE)))


def _is_digest(s) -> bool:
    return isinstance(s, str) and len(s) == 64 and set(s) <= _HEX


def _read(text: str, where: str) -> dict[str, str]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where}: not valid TOML ({exc})") from None
    out: dict[str, str] = {}
    for i, e in enumerate(data.get("same_numbers", [])):
        new, old = e.get("digest"), e.get("as")
        if not (_is_digest(new) and _is_digest(old)) or new == old or not e.get("evidence"):
            raise ParameterError(f"{where}: same_numbers[{i}] needs digest and as (two different "
                                 "64-hex-digit SHA-256) and evidence")
        if new in out:
            raise ParameterError(f"{where}: same_numbers[{i}]: digest {new[:12]}… listed twice")
        out[new] = old
    for start in out:  # no cycles: every chain ends
        seen, d = {start}, out[start]
        while d in out:
            if d in seen:
                raise ParameterError(f"{where}: the entries of {start[:12]}… form a cycle")
            seen.add(d)
            d = out[d]
    return out


@functools.lru_cache(maxsize=1)
def lineage() -> dict[str, str]:
    """``digest → an earlier digest with bit-identical passages`` (read once per process)."""
    p = _path()
    return _read(p.read_text(), str(p)) if p.is_file() else {}


def numbers_digest(digest: str | None) -> str | None:
    """The earliest solver digest whose passages ``digest``'s solver reproduces bit for bit
    (``digest`` itself when the lineage names none; None stays None)."""
    table = lineage()
    d = digest
    while d in table:
        d = table[d]
    return d


def current_numbers_digest() -> str:
    """:func:`numbers_digest` of this solver."""
    from . import solver_source_digest

    return numbers_digest(solver_source_digest())


def same_numbers(a: str | None, b: str | None) -> bool:
    """Whether solvers of digests ``a`` and ``b`` give the same passages (equal digests, or
    both lead to the same earlier one)."""
    return a == b or (a is not None and b is not None and numbers_digest(a) == numbers_digest(b))


def records_agree(key: str, a, b) -> bool:
    """Whether two artifacts' recorded values of ``key`` agree: the solver digest
    (``solver_source_sha256``) by :func:`same_numbers`, any other value as canonical JSON
    (what a resumed run, merged runs and a train/test pair must share)."""
    import json

    from .checksums import SOLVER_DIGEST_KEY

    if key == SOLVER_DIGEST_KEY:
        return same_numbers(a, b)
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def add_entry(old: str, evidence: str, *, new: str | None = None) -> str:
    """Record ``new`` (default: this solver's digest) as giving ``old``'s numbers; returns
    the line written.  Only for a change shown to leave every passage bit-identical (the
    caller confirms it: ``--bit-identical``)."""
    from . import solver_source_digest
    from .params import atomic_write_text

    new = solver_source_digest() if new is None else new
    if not _is_digest(old):
        raise ParameterError("--same-numbers-as: expected a 64-hex-digit SHA-256 solver digest")
    if not evidence or not evidence.strip():
        raise ParameterError("--evidence: say what showed the passages bit-identical")
    if new == old:
        raise ParameterError(f"--same-numbers-as: {old[:12]}… is this solver's own digest")
    p = _path()
    text = p.read_text() if p.is_file() else ""
    current = _read(text, str(p))
    if new in current:
        raise ParameterError(f"{p}: this solver ({new[:12]}…) already has an entry "
                             f"(as {current[new][:12]}…)")
    entry = (f'\n[[same_numbers]]\ndigest = "{new}"\nas = "{old}"\n'
             f'evidence = {_toml_string(evidence.strip())}\n')
    _read(text + entry, str(p))  # refuses a cycle before anything is written
    atomic_write_text(p, text + entry)
    lineage.cache_clear()
    return f"{p.name}: {new[:12]}… gives the numbers of {old[:12]}…"


def _toml_string(s: str) -> str:
    import json

    return json.dumps(s, ensure_ascii=False)  # a JSON string is a TOML basic string
