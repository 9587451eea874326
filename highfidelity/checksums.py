"""Checksums of the toolkit's artifacts: a file's SHA-256, and the content digest
(``content_sha256``) that ``manifest.json`` and ``model.json`` carry of themselves
(the why and the upgrade tool: :mod:`highfidelity.digest`).

Lowest layer: imports only :mod:`highfidelity.params` and the standard library.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

from .params import ParameterError

__all__ = ["DIGEST_KEY", "SOLVER_DIGEST_KEY", "UPGRADE_COMMAND", "sha256_file",
           "content_digest", "with_digest", "check_digest"]

DIGEST_KEY = "content_sha256"
#: How to add the digest to a dataset or model written before it existed.
UPGRADE_COMMAND = "python -m highfidelity.digest"
#: The key that records the solver's source digest in datasets, runs and models.
SOLVER_DIGEST_KEY = "solver_source_sha256"


def sha256_file(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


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
