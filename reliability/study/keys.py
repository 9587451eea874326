"""The stage digest rule: what each stage's key is made of, and the same inputs read back
from an existing artifact's own provenance.

A stage's **key** is the SHA-256 of the canonical JSON (sorted keys, no whitespace) of
``{"stage": NAME, "inputs": INPUTS}``, where ``INPUTS`` holds exactly what decides the
stage's output:

=================  ==========================================================================
stage              inputs
=================  ==========================================================================
design (split)     vehicle digest, the split's n / method / seed / spread / nominal, the
                   input law (means, CoVs, truncation), the design format
generate (split)   the design's content digest, vehicle digest, turnout (every key, the
                   point-rail file by the SHA-256 of its bytes), solver settings, rainflow
                   cycle floor, solver version and source digest, dataset format
adaptive (train)   (``[design] adaptive = true``: replaces design/train and generate/train)
                   vehicle digest, the input law, ``[design.rounds]`` (every key), the
                   interval level and epochs of ``[surrogate]``, the targets' life
                   parameters, turnout, solver settings, cycle floor, solver version and
                   source digest, the adaptive and dataset formats
train-surrogate    the train and test datasets' digests (SHA-256 of ``cases.parquet``),
                   trials, ensemble, seed, calibration runs (an adaptive design's: its
                   check runs), interval level, student samples, epochs, baselines,
                   learning curve, the targets' life parameters, the input law, model
                   format
validate           the model's digest (``model.json``'s ``content_sha256``, which holds the
                   weights' checksum), spot checks, seed, tolerances, turnout, solver
                   settings, version and digest, vehicle digest, S–N parameters
life               every vehicle's model digest, the traffic, the life query and settings
report             models, validations, turnout, solver, traffic, life and report settings,
                   the compared study's life digest
=================  ==========================================================================

Library versions (numpy, torch …) are recorded in the manifest, not keyed: an upgraded
environment does not invalidate finished work.  The functions ``*_inputs_of_*`` rebuild
the inputs from what a dataset or a model records about itself, so an artifact made
outside the study (the shipped datasets and models) is recognised as a stage's output
exactly when its provenance gives the stage's key.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

__all__ = ["stage_key", "canonical", "file_sha256", "turnout_identity", "design_inputs",
           "generate_inputs", "generate_inputs_of_manifest", "adaptive_inputs", "train_inputs",
           "train_inputs_of_model", "validate_inputs", "life_inputs", "report_inputs",
           "round_floats"]


def round_floats(obj: Any, digits: int = 12) -> Any:
    """Floats to ``digits`` significant digits, so a value computed two ways (1 ulp apart)
    keys the same."""
    if isinstance(obj, float):
        return float(f"{obj:.{digits}g}")
    if isinstance(obj, dict):
        return {k: round_floats(v, digits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [round_floats(v, digits) for v in obj]
    return obj


def canonical(obj: Any) -> str:
    return json.dumps(round_floats(obj), sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True, allow_nan=False)


def stage_key(stage: str, inputs: Mapping[str, Any]) -> str:
    """The key of ``stage`` with these ``inputs`` (module notes)."""
    return hashlib.sha256(canonical({"stage": stage, "inputs": inputs}).encode()).hexdigest()


def file_sha256(path: str | Path) -> str:
    from highfidelity.checksums import sha256_file

    return sha256_file(path)


def _point_rail_sha256(path: str | Path | None) -> str | None:
    if path is None:
        from importlib import resources

        data = resources.files("highfidelity.data").joinpath("point_rail.toml").read_bytes()
        return hashlib.sha256(data).hexdigest()
    p = Path(path)
    return file_sha256(p) if p.is_file() else None


def turnout_identity(turnout) -> dict[str, Any]:
    """Every ``Turnout`` key, the point-rail geometry by its content (not its path)."""
    d = turnout.to_dict()
    d.pop("point_geometry_path", None)
    d["point_rail_sha256"] = _point_rail_sha256(turnout.point_geometry_path)
    return d


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[str, str]:
    from highfidelity import __version__
    from highfidelity.lineage import current_numbers_digest

    return __version__, current_numbers_digest()


def _solver_versions() -> dict[str, str]:
    """This solver's version and numbers digest (computed once per process: the sources
    cannot change under a running process).  The key ``solver_source_sha256`` holds
    :func:`highfidelity.lineage.numbers_digest` of the source digest — the source digest
    itself unless a refactor recorded that it gives an earlier solver's numbers (then that
    one's): a stage made by a solver with the same numbers stays done."""
    version, digest = _versions()
    return {"solver_version": version, "solver_source_sha256": digest}


# --------------------------------------------------------------------------- design --
def design_inputs(vehicle_sha256: str, split, law) -> dict[str, Any]:
    from highfidelity.runs.design import DESIGN_FORMAT

    return {"vehicle_sha256": vehicle_sha256, "design": split.to_dict(),
            "input_law": law.to_dict(), "format": DESIGN_FORMAT}


# ------------------------------------------------------------------------- generate --
def generate_inputs(design_digest: str, vehicle_sha256: str, turnout, settings,
                    cycle_floor_mpa: float) -> dict[str, Any]:
    from highfidelity.runs.dataset import DATASET_FORMAT

    return {"design_digest": design_digest, "vehicle_sha256": vehicle_sha256,
            "turnout": turnout_identity(turnout), "solver_settings": dataclasses.asdict(settings),
            "cycle_floor_mpa": float(cycle_floor_mpa), **_solver_versions(),
            "format": DATASET_FORMAT}


def generate_inputs_of_manifest(manifest: Mapping[str, Any]) -> dict[str, Any] | None:
    """:func:`generate_inputs` as a dataset's ``manifest.json`` records them (None when it
    does not record them all)."""
    from highfidelity.geometry.turnout import Turnout
    from highfidelity.lineage import numbers_digest
    from highfidelity.params import ParameterError
    from highfidelity.runs.dataset import DATASET_FORMAT
    from highfidelity.solver.runner import SolverSettings
    from highfidelity.vehicle.model import Vehicle

    from .vehicles import digest

    try:
        design = manifest["design"]["digest"]
        veh = manifest.get("vehicle_sha256") or digest(Vehicle.from_dict(manifest["vehicle"]))
        turnout = Turnout.from_dict(manifest["turnout"])
        settings = SolverSettings(**manifest["solver_settings"])
        return {"design_digest": design, "vehicle_sha256": veh,
                "turnout": turnout_identity(turnout),
                "solver_settings": dataclasses.asdict(settings),
                "cycle_floor_mpa": float(manifest["cycle_floor_mpa"]),
                "solver_version": manifest["solver_version"],
                "solver_source_sha256": numbers_digest(manifest["solver_source_sha256"]),
                "format": manifest.get("format", DATASET_FORMAT)}
    except (KeyError, TypeError, ValueError, ParameterError):
        return None


# ------------------------------------------------------------------------ adaptive --
def adaptive_inputs(vehicle_sha256: str, law, rounds, sur, life_settings, turnout, settings,
                    cycle_floor_mpa: float) -> dict[str, Any]:
    """The inputs of an adaptive design (``[design] adaptive = true``): what decides its
    rounds' designs, runs and round models (the final model is train-surrogate's)."""
    from highfidelity.runs.dataset import DATASET_FORMAT
    from surrogate.adaptive import ADAPTIVE_FORMAT

    return {"vehicle_sha256": vehicle_sha256, "input_law": law.to_dict(),
            "rounds": rounds.to_dict(), "interval_level": sur.interval_level,
            "max_epochs": sur.max_epochs, "targets": _targets(life_settings),
            "turnout": turnout_identity(turnout), "solver_settings": dataclasses.asdict(settings),
            "cycle_floor_mpa": float(cycle_floor_mpa), **_solver_versions(),
            "format": ADAPTIVE_FORMAT, "dataset_format": DATASET_FORMAT}


def only_budget_grew(old: Mapping[str, Any] | None, new: Mapping[str, Any]) -> bool:
    """Whether adaptive inputs ``new`` differ from ``old`` only by a budget at least as
    large: the finished rounds are then the new run's own (each round is a deterministic
    function of the seed and the rounds before it), so the run continues in place."""
    if not isinstance(old, Mapping) or not isinstance(old.get("rounds"), Mapping):
        return False
    a, b = json.loads(canonical(old)), json.loads(canonical(new))
    ob, nb = a["rounds"].pop("budget", None), b["rounds"].pop("budget", None)
    return a == b and isinstance(ob, int) and isinstance(nb, int) and nb >= ob


# -------------------------------------------------------------------------- train --
def _targets(life_settings) -> dict[str, Any]:
    from surrogate.targets import TargetSettings

    return TargetSettings(sn_b_mpa=life_settings.sn_b_mpa, goodman_factor=life_settings.goodman_factor,
                          amplitude=life_settings.amplitude,
                          omission_level_mpa=life_settings.omission_level_mpa).to_dict()


def train_inputs(train_sha256: str, test_sha256: str, n_train: int, sur, life_settings,
                 law, n_calibration: int | None = None) -> dict[str, Any]:
    """The inputs of ``train-surrogate``: ``n_train`` (the training dataset's runs) turns
    the calibration fraction into the number of calibration runs it holds out (two
    fractions giving the same count give the same model); ``n_calibration``: the runs
    the dataset's design names as its calibration runs (an adaptive design's check
    runs), which train-surrogate calibrates on instead (with a fraction > 0)."""
    from surrogate.model import MODEL_FORMAT

    from .config import min_train_runs

    if sur.calibration_fraction <= 0:
        n_cal = 0
    elif n_calibration is not None:
        n_cal = int(n_calibration)
    else:
        n_cal = n_train - min_train_runs(n_train, sur.calibration_fraction)
    return {"train_dataset_sha256": train_sha256, "test_dataset_sha256": test_sha256,
            "trials": sur.trials, "ensemble": sur.ensemble, "seed": sur.seed,
            "n_calibration": n_cal, "interval_level": sur.interval_level if n_cal else None,
            "distill_samples": sur.distill_samples or None, "max_epochs": sur.max_epochs,
            "baselines": sur.baselines, "learning_curve": sur.learning_curve,
            "targets": _targets(life_settings), "input_law": law.to_dict(), "format": MODEL_FORMAT}


def train_inputs_of_model(meta: Mapping[str, Any]) -> dict[str, Any] | None:
    """:func:`train_inputs` as a model's ``model.json`` records them (None when it does not)."""
    from surrogate.targets import TargetSettings

    try:
        ds = meta["datasets"]
        cal = meta.get("calibration")
        student = meta.get("student")
        metrics = meta.get("metrics", {})
        return {"train_dataset_sha256": ds["train"]["sha256"],
                "test_dataset_sha256": ds["test"]["sha256"] if isinstance(ds["test"], dict) else None,
                "trials": int(meta["tuning"]["trials"]), "ensemble": int(meta["n_members"]),
                "seed": int(meta["seed"]),
                "n_calibration": int(cal["n_calibration"]) if cal else 0,
                "interval_level": float(cal["level"]) if cal else None,
                "distill_samples": int(student["distill_samples"]) if student else None,
                "max_epochs": int(meta["train_config"]["max_epochs"]),
                "baselines": "baselines" in metrics, "learning_curve": "learning_curve" in metrics,
                "targets": TargetSettings.from_dict(meta["targets"]).to_dict(),
                "input_law": meta.get("input_law"), "format": meta["format"]}
    except (KeyError, TypeError, ValueError):
        return None


# ------------------------------------------------------------------------ validate --
def validate_inputs(model_digest: str, vehicle_sha256: str, vs, turnout, settings,
                    life_settings) -> dict[str, Any]:
    from ..validate import VALIDATION_FORMAT

    st = life_settings
    return {"model_digest": model_digest, "vehicle_sha256": vehicle_sha256, **vs.to_dict(),
            "turnout": turnout_identity(turnout), "solver_settings": dataclasses.asdict(settings),
            **_solver_versions(),
            "sn": {"survival_levels_pct": list(st.survival_levels_pct), "sn_a_mpa": list(st.sn_a_mpa),
                   "sn_b_mpa": st.sn_b_mpa, "goodman_factor": st.goodman_factor,
                   "cycles_per_passage": st.cycles_per_passage,
                   "omission_level_mpa": st.omission_level_mpa},
            "format": VALIDATION_FORMAT}


# ---------------------------------------------------------------------- life, report --
def life_inputs(model_digests: Mapping[str, str], traffic: Mapping[str, float], life) -> dict[str, Any]:
    from ..life import LIFE_FORMAT

    return {"models": dict(model_digests), "traffic": dict(traffic), **life.to_dict(),
            "format": LIFE_FORMAT}


def report_inputs(model_digests: Mapping[str, str], validation_digests: Mapping[str, str],
                  cfg, compare_life_digest: str | None) -> dict[str, Any]:
    from ..report import REPORT_FORMAT

    rep = cfg.report.to_dict()
    rep.pop("compare_with")
    return {"models": dict(model_digests), "validations": dict(validation_digests),
            "turnout": turnout_identity(cfg.turnout),
            "solver_settings": dataclasses.asdict(cfg.solver), **_solver_versions(),
            "traffic": dict(cfg.traffic), "life_settings": cfg.life.settings.to_dict(),
            "report": rep, "compare_with_life": compare_life_digest, "name": cfg.name,
            "format": REPORT_FORMAT}
