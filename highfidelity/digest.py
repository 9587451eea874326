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
the change (``tools/passage_regression.py``, docs/model.md "Provenance"), the recorded digest is
rewritten, in place, by

    python -m highfidelity.digest --restamp --from OLD_DIGEST --bit-identical DIR [DIR ...]

It rewrites ``solver_source_sha256`` in a dataset's ``manifest.json`` and ``run.json`` and in
every dataset entry of a model's ``model.json`` (``datasets.train``/``datasets.test``), then
recomputes their ``content_sha256``.  It refuses unless ``--bit-identical`` confirms the
regression check, refuses any file whose recorded digest is neither ``OLD_DIGEST`` nor the
current one, and first verifies every data file and metadata digest as :func:`upgrade` does
(the data files are never touched).

**Recording the same numbers instead (preferred).**  Restamping reaches only the directories
named; a user's own studies, datasets and models would still name the old digest.  Since
highfidelity/lineage.py, the change records once that this solver gives the old one's
numbers, and every comparison and study key treats the two digests as one solver:

    python -m highfidelity.digest --same-numbers-as OLD_DIGEST --bit-identical --evidence "…"

**Adding the vehicle's identity.**  Since vehicles are data (issue 20), every design,
dataset, run and model records the vehicle's name (its preset name: ``crh2``, not the
alias ``passenger``), ``vehicle_sha256`` (:func:`highfidelity.vehicle.presets.vehicle_digest`)
and the ``input_law`` of its inputs, and the loaders refuse one without them.  Data made
before, with the aliases ``passenger`` / ``freight``, is upgraded once by

    python -m highfidelity.digest --vehicle DIR [DIR ...]

(datasets first, then the models trained on them; run from the directory the models'
``datasets.*.path`` are relative to, the repository root for the shipped ones).  It
verifies before it adds: a dataset's data files and metadata digest, then that the whole
vehicle definition its manifest records equals today's preset of that name, field by
field (else it is refused: the data were made with another definition and must be
regenerated); the law is the source study's default (CoVs and ±4 σ were constants of the
code then; the design's own ``sigma`` is kept).  The design file the dataset was made from
(``manifest.design.file`` beside the dataset directory) is upgraded with it when it is the
very file (its SHA-256 is the one the manifest records).  A model is upgraded only when its
training dataset is found, upgraded and holds exactly the cases it was trained on (the
SHA-256 the model records); its vehicle and law are then that dataset's.  Nothing but
metadata is written.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from .params import ParameterError, atomic_write_text

__all__ = ["DIGEST_KEY", "SOLVER_DIGEST_KEY", "content_digest", "with_digest", "check_digest", "upgrade",
           "restamp", "upgrade_vehicle", "main"]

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


# ======================================================================= vehicle ==
def upgrade_vehicle(directory: str | Path) -> list[str]:
    """Add the vehicle's identity (name, ``vehicle_sha256``, ``input_law``) to the dataset
    or model in ``directory`` (see the module notes); returns what was done, one line per
    file.  Raises ParameterError, before writing anything, when a check fails."""
    d = Path(directory)
    meta_path, what, meta = _verified(d)
    check_digest(meta, what, meta_path.name)
    if meta_path.name == "model.json":
        return _upgrade_model(d, meta_path, what, meta)
    return _upgrade_dataset(d, meta_path, what, meta)


def _legacy_preset(name, what: str):
    from .vehicle.presets import canonical_name, preset

    p = canonical_name(str(name))
    if p is None:
        raise ParameterError(f"{what}: records vehicle {name!r}, which is no preset or alias: it "
                             "cannot have been made before vehicles were data; nothing to upgrade")
    return preset(p)


def _same_definition(recorded: dict, v, what: str) -> None:
    """Refuse unless the recorded vehicle parameters are ``v``'s, every field but the name."""
    want = {k: x for k, x in v.to_dict().items() if k != "name"}
    got = {k: x for k, x in recorded.items() if k != "name"}
    for k in sorted(set(want) | set(got)):
        if got.get(k) != want.get(k):
            raise ParameterError(f"{what}: its vehicle {k} = {got.get(k)!r} is not today's preset "
                                 f"{v.name!r} ({want.get(k)!r}): made with another vehicle "
                                 "definition; regenerate it instead")


def _upgrade_dataset(d: Path, meta_path: Path, what: str, meta: dict) -> list[str]:
    # Long: every check before the first write, then the design, the manifest and run.json in that order.
    from .inputs import InputLaw
    from .runs.design import load_design, save_design, vehicle_meta
    from .vehicle.presets import vehicle_digest

    vdict = meta.get("vehicle")
    if not isinstance(vdict, dict):
        raise ParameterError(f"{what}: manifest records no vehicle definition")
    if "vehicle_sha256" in meta:
        from .vehicle.model import Vehicle

        if vehicle_digest(Vehicle.from_dict(vdict)) != meta["vehicle_sha256"]:
            raise ParameterError(f"{what}: its vehicle definition does not match its vehicle_sha256")
        return [f"{what}: vehicle_sha256 already present and valid"]
    v = _legacy_preset(vdict.get("name"), what)
    _same_definition(vdict, v, what)
    design = meta.get("design") or {}
    sigma = design.get("sigma", 4.0)
    law = InputLaw.for_vehicle(v)  # the only law the code knew then
    if not (isinstance(sigma, (int, float)) and 0 < sigma <= law.truncation_sigma):
        raise ParameterError(f"{what}: its design's sigma {sigma!r} is not a truncation of the "
                             "default input law")
    ident = vehicle_meta(v, law)
    done = []
    # the design file it was made from, when it is the very file (or that file already
    # upgraded by an earlier, interrupted run of this upgrade: same cases, same vehicle)
    dfile = d.parent / str(design.get("file", ""))
    new_design = None
    raw = None
    if design.get("file") and dfile.is_file():
        import pyarrow.parquet as pq

        try:
            raw = json.loads(pq.read_table(dfile).schema.metadata[b"frog-fatigue/design"])
        except Exception:  # noqa: BLE001 - not a design file: left alone
            raw = None
    if raw is not None and sha256_file(dfile) == design.get("sha256"):
        dmeta = {k: x for k, x in raw.items() if k not in ("coverage", DIGEST_KEY)}
        if dmeta.get("vehicle") != vdict.get("name"):
            raise ParameterError(f"{what}: its design {dfile} is for {dmeta.get('vehicle')!r}")
        dmeta.update(vehicle=v.name, **ident)
        new_design = (dfile, dmeta)
    elif (raw is not None and raw.get("vehicle_sha256") == ident["vehicle_sha256"]
          and raw.get(DIGEST_KEY) == design.get("digest")):
        new_design = (dfile, None)  # already upgraded: only the manifest's copy follows
    elif design.get("file"):
        done.append(f"{what}: design {dfile} not found or not the file it was made from; "
                    "its copy in the manifest is upgraded alone")
    # the manifest (and run.json) in the writer's layout
    new = {k: x for k, x in meta.items() if k != DIGEST_KEY}
    new["vehicle"] = v.to_dict()
    new["vehicle_sha256"] = ident["vehicle_sha256"]
    new["input_law"] = ident["input_law"]
    des = {k: x for k, x in design.items() if k != "coverage"}
    des.update(vehicle=v.name, **ident)
    run_path = d / "run.json"
    run = _read_json(run_path, what) if run_path.is_file() else None
    if run is not None and run.get("vehicle") != vdict.get("name"):
        raise ParameterError(f"{what}: run.json records vehicle {run.get('vehicle')!r}")
    # everything checked: write the design first (the manifest records its new checksum),
    # the manifest's copy of the design in the writer's layout (generate's _consolidate)
    if new_design is not None:
        import pyarrow.parquet as pq

        if new_design[1] is not None:
            save_design(pq.read_table(new_design[0]).to_pandas(), new_design[0], new_design[1])
        _, written = load_design(new_design[0])  # what was written must load
        des = {k: x for k, x in written.items() if k != "coverage"}
        des.update(file=design["file"], sha256=sha256_file(new_design[0]),
                   digest=design.get("digest"), n_design=design.get("n_design"))
        done.append(f"{what}: design {new_design[0].name} records vehicle {v.name} "
                    f"({ident['vehicle_sha256'][:12]}…)")
    des["coverage"] = design.get("coverage")
    new["design"] = des
    atomic_write_text(meta_path, json.dumps(with_digest(new), indent=2, allow_nan=False))
    done.append(f"{what}: {meta_path.name} records vehicle {v.name} ({ident['vehicle_sha256'][:12]}…)")
    if run is not None:
        run["vehicle"] = v.name
        items = list(run.items())
        i = [k for k, _ in items].index("vehicle") + 1
        run = dict(items[:i] + [("vehicle_sha256", ident["vehicle_sha256"])] + items[i:])
        atomic_write_text(run_path, json.dumps(run, indent=2, allow_nan=False))
        done.append(f"{what}: run.json records vehicle {v.name}")
    return done


def _upgrade_model(d: Path, meta_path: Path, what: str, meta: dict) -> list[str]:
    from .runs.dataset import load_dataset

    if "vehicle_sha256" in meta:
        return [f"{what}: vehicle_sha256 already present"]
    v = _legacy_preset(meta.get("vehicle"), what)
    sets = meta.get("datasets")
    if not isinstance(sets, dict) or not isinstance(sets.get("train"), dict):
        raise ParameterError(f"{what}: model.json names no training dataset")
    found = {}
    for split, info in sets.items():
        if not isinstance(info, dict):
            continue
        path = Path(str(info.get("path")))
        if not (path / "manifest.json").is_file():
            raise ParameterError(f"{what}: its {split} dataset {path} is not here (run from the "
                                 "directory its path is relative to, the repository root for "
                                 "the shipped models)")
        ds = load_dataset(path)  # refuses one that is not upgraded yet, or damaged
        if ds.checksum != info.get("sha256"):
            raise ParameterError(f"{what}: its {split} dataset {path} holds other cases than the "
                                 "model was trained on")
        if ds.vehicle != v.name:
            raise ParameterError(f"{what}: its {split} dataset {path} is for {ds.vehicle!r}")
        found[split] = ds
    train = found["train"]
    new = {k: x for k, x in meta.items() if k != DIGEST_KEY}
    items = list(new.items())
    i = [k for k, _ in items].index("vehicle") + 1
    new = dict(items[:i] + [("vehicle_sha256", train.vehicle_sha256),
                            ("input_law", train.manifest["input_law"])] + items[i:])
    new["vehicle"] = v.name
    for split, ds in found.items():
        new["datasets"][split]["vehicle_sha256"] = ds.vehicle_sha256
    atomic_write_text(meta_path, json.dumps(with_digest(new), indent=2, allow_nan=False))
    return [f"{what}: model.json records vehicle {v.name} ({train.vehicle_sha256[:12]}…)"]


SAME_NUMBERS_USAGE = (f"{UPGRADE_COMMAND} --same-numbers-as OLD_DIGEST --bit-identical "
                      '--evidence "WHAT SHOWED IT"  (only after tools/passage_regression.py '
                      "compare found every passage bit-identical)")


def _same_numbers_args(args: list[str]) -> tuple[str, str] | None:
    """(OLD, evidence) of ``--same-numbers-as OLD --bit-identical --evidence TEXT`` (nothing
    else on the line), else None (a usage error)."""
    opts: dict[str, str] = {}
    rest = list(args)
    for flag in ("--same-numbers-as", "--evidence"):
        if flag in rest:
            i = rest.index(flag)
            if i + 1 >= len(rest) or rest[i + 1].startswith("--"):
                rest = ["--bad"]
                break
            opts[flag] = rest[i + 1]
            del rest[i:i + 2]
    confirmed = "--bit-identical" in rest
    if confirmed:
        rest.remove("--bit-identical")
    if rest or not confirmed or len(opts) != 2:
        return None
    return opts["--same-numbers-as"], opts["--evidence"]


RESTAMP_USAGE = (f"{UPGRADE_COMMAND} --restamp --from OLD_DIGEST --bit-identical DIR [DIR ...]  "
                 "(only after checking that every passage is bit-identical)")


def main(argv: list[str] | None = None) -> int:
    """``python -m highfidelity.digest DIR [DIR ...]`` (add ``content_sha256``) or
    ``… --restamp --from OLD --bit-identical DIR [DIR ...]`` (rewrite the recorded solver
    digest, module notes): exit 0, or 2 with one line."""
    args = list(sys.argv[1:] if argv is None else argv)
    if "--same-numbers-as" in args:  # this solver gives OLD's numbers (highfidelity/lineage.py)
        from .lineage import add_entry

        parsed = _same_numbers_args(args)
        if parsed is None:
            print(f"usage: {SAME_NUMBERS_USAGE}", file=sys.stderr)
            return 2
        try:
            print(add_entry(*parsed))
        except ParameterError as exc:
            print(f"digest: error: {exc}", file=sys.stderr)
            return 2
        return 0
    restamping = "--restamp" in args
    vehicle = "--vehicle" in args
    if vehicle:
        args.remove("--vehicle")
        if restamping or not args or any(a.startswith("-") for a in args):
            print(f"usage: {UPGRADE_COMMAND} --vehicle DIR [DIR ...]  (datasets first, then models)",
                  file=sys.stderr)
            return 2
        try:
            for a in args:
                print("\n".join(upgrade_vehicle(a)))
        except ParameterError as exc:
            print(f"digest: error: {exc}", file=sys.stderr)
            return 2
        return 0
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
