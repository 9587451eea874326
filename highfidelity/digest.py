"""``python -m highfidelity.digest``: add the content digest to, or restamp the solver digest
of, a dataset or model on disk (the digests themselves: :mod:`highfidelity.checksums`).

``manifest.json`` (a dataset) and ``model.json`` (a surrogate) already carry the SHA-256
of their data files (the Parquet tables; the safetensors weights), and the loaders check
those.  The metadata itself — a scaler's mean, a section position, the training ranges —
was covered by nothing: an in-range edit went unnoticed.  Each of them now carries
``content_sha256``: the SHA-256 of its own canonical JSON (sorted keys, no whitespace,
without the digest key).  Since that JSON holds the data files' checksums, the digest
covers the metadata *and* the data; the loaders refuse a mismatch, and a metadata file
without the key, with a one-line error.

The writers (:func:`highfidelity.runs.dataset.write_dataset`, behind ``frog generate``, and
:func:`surrogate.model_io.save_model`, behind ``train-surrogate``) add it, so every
dataset and model they write has it.  A dataset or model written before the digest
existed is upgraded once, in place, by

    python -m highfidelity.digest DIR [DIR ...]

which first verifies the data files against the checksums the metadata holds and then
adds the digest (the data files are not touched; a directory whose digest is present but
wrong is refused, not re-signed).

**Restamping the solver digest.**  Every dataset, run and model also records
``solver_source_sha256``, :func:`highfidelity.solver_source_digest` of the solver that made
it.  A change that moves solver code without changing a number (a module renamed or split,
a package restructured) changes that digest, and the shipped data would then name a solver
that no longer exists.  After checking that the passages are bit-identical before and after
the change (``tools/passage_regression.py``, README "Provenance"), the recorded digest is
rewritten, in place, by

    python -m highfidelity.digest --restamp --from OLD_DIGEST --bit-identical DIR [DIR ...]

It rewrites ``solver_source_sha256`` in a dataset's ``manifest.json`` and ``run.json`` and in
every dataset entry of a model's ``model.json`` (``datasets.train``/``datasets.test``), then
recomputes their ``content_sha256``.  It refuses unless ``--bit-identical`` confirms the
regression check, refuses any file whose recorded digest is neither ``OLD_DIGEST`` nor the
current one, and first verifies every data file and metadata digest as :func:`upgrade` does
(the data files are never touched).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from .params import ParameterError, atomic_write_text

__all__ = ["DIGEST_KEY", "SOLVER_DIGEST_KEY", "content_digest", "with_digest", "check_digest", "upgrade",
           "restamp", "main"]

from .checksums import (DIGEST_KEY, SOLVER_DIGEST_KEY, UPGRADE_COMMAND, check_digest,
                        content_digest, sha256_file, with_digest)

def upgrade(directory: str | Path) -> str:
    """Add the digest to the dataset or model in ``directory`` (see the module notes);
    returns what was done.  Raises ParameterError when a data file does not match the
    metadata's checksum or the digest present is wrong."""
    d = Path(directory)
    meta_path, what, meta = _verified(d)
    if DIGEST_KEY in meta:
        check_digest(meta, what, meta_path.name)
        return f"{what}: {DIGEST_KEY} already present and valid"
    atomic_write_text(meta_path, json.dumps(with_digest(meta), indent=2, allow_nan=False))
    return f"{what}: {DIGEST_KEY} added to {meta_path.name}"


def _verified(d: Path) -> tuple[Path, str, dict]:
    """The metadata file of the dataset or model in ``d``, its name for messages and its
    content, after checking its data files against the checksums it holds."""
    from .runs.dataset import CASES_FILE, FAILURES_FILE, MANIFEST_FILE

    if (d / MANIFEST_FILE).is_file():
        meta_path, what = d / MANIFEST_FILE, f"dataset {d}"
        meta = _read_json(meta_path, what)
        sums = meta.get("sha256")
        files = {n: (sums or {}).get(n) for n in (CASES_FILE, FAILURES_FILE)}
    elif (d / "model.json").is_file():
        meta_path, what = d / "model.json", f"model {d}"
        meta = _read_json(meta_path, what)
        files = {meta.get("weights_file", "weights.safetensors"): meta.get("weights_sha256")}
    else:
        raise ParameterError(f"{d}: neither a dataset (manifest.json) nor a model (model.json)")
    for name, want in files.items():
        p = d / name
        if not p.is_file() or want is None or sha256_file(p) != want:
            raise ParameterError(f"{what}: {name} does not match the checksum in "
                                 f"{meta_path.name}; not signing it")
    return meta_path, what, meta


def restamp(directory: str | Path, old: str, *, new: str | None = None) -> list[str]:
    """Rewrite the recorded solver digest ``old`` to ``new`` (default: this solver's,
    :func:`highfidelity.solver_source_digest`) in the dataset or model in ``directory``
    (see the module notes); returns what was done, one line per file.  Only for a change
    shown to leave every passage bit-identical: the caller confirms that (``main``'s
    ``--bit-identical``).  Raises ParameterError, before writing anything, when a data file
    or metadata digest does not check or a recorded digest is neither ``old`` nor ``new``."""
    from . import solver_source_digest
    from .runs.dataset import MANIFEST_FILE

    new = solver_source_digest() if new is None else new
    d = Path(directory)
    meta_path, what, meta = _verified(d)
    check_digest(meta, what, meta_path.name)
    writes: list[tuple[Path, dict, bool]] = []  # (path, content, carries content_sha256)

    def swap(holder: dict, where: str) -> int:
        got = holder.get(SOLVER_DIGEST_KEY)
        if got == new:
            return 0
        if got != old:
            raise ParameterError(f"{what}: {where} records {SOLVER_DIGEST_KEY} {got!r}, "
                                 f"neither --from {old[:12]}… nor this solver's {new[:12]}…")
        holder[SOLVER_DIGEST_KEY] = new
        return 1

    if meta_path.name == MANIFEST_FILE:
        n = swap(meta, meta_path.name)
        writes.append((meta_path, meta, True))
        run_path = d / "run.json"
        if run_path.is_file():
            run = _read_json(run_path, what)
            if swap(run, run_path.name):
                writes.append((run_path, run, False))
    else:
        sets = meta.get("datasets")
        if not isinstance(sets, dict) or not sets:
            raise ParameterError(f"{what}: {meta_path.name} names no datasets")
        n = sum(swap(info, f"datasets.{k}") for k, info in sets.items())
        writes.append((meta_path, meta, True))
    done = []
    for path, content, signed in writes:
        if path == meta_path and not n:
            done.append(f"{what}: {path.name} already records this solver")
            continue
        body = with_digest(content) if signed else content
        atomic_write_text(path, json.dumps(body, indent=2, allow_nan=False))
        done.append(f"{what}: {path.name} restamped {old[:12]}… -> {new[:12]}…")
    return done


def _read_json(path: Path, what: str) -> dict:
    try:
        meta = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError):
        raise ParameterError(f"{what}: {path.name} is not valid JSON") from None
    if not isinstance(meta, dict):
        raise ParameterError(f"{what}: {path.name} is not a JSON object")
    return meta


RESTAMP_USAGE = (f"{UPGRADE_COMMAND} --restamp --from OLD_DIGEST --bit-identical DIR [DIR ...]  "
                 "(only after checking that every passage is bit-identical)")


def main(argv: list[str] | None = None) -> int:
    """``python -m highfidelity.digest DIR [DIR ...]`` (add ``content_sha256``) or
    ``… --restamp --from OLD --bit-identical DIR [DIR ...]`` (rewrite the recorded solver
    digest, module notes): exit 0, or 2 with one line."""
    args = list(sys.argv[1:] if argv is None else argv)
    restamping = "--restamp" in args
    old = None
    if restamping:
        args.remove("--restamp")
        confirmed = "--bit-identical" in args
        if confirmed:
            args.remove("--bit-identical")
        if "--from" in args:
            i = args.index("--from")
            old = args[i + 1] if i + 1 < len(args) else None
            del args[i:i + 2]
        if not confirmed or not old or old.startswith("-"):
            print(f"usage: {RESTAMP_USAGE}", file=sys.stderr)
            return 2
    if not args or any(a.startswith("-") for a in args):
        print(f"usage: {UPGRADE_COMMAND} DIR [DIR ...]  (datasets or model directories)\n"
              f"       {RESTAMP_USAGE}", file=sys.stderr)
        return 2
    try:
        for a in args:
            if restamping:
                print("\n".join(restamp(a, old)))
            else:
                print(upgrade(a))
    except ParameterError as exc:
        print(f"digest: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
