"""The stage graph of a study: per vehicle design → generate → train-surrogate → validate
(design and generate once per split, ``train`` and ``test``), then life → report for the
traffic mix.  With ``[design] adaptive = true`` the training data come from the
``adaptive`` stage instead of design/train → generate/train.

Every stage answers three questions for the runner (:mod:`.runner`) and the status
(:mod:`.status`):

* ``inputs(ctx)`` — what decides its output (:mod:`.keys`), or None while an upstream
  output is missing;
* ``find(ctx, key)`` — its finished output for that key: its own directory when the
  ``stage.json`` there has the key, or an artifact of the search directories whose own
  provenance gives the key (:mod:`.artifacts`);
* ``run(ctx, key, inputs)`` — compute it, through the layers' library functions:
  :func:`highfidelity.runs.design.make_design`, :func:`highfidelity.runs.generate.run_design`,
  :func:`surrogate.pipeline.train_surrogate`, :func:`reliability.validate.validate`,
  :func:`reliability.life.life_query`, :func:`reliability.report.build_report`.

An output is a small record (``path``, ``digest`` and a few counts) that downstream inputs
take their digests from.

The design producer.  The training data of a vehicle come from a *producer*
(:func:`train_data_id`): the space-filling design (``design/train``) run by
``generate/train``, or, with ``[design] adaptive = true``, the **adaptive** stage
(``V/adaptive/train``, :class:`reliability.study.adaptive.AdaptiveStage`): :func:`surrogate.adaptive.adaptive_design`
in ``vehicles/V/adaptive/run`` (resumable round by round, ``kill -9`` safe), whose output
is, like generate's, a dataset (the union of its rounds; the design names its check runs
as the calibration runs), so train-surrogate — which trains the final model, tested on
the unchanged held-out test design — and everything after it are unchanged.
"""
from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from highfidelity.params import ParameterError

from . import keys
from .artifacts import building, clear_dir, read_json, read_stage_file, write_stage_file
from .context import StageIncomplete
from .stagebase import Stage
from .stagebase import dataset_output as _dataset_output
from .stagebase import target_settings as _target_settings
from .vehicles import design_vehicle

log = logging.getLogger(__name__)

__all__ = ["Stage", "build_stages", "train_data_id", "vehicle_stages", "SPLITS", "VEHICLE_STAGES",
           "ADAPTIVE_VEHICLE_STAGES", "MIX_STAGES", "LIFE_FILE", "LIFE_TABLE_FILE",
           "VALIDATION_FILE"]

SPLITS = ("train", "test")
#: the stage kinds per vehicle and of the traffic mix, in order
VEHICLE_STAGES = ("design", "generate", "train-surrogate", "validate")
#: the same with ``[design] adaptive = true`` (design and generate of the test split only)
ADAPTIVE_VEHICLE_STAGES = ("design", "generate", "adaptive", "train-surrogate", "validate")
MIX_STAGES = ("life", "report")
LIFE_FILE = "life.json"
LIFE_TABLE_FILE = "life.csv"
VALIDATION_FILE = "validation.json"


# ============================================================================ design ==
class DesignStage(Stage):
    kind = "design"

    def own_dir(self, ctx):
        return ctx.vdir(self.vehicle) / f"{self.split}_design.parquet"

    def _split(self, ctx):
        return getattr(ctx.cfg, self.split)

    def inputs(self, ctx):
        return keys.design_inputs(ctx.vehicle_sha256[self.vehicle], self._split(ctx),
                                  ctx.cfg.laws[self.vehicle])

    def _design(self, ctx):
        """The design this study asks for, made in memory (milliseconds): (df, digest)."""
        from highfidelity.runs.design import design_digest, make_design

        if self.id not in ctx._designs:
            s = self._split(ctx)
            df = make_design(design_vehicle(ctx.cfg.vehicles[self.vehicle]), s.n, method=s.method,
                             seed=s.seed, spread=s.spread, include_nominal=s.include_nominal,
                             law=ctx.cfg.laws[self.vehicle])
            ctx._designs[self.id] = (df, design_digest(df))
        return ctx._designs[self.id]

    def find(self, ctx, key):
        from highfidelity.runs.design import design_digest, load_design

        df, want = self._design(ctx)
        own = self.own_dir(ctx)
        for path, reused in [(own, False)] + [(p, True) for p in ctx.candidates.designs()]:
            if not path.is_file():
                continue
            try:
                got, _ = load_design(path)
            except ParameterError:
                continue
            if design_digest(got) == want:
                return {"path": ctx.rel(path), "digest": want, "n_cases": int(len(df)),
                        "reused": reused}
        return None

    def run(self, ctx, key, inputs):
        from highfidelity.runs.design import save_design

        df, want = self._design(ctx)
        path = save_design(df, self.own_dir(ctx))
        return {"path": ctx.rel(path), "digest": want, "n_cases": int(len(df)), "reused": False}


# ========================================================================== generate ==
class GenerateStage(Stage):
    kind = "generate"

    def own_dir(self, ctx):
        return ctx.vdir(self.vehicle) / self.split

    def inputs(self, ctx):
        design = ctx.outputs.get(f"{self.vehicle}/design/{self.split}")
        if design is None:
            return None
        c = ctx.cfg
        return keys.generate_inputs(design["digest"], ctx.vehicle_sha256[self.vehicle], c.turnout,
                                    c.solver, c.cycle_floor_mpa)

    @staticmethod
    def _strip(out: dict | None) -> dict | None:
        return None if out is None else {k: v for k, v in out.items() if k != "manifest"}

    def find(self, ctx, key):
        own = self._own(ctx, key, lambda d: self._strip(_dataset_output(d)))
        if own is not None:
            return own
        return self._reused(ctx, key, "dataset", ctx.candidates.datasets(), _dataset_output,
                            lambda out: keys.generate_inputs_of_manifest(out["manifest"]),
                            self._strip)

    def run(self, ctx, key, inputs):
        from highfidelity.runs.generate import run_design

        d = self.own_dir(ctx)
        rec = read_stage_file(d)
        if d.exists() and (rec is None or rec.get("key") != key):
            log.info("%s: inputs changed; the old run in %s is removed", self.id, d)
            clear_dir(d)
        d.mkdir(parents=True, exist_ok=True)
        if rec is None or rec.get("key") != key:
            write_stage_file(d, self.id, key, inputs)  # before the first part: resumable
        design = ctx.abs(ctx.outputs[f"{self.vehicle}/design/{self.split}"]["path"])
        c = ctx.cfg
        s = run_design(design, d, scheduler=ctx.scheduler, settings=c.solver, turnout=c.turnout,
                       progress=ctx.show_progress, cycle_floor_mpa=c.cycle_floor_mpa,
                       command=f"{ctx.command} ({self.id})")
        if not s["complete"]:
            why = "; ".join(e["reason"] for e in s["errors"][:2])
            raise StageIncomplete(f"{self.id}: {s['n_missing']} case(s) got no result ({why}); "
                                  "rerun the same command to compute them")
        out = self._strip(_dataset_output(d))
        if out is None:  # pragma: no cover - run_design loads what it wrote
            raise StageIncomplete(f"{self.id}: the dataset in {d} does not verify")
        write_stage_file(d, self.id, key, inputs, output=out)
        return {**out, "path": ctx.rel(d), "reused": False}

    def counts(self, ctx):
        from highfidelity.runs.generate import PARTS_DIR

        parts = self.own_dir(ctx) / PARTS_DIR
        ok = len(list(parts.glob("case-*.ok.parquet"))) if parts.is_dir() else 0
        failed = len(list(parts.glob("case-*.failed.json"))) if parts.is_dir() else 0
        design = ctx.outputs.get(f"{self.vehicle}/design/{self.split}")
        return {"cases_done": ok, "cases_failed": failed,
                "cases_total": None if design is None else design["n_cases"]}


# ========================================================================== adaptive ==
def train_data_id(cfg, vehicle: str) -> str:
    """The id of the stage whose output is ``vehicle``'s training dataset."""
    return f"{vehicle}/adaptive/train" if cfg.adaptive else f"{vehicle}/generate/train"


def vehicle_stages(cfg) -> tuple[str, ...]:
    """The stage kinds of every vehicle of the study, in order."""
    return ADAPTIVE_VEHICLE_STAGES if cfg.adaptive else VEHICLE_STAGES


# ==================================================================== train-surrogate ==
def _model_output(d: Path) -> dict | None:
    """An intact model's record: ``model.json``'s digest and the weights' checksum verified."""
    from highfidelity.checksums import check_digest, sha256_file
    from surrogate.model import MODEL_FORMAT
    from surrogate.model_io import METADATA_FILE, WEIGHTS_FILE

    try:
        m = read_json(d / METADATA_FILE, f"model {d}")
        if m.get("format") != MODEL_FORMAT:
            return None
        check_digest(m, f"model {d}", METADATA_FILE)
        if sha256_file(d / WEIGHTS_FILE) != m.get("weights_sha256"):
            return None
    except (ParameterError, OSError):
        return None
    return {"digest": m["content_sha256"], "meta": m}


class TrainStage(Stage):
    kind = "train-surrogate"

    def own_dir(self, ctx):
        return ctx.vdir(self.vehicle) / "model"

    def inputs(self, ctx):
        tr = ctx.outputs.get(train_data_id(ctx.cfg, self.vehicle))
        te = ctx.outputs.get(f"{self.vehicle}/generate/test")
        if tr is None or te is None:
            return None
        return keys.train_inputs(tr["digest"], te["digest"], tr["n_cases"], ctx.cfg.surrogate,
                                 ctx.cfg.life.settings, ctx.cfg.laws[self.vehicle],
                                 n_calibration=tr.get("n_calibration"))

    @staticmethod
    def _strip(out):
        return None if out is None else {"digest": out["digest"]}

    def find(self, ctx, key):
        own = self._own(ctx, key, lambda d: self._strip(_model_output(d)))
        if own is not None:
            return own
        return self._reused(ctx, key, "model", ctx.candidates.models(), _model_output,
                            lambda out: keys.train_inputs_of_model(out["meta"]), self._strip)

    def run(self, ctx, key, inputs):
        from highfidelity.runs.dataset import load_dataset
        from surrogate.model_io import save_training
        from surrogate.pipeline import TRAIN_STAGES, train_surrogate
        from surrogate.train import TrainConfig

        c, v = ctx.cfg, self.vehicle
        s = c.surrogate
        train = load_dataset(ctx.abs(ctx.outputs[train_data_id(c, v)]["path"]))
        test = load_dataset(ctx.abs(ctx.outputs[f"{v}/generate/test"]["path"]))
        steps = [x for x in TRAIN_STAGES if (x != "baselines" or s.baselines)
                 and (x != "learning curve" or s.learning_curve)]
        bar = ctx.bar(f"train-surrogate {v}", len(steps), "stage")
        seen: list[str] = []

        def progress(step: str) -> None:
            if seen:
                bar.update(1)
            seen.append(step)
            bar.set_description(f"train-surrogate {v}: {step}")

        try:
            result = train_surrogate(
                train, test, trials=s.trials, ensemble=s.ensemble, seed=s.seed,
                targets=_target_settings(c.life.settings), config=TrainConfig(max_epochs=s.max_epochs),
                baselines=s.baselines, learning_curve=s.learning_curve,
                calibration_fraction=s.calibration_fraction, interval_level=s.interval_level,
                distill_samples=s.distill_samples or None, progress=progress)
        finally:
            bar.close()
        final = self.own_dir(ctx)
        with building(final) as tmp:
            save_training(result, tmp, model_dir=ctx.rel(final))
            out = self._strip(_model_output(tmp))
            write_stage_file(tmp, self.id, key, inputs, output=out)
        return {**out, "path": ctx.rel(final), "reused": False}


# ====================================================================== validate ==
class ValidateStage(Stage):
    kind = "validate"

    def own_dir(self, ctx):
        return ctx.vdir(self.vehicle) / "validate"

    def work_dir(self, ctx):
        return ctx.vdir(self.vehicle) / "validate.partial"

    def inputs(self, ctx):
        m = ctx.outputs.get(f"{self.vehicle}/train-surrogate")
        if m is None:
            return None
        c = ctx.cfg
        return keys.validate_inputs(m["digest"], ctx.vehicle_sha256[self.vehicle], c.validate,
                                    c.turnout, c.solver, c.life.settings)

    @staticmethod
    def _check(d: Path) -> dict | None:
        rec = read_stage_file(d)
        p = d / VALIDATION_FILE
        if rec is None or not p.is_file():
            return None
        dig = keys.file_sha256(p)
        if (rec.get("output") or {}).get("digest") != dig:
            return None
        try:
            passed = bool(json.loads(p.read_text())["passed"])
        except (ValueError, KeyError, TypeError):
            return None
        return {"digest": dig, "passed": passed}

    def find(self, ctx, key):
        return self._own(ctx, key, self._check)

    def run(self, ctx, key, inputs):
        from surrogate.model_io import load_model

        from ..validate import validate

        work = self.work_dir(ctx)
        rec = read_stage_file(work)
        if work.exists() and (rec is None or rec.get("key") != key):
            clear_dir(work)  # spot checks of other inputs
        work.mkdir(parents=True, exist_ok=True)
        write_stage_file(work, self.id, key, inputs)
        c = ctx.cfg
        m = ctx.outputs[f"{self.vehicle}/train-surrogate"]
        veh = c.vehicles[self.vehicle]
        model = load_model(ctx.abs(m["path"]), vehicle=veh)
        res = validate(self.vehicle, definition=veh, models={self.vehicle: model},
                       spot_checks=c.validate.spot_checks, seed=c.validate.seed,
                       scheduler=ctx.scheduler, out=work, tolerances=c.validate.tolerances,
                       life_settings=c.life.settings, settings=c.solver, turnout=c.turnout,
                       progress=ctx.show_progress)
        out = {"digest": keys.file_sha256(work / VALIDATION_FILE), "passed": bool(res["passed"])}
        write_stage_file(work, self.id, key, inputs, output=out)
        final = self.own_dir(ctx)
        clear_dir(final)
        os.rename(work, final)
        return {**out, "path": ctx.rel(final), "reused": False}


# ============================================================================ mix ==
def _file_output(d: Path, name: str) -> dict | None:
    rec = read_stage_file(d)
    p = d / name
    if rec is None or not p.is_file():
        return None
    dig = keys.file_sha256(p)
    return {"digest": dig} if (rec.get("output") or {}).get("digest") == dig else None


class LifeStage(Stage):
    kind = "life"

    def own_dir(self, ctx):
        return ctx.dir / "life"

    def _models(self, ctx) -> dict[str, dict] | None:
        out = {v: ctx.outputs.get(f"{v}/train-surrogate") for v in ctx.cfg.vehicle_names}
        return None if any(o is None for o in out.values()) else out

    def inputs(self, ctx):
        models = self._models(ctx)
        if models is None:
            return None
        return keys.life_inputs({v: m["digest"] for v, m in models.items()}, ctx.cfg.traffic,
                                ctx.cfg.life)

    def find(self, ctx, key):
        return self._own(ctx, key, lambda d: _file_output(d, LIFE_FILE))

    def run(self, ctx, key, inputs):
        from highfidelity.tables import write_table

        from ..tables import life_table
        from .produce import mix_life_query

        c = ctx.cfg
        dirs = {v: ctx.abs(m["path"]) for v, m in self._models(ctx).items()}
        bar = ctx.bar("life", c.life.samples, "sample")
        try:
            result, lres, vehicle = mix_life_query(c, dirs, progress=bar.update)
        finally:
            bar.close()
        with building(self.own_dir(ctx)) as tmp:
            from highfidelity.params import atomic_write_text

            atomic_write_text(tmp / LIFE_FILE, json.dumps(result, indent=2, allow_nan=False))
            write_table(life_table(lres, vehicle=vehicle, members=lres.meta.get("member_results", ())),
                        tmp / LIFE_TABLE_FILE)
            out = {"digest": keys.file_sha256(tmp / LIFE_FILE)}
            write_stage_file(tmp, self.id, key, inputs, output=out)
        return {**out, "path": ctx.rel(self.own_dir(ctx)), "reused": False}


class ReportStage(Stage):
    kind = "report"

    def own_dir(self, ctx):
        return ctx.dir / "report"

    def inputs(self, ctx):
        c = ctx.cfg
        models = {v: ctx.outputs.get(f"{v}/train-surrogate") for v in c.vehicle_names}
        vals = {v: ctx.outputs.get(f"{v}/validate") for v in c.vehicle_names}
        if any(o is None for o in (*models.values(), *vals.values())) or "life" not in ctx.outputs:
            return None
        return keys.report_inputs({v: m["digest"] for v, m in models.items()},
                                  {v: m["digest"] for v, m in vals.items()}, c, ctx.compared_life())

    def find(self, ctx, key):
        return self._own(ctx, key, lambda d: _file_output(d, "report.json"))

    def run(self, ctx, key, inputs):
        from .produce import study_report

        with building(self.own_dir(ctx)) as tmp:
            study_report(ctx.cfg, ctx.dir, tmp, outputs=ctx.outputs, bar=ctx.bar, command=ctx.command,
                         comparison=ctx.comparison())
            out = {"digest": keys.file_sha256(tmp / "report.json")}
            write_stage_file(tmp, self.id, key, inputs, output=out)
        return {**out, "path": ctx.rel(self.own_dir(ctx)), "reused": False}


def build_stages(cfg) -> list[Stage]:
    """Every stage of the study, in the order they run: the solver's stages of all
    vehicles first (one cluster; the adaptive designs last of them), then the training,
    the validations, life, report."""
    vs = cfg.vehicle_names
    splits = ("test",) if cfg.adaptive else SPLITS
    out: list[Stage] = [DesignStage(v, s) for v in vs for s in splits]
    out += [GenerateStage(v, s) for v in vs for s in splits]
    if cfg.adaptive:
        from .adaptive import AdaptiveStage

        out += [AdaptiveStage(v) for v in vs]
    out += [TrainStage(v) for v in vs]
    out += [ValidateStage(v) for v in vs]
    return out + [LifeStage(), ReportStage()]

