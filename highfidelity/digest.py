"""A content digest for the metadata files of datasets and models.

``manifest.json`` (a dataset) and ``model.json`` (a surrogate) already carry the SHA-256
of their data files (the Parquet tables; the safetensors weights), and the loaders check
those.  The metadata itself — a scaler's mean, a section position, the training ranges —
was covered by nothing: an in-range edit went unnoticed.  Each of them now carries
``content_sha256``: the SHA-256 of its own canonical JSON (sorted keys, no whitespace,
without the digest key).  Since that JSON holds the data files' checksums, the digest
covers the metadata *and* the data; the loaders refuse a mismatch, and a metadata file
without the key, with a one-line error.

The writers (:func:`highfidelity.dataset.write_dataset`, behind ``frog generate``, and
:func:`surrogate.model_io.save_model`, behind ``train-surrogate``) add it, so every
dataset and model they write has it.  A dataset or model written before the digest
existed is upgraded once, in place, by

    python -m highfidelity.digest DIR [DIR ...]

which first verifies the data files against the checksums the metadata holds and then
adds the digest (the data files are not touched; a directory whose digest is present but
wrong is refused, not re-signed).
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any, Mapping

from .params import ParameterError

__all__ = ["DIGEST_KEY", "content_digest", "with_digest", "check_digest", "upgrade", "main"]

DIGEST_KEY = "content_sha256"
#: How to add the digest to a dataset or model written before it existed.
UPGRADE_COMMAND = "python -m highfidelity.digest"


def content_digest(meta: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``meta`` without :data:`DIGEST_KEY`."""
    body = {k: v for k, v in meta.items() if k != DIGEST_KEY}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def with_digest(meta: Mapping[str, Any]) -> dict[str, Any]:
    """``meta`` with its :data:`DIGEST_KEY` set (what the writers write)."""
    out = {k: v for k, v in meta.items() if k != DIGEST_KEY}
    out[DIGEST_KEY] = content_digest(out)
    return out


def check_digest(meta: Mapping[str, Any], what: str, file_name: str) -> None:
    """Refuse (one-line :class:`ParameterError`) metadata without a digest or whose
    content does not match it.  ``what`` names the artifact (``"model DIR"``)."""
    got = meta.get(DIGEST_KEY)
    if got is None:
        raise ParameterError(f"{what}: {file_name} carries no {DIGEST_KEY} (written before "
                             f"the metadata digest): add it once with `{UPGRADE_COMMAND} "
                             f"{what.split(' ', 1)[-1]}`")
    if got != content_digest(meta):
        raise ParameterError(f"{what}: {file_name} does not match its {DIGEST_KEY} "
                             "(edited or corrupted metadata)")


def upgrade(directory: str | Path) -> str:
    """Add the digest to the dataset or model in ``directory`` (see the module notes);
    returns what was done.  Raises ParameterError when a data file does not match the
    metadata's checksum or the digest present is wrong."""
    from .dataset import CASES_FILE, FAILURES_FILE, MANIFEST_FILE, atomic_write_text, sha256_file

    d = Path(directory)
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
    if DIGEST_KEY in meta:
        check_digest(meta, what, meta_path.name)
        return f"{what}: {DIGEST_KEY} already present and valid"
    atomic_write_text(meta_path, json.dumps(with_digest(meta), indent=2, allow_nan=False))
    return f"{what}: {DIGEST_KEY} added to {meta_path.name}"


def _read_json(path: Path, what: str) -> dict:
    try:
        meta = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError):
        raise ParameterError(f"{what}: {path.name} is not valid JSON") from None
    if not isinstance(meta, dict):
        raise ParameterError(f"{what}: {path.name} is not a JSON object")
    return meta


def main(argv: list[str] | None = None) -> int:
    """``python -m highfidelity.digest DIR [DIR ...]``: exit 0, or 2 with one line."""
    args = sys.argv[1:] if argv is None else argv
    if not args or any(a.startswith("-") for a in args):
        print(f"usage: {UPGRADE_COMMAND} DIR [DIR ...]  (datasets or model directories)",
              file=sys.stderr)
        return 2
    try:
        for a in args:
            print(upgrade(a))
    except ParameterError as exc:
        print(f"digest: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
