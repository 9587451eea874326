"""What every stage of a study is (:class:`Stage`: ``inputs`` / ``find`` / ``run``, the
notes of :mod:`.stages`) and the output records the stages share: a verified dataset
(generate's and the adaptive stage's) and the life parameters of the surrogate's targets."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, ClassVar

from highfidelity.params import ParameterError

from . import keys
from .artifacts import read_json, read_stage_file
from .context import Context

__all__ = ["Stage", "dataset_output", "target_settings"]


class Stage:
    kind: ClassVar[str] = ""

    def __init__(self, vehicle: str | None = None, split: str | None = None):
        self.vehicle, self.split = vehicle, split

    @property
    def id(self) -> str:
        return "/".join(p for p in (self.vehicle, self.kind, self.split) if p)

    def key(self, inputs) -> str:
        return keys.stage_key(self.kind, inputs)

    def own_dir(self, ctx: Context) -> Path:
        raise NotImplementedError

    def inputs(self, ctx: Context) -> dict | None:
        raise NotImplementedError

    def find(self, ctx: Context, key: str) -> dict | None:
        raise NotImplementedError

    def run(self, ctx: Context, key: str, inputs: dict) -> dict:
        raise NotImplementedError

    def counts(self, ctx: Context) -> dict:
        return {}

    def _own(self, ctx: Context, key: str, check: Callable[[Path], dict | None]) -> dict | None:
        """The stage's own directory's output when its ``stage.json`` has ``key``."""
        d = self.own_dir(ctx)
        rec = read_stage_file(d)
        if rec is None or rec.get("key") != key:
            return None
        out = check(d)
        return None if out is None else {**out, "path": ctx.rel(d), "reused": False}

    def _reused(self, ctx: Context, key: str, kind: str, dirs,
                check: Callable[[Path], dict | None], inputs_of: Callable[[dict], dict | None],
                record: Callable[[dict], dict]) -> dict | None:
        """An artifact of the search directories ``dirs`` made for ``key``: the first whose
        check passes (``ctx.verified(kind, d, check)``) and whose own provenance
        (``inputs_of`` its checked output) gives this stage's key; its ``record`` with
        the path and ``reused``."""
        for d in dirs:
            out = ctx.verified(kind, d, check)
            if out is None:
                continue
            derived = inputs_of(out)
            if derived is not None and self.key(derived) == key:
                return {**record(out), "path": ctx.rel(d), "reused": True}
        return None


def dataset_output(d: Path) -> dict | None:
    """A complete, intact dataset's record (its manifest's digest and its files' checksums
    verified; the Parquet contents are read only by the loaders downstream)."""
    from highfidelity.checksums import check_digest, sha256_file
    from highfidelity.runs.dataset import CASES_FILE, DATASET_FORMAT, FAILURES_FILE, MANIFEST_FILE

    try:
        m = read_json(d / MANIFEST_FILE, f"dataset {d}")
        if m.get("format") != DATASET_FORMAT:
            return None
        check_digest(m, f"dataset {d}", MANIFEST_FILE)
        for name in (CASES_FILE, FAILURES_FILE):
            if sha256_file(d / name) != m["sha256"][name]:
                return None
    except (ParameterError, OSError, KeyError, TypeError):
        return None
    return {"digest": m["sha256"][CASES_FILE], "n_cases": int(m["n_cases"]),
            "n_failed": int(m["n_failed"]), "manifest": m}


def target_settings(st):
    from surrogate.targets import TargetSettings

    return TargetSettings(sn_b_mpa=st.sn_b_mpa, goodman_factor=st.goodman_factor,
                          amplitude=st.amplitude, omission_level_mpa=st.omission_level_mpa)
