"""Pool-based replay of the adaptive design (issue 22) on the shipped datasets.

No solver run: the acquisition may only pick from the shipped training design (the
"pool", 512 Sobol' points of spread 1.5 + the nominal case per vehicle) and every model is
scored on the shipped held-out test design (128 LHS runs distributed like the inputs).

Per vehicle and seed s (0 … seeds − 1), at every size n of ``--sizes``:

* ``sobol`` — the nominal case and n − 1 consecutive points of the pool's Sobol' sequence
  starting at point 64·s (an aligned block of a scrambled Sobol' sequence is itself a
  low-discrepancy design); 15 % of it held out for the calibration, as
  ``train-surrogate`` does (at random within the tail runs and the rest);
* ``adaptive`` — the same first 65 runs plus ``--check0`` check runs, then rounds of
  ``--batch`` acquired runs (:func:`surrogate.rounds.propose` on the pool's remaining
  points) and ``--check`` check runs; the check runs are drawn from the pool's remaining
  points with probability ∝ p/q (importance resampling: approximately draws from the
  input law p out of the design law q) and are never trained on: they are the calibration
  set (and the fresh check batch of the stopping rule);
* ``full`` — all 513 runs, 15 % held out for the calibration (the shipped recipe).

Every model: the shipped model's tuned configuration (model.json ``train_config``),
``--ensemble`` members, ``--max-epochs`` / ``--patience`` (cheaper than the shipped
training; ``--check-training`` measures what that changes).  Scored on the test design:
critical-section relative error p95 / max (train-surrogate's definition), calibrated 90 %
interval coverage at the critical section, and the default life answer of the vehicle
alone (``frog life --vehicle V`` with the default traffic's count, 2e5 samples, seed 0,
the ensemble mean as central value): median and p1 life in years at 99 and 99.99 %.

    python tools/active_learning_replay.py                 # both vehicles, 5 seeds
    python tools/active_learning_replay.py --vehicles freight --seeds 1 --sizes 80,120

Rows are cached in ``--cache`` (one JSON per line) as they finish, so a killed replay
resumes; the figures go to ``docs/active_learning_replay.json`` (a list ``rows``) and
``docs/active_learning_replay.png``.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

log = logging.getLogger("active_learning_replay")

DEFAULT_SIZES = (80, 120, 160, 200, 240, 280)


def _args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--vehicles", default="passenger,freight")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--sizes", default=",".join(map(str, DEFAULT_SIZES)))
    p.add_argument("--initial", type=int, default=64, help="Sobol' points before the first batch")
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--check0", type=int, default=15, help="check runs with the initial design")
    p.add_argument("--check", type=int, default=8, help="check runs per round")
    p.add_argument("--ensemble", type=int, default=4)
    p.add_argument("--max-epochs", type=int, default=300)
    p.add_argument("--patience", type=int, default=40)
    p.add_argument("--samples", type=int, default=200_000, help="life samples per answer")
    p.add_argument("--designs", default="adaptive,sobol,full")
    p.add_argument("--data", default=str(ROOT / "datasets"))
    p.add_argument("--models", default=str(ROOT / "surrogate" / "models"))
    p.add_argument("--out", default=str(ROOT / "docs" / "active_learning_replay.json"))
    p.add_argument("--plot", default=str(ROOT / "docs" / "active_learning_replay.png"))
    p.add_argument("--cache", default=str(ROOT / "out" / "active_learning_replay"),
                   help="directory of the finished rows, one JSON-lines file per vehicle")
    p.add_argument("--check-training", action="store_true",
                   help="also train seed 0's adaptive and Sobol' designs at --check-size with the "
                        "shipped training (5 members, 800 epochs, patience 100)")
    p.add_argument("--check-size", type=int, default=200)
    p.add_argument("--density-power", type=float, default=None,
                   help="ablation: power of the density weight (default: the library's)")
    p.add_argument("--no-damage", action="store_true", help="ablation: no damage weight")
    p.add_argument("--markdown", action="store_true", help="print the README's tables")
    p.add_argument("--start-offset", type=int, default=0,
                   help="Sobol' blocks start at offset + 64·seed (a development block: 32)")
    return p.parse_args(argv)


# ------------------------------------------------------------------------ the pieces --
class Vehicle:
    """The pool, the test runs, their targets and what the replay needs of the vehicle."""

    def __init__(self, name: str, data: Path, models: Path, samples: int):
        from highfidelity.runs.dataset import load_dataset
        from highfidelity.vehicle.case import nominal_moments
        from surrogate.targets import TargetSettings, build_targets
        from surrogate.train import TrainConfig

        self.name = name
        pool, test = load_dataset(data / name / "train"), load_dataset(data / name / "test")
        meta = json.loads((models / name / "model.json").read_text())
        self.targets = TargetSettings.from_dict(meta["targets"])
        self.base_config = TrainConfig(**meta["train_config"])
        self.x, self.y = pool.inputs, build_targets(pool, self.targets)
        self.ids = pool.case_ids
        if not np.array_equal(self.ids, np.arange(self.ids.size)):
            raise SystemExit(f"{name}: the pool's case ids are not 0 … n−1 in Sobol' order")
        self.spread = float(pool.manifest["design"]["spread"])
        self.x_te, self.y_te = test.inputs, build_targets(test, self.targets)
        self.sections = pool.sections_m
        self.ns = self.sections.size
        self.mean, self.sd = nominal_moments(name)
        self.z = (self.x - self.mean) / self.sd
        self.samples = samples
        self.digest = hashlib.sha256((pool.checksum + test.checksum).encode()).hexdigest()[:16]
        from surrogate.acquisition import log_density_ratio

        self.log_w = log_density_ratio(self.z, self.spread)


def _life(model, veh: Vehicle) -> dict:
    """The default life answer of the vehicle alone with the model's members' mean."""
    from reliability.distributions import InputDistribution
    from reliability.engine import run_life_analysis
    from reliability.life import DEFAULT_TRAFFIC
    from reliability.sn import LifeSettings, TrafficMix

    tm = TrafficMix.parse(DEFAULT_TRAFFIC)
    i = tm.vehicles.index(veh.name)
    tm = TrafficMix.from_counts({veh.name: tm.vehicles_per_day[i]}, {veh.name: tm.gross_tonnes[i]})
    cols = list(range(veh.ns))

    def predict(x):
        return {"peak_stress_mpa": np.ascontiguousarray(model.mean(x, outputs=cols))}

    res = run_life_analysis({veh.name: predict}, {veh.name: InputDistribution.for_vehicle(veh.name)},
                            LifeSettings(), samples=veh.samples, seed=0, traffic=tm,
                            sections_m=veh.sections)
    out = {}
    q = list(res.quantile_probs)
    for li, lv in enumerate(res.levels):
        cs = int(res.critical_section[li])
        key = f"{lv:g}".replace(".", "")
        yrs = tm.life_years(res.life_quantiles[li, cs])
        out[f"median_life_years_{key}"] = float(yrs[q.index(0.5)])
        out[f"p1_life_years_{key}"] = float(yrs[q.index(0.01)])
        out[f"critical_section_m_{key}"] = float(veh.sections[cs])
    return out


def _score(model, veh: Vehicle, fit_rows, cal_rows) -> dict:
    """Test-set errors, the calibrated interval's coverage, the life answer."""
    from surrogate.metrics import section_metrics

    mem = model.members(veh.x_te)
    mean, spread = mem.mean(axis=0), mem.std(axis=0)
    m = section_metrics(veh.y_te[:, :veh.ns], mean[:, :veh.ns], veh.sections)
    crit = int(np.argmax(veh.y_te[:, :veh.ns].mean(axis=0)))
    row = {"critical_p95_rel_error": m["critical_rel_error_p95"],
           "critical_max_rel_error": m["critical_rel_error_max"],
           "rmse_mpa": m["rmse_mpa"], "n_fit": int(len(fit_rows)),
           "n_calibration": int(len(cal_rows)), "critical_section_m": m["critical_section_m"]}
    if model.calibration is not None:
        lo, hi = model.calibration.interval(mean, spread)
        inside = (veh.y_te >= lo) & (veh.y_te <= hi)
        row["interval_coverage"] = float(inside[:, crit].mean())
        row["interval_coverage_all_outputs"] = float(inside.mean())
        row["interval_half_width_critical_mpa"] = float(np.mean(hi[:, crit] - lo[:, crit]) / 2)
    else:
        row["interval_coverage"] = None
    row.update(_life(model, veh))
    return row


def _fit(veh: Vehicle, rows, cal_rows, config, k: int, seed: int):
    from surrogate.rounds import fit_round

    model = fit_round(veh.x[rows], veh.y[rows], config, k=k, seed=seed)
    if len(cal_rows):
        model.calibrate(veh.x[cal_rows], veh.y[cal_rows], level=0.9)
    return model


def _life_x(veh: Vehicle):
    """Input-law samples for the stopping rule's median-life interval (LHS, spread 1)."""
    from highfidelity.runs.design import make_design
    from highfidelity.inputs import INPUT_NAMES

    df = make_design(veh.name, 8192, method="lhs", seed=20260522, include_nominal=False)
    return df[list(INPUT_NAMES)].to_numpy()


def _rules(model, veh: Vehicle, x_life) -> dict:
    from surrogate.rounds import median_life_interval

    if model.calibration is None:
        return {}
    iv = median_life_interval(model, x_life, veh.ns, targets=veh.targets)
    return {"median_life_interval_rel_half_width": iv["rel_half_width"]}


START_OFFSET = 0


def _sobol_fits(n: int, seed: int, n_pool: int) -> bool:
    """Whether seed's aligned block of n − 1 pool points (from 64·seed) lies in the pool:
    with 512 points, seed 4 (from 256) holds at most 257 runs, so its 280-run Sobol' subset
    does not exist and is skipped (the summary counts the seeds of every entry)."""
    return START_OFFSET + 64 * seed + n - 1 <= n_pool - 1


def _sobol_rows(n: int, seed: int, n_pool: int) -> np.ndarray:
    start = START_OFFSET + 64 * seed
    if start + n - 1 > n_pool - 1:
        raise SystemExit(f"sobol: seed {seed} and size {n} run past the pool's {n_pool - 1} points")
    return np.concatenate([[0], 1 + start + np.arange(n - 1)])


def _importance_draw(veh: Vehicle, available: np.ndarray, n: int, rng) -> np.ndarray:
    w = np.exp(veh.log_w[available] - veh.log_w[available].max())
    return rng.choice(available, size=n, replace=False, p=w / w.sum())


def _split(veh: "Vehicle", rows, seed: int):
    """train-surrogate's calibration split: 15 %, tail runs in the design's proportion."""
    from surrogate.conformal import stratified_split

    return stratified_split(veh.z[rows], 0.15,
                            seed=int(np.random.SeedSequence([seed, 15]).generate_state(1)[0]))


# ----------------------------------------------------------------------- the designs --
def replay_sobol(veh, seed, sizes, config, k, x_life, emit):
    for n in sizes:
        if not _sobol_fits(n, seed, len(veh.ids)):
            log.info("sobol n=%d seed %d: skipped (the block runs past the pool)", n, seed)
            continue
        rows = _sobol_rows(n, seed, len(veh.ids))
        fit_i, cal_i = _split(veh, rows, seed)
        model = _fit(veh, rows[fit_i], rows[cal_i], config, k, seed)
        emit({"design": "sobol", "runs": int(n), **_score(model, veh, rows[fit_i], rows[cal_i]),
              **_rules(model, veh, x_life)})


def replay_full(veh, seed, config, k, x_life, emit):
    rows = np.arange(len(veh.ids))
    fit_i, cal_i = _split(veh, rows, seed)
    model = _fit(veh, rows[fit_i], rows[cal_i], config, k, seed)
    emit({"design": "full", "runs": int(rows.size), **_score(model, veh, rows[fit_i], rows[cal_i]),
          **_rules(model, veh, x_life)})


def replay_adaptive(veh, seed, sizes, config, k, x_life, emit, a):
    from surrogate.rounds import check_error, propose

    rng = np.random.default_rng(np.random.SeedSequence([seed, 22]))
    acquired = list(_sobol_rows(a.initial + 1, seed, len(veh.ids)))
    taken = set(acquired)
    checks = list(_importance_draw(veh, np.setdiff1d(np.arange(len(veh.ids)), list(taken)),
                                   a.check0, rng))
    taken |= set(checks)
    check_rule = None
    r = 0
    while True:
        n = len(acquired) + len(checks)
        model = _fit(veh, np.asarray(acquired), np.asarray(checks), config, k, seed)
        if n in sizes:
            emit({"design": "adaptive", "runs": int(n), "round": r,
                  **_score(model, veh, acquired, checks), **_rules(model, veh, x_life),
                  "check_rel_error_p95": check_rule})
        if n + a.batch + a.check > max(sizes):
            return
        avail = np.setdiff1d(np.arange(len(veh.ids)), list(taken))
        kw = {} if a.density_power is None else {"density_power": a.density_power}
        picked, _info = propose(model, veh.x[avail], veh.ns, mean=veh.mean, sd=veh.sd,
                                spread=veh.spread, batch=a.batch, seed=seed * 1000 + r,
                                targets=veh.targets, damage=not a.no_damage, **kw)
        new = [int(i) for i in avail[picked]]
        taken |= set(new)
        avail = np.setdiff1d(np.arange(len(veh.ids)), list(taken))
        fresh = [int(i) for i in _importance_draw(veh, avail, a.check, rng)]
        taken |= set(fresh)
        # the stopping rule's fresh check batch: the model before the batch joined
        ce = check_error(model, veh.x[fresh], veh.y[fresh][:, :veh.ns])
        check_rule = ce["rel_error_p95"]
        acquired += new
        checks += fresh
        r += 1


# ------------------------------------------------------------------------- the output --
def _summary(rows, vehicles):
    """Per vehicle, design and size: mean / min / max over the seeds."""
    out = {}
    keys = ("critical_p95_rel_error", "critical_max_rel_error", "interval_coverage",
            "median_life_years_99", "p1_life_years_99", "median_life_years_9999",
            "p1_life_years_9999")
    for v in vehicles:
        for d in ("adaptive", "sobol", "full"):
            for n in sorted({r["runs"] for r in rows if r["vehicle"] == v and r["design"] == d}):
                sel = [r for r in rows if r["vehicle"] == v and r["design"] == d and r["runs"] == n]
                if not sel:
                    continue
                ent = {"seeds": len(sel)}
                for k in keys:
                    vals = [r[k] for r in sel if r.get(k) is not None]
                    if vals:
                        ent[k] = {"mean": float(np.mean(vals)), "min": float(np.min(vals)),
                                  "max": float(np.max(vals))}
                out.setdefault(v, {}).setdefault(d, {})[str(n)] = ent
    return out


def markdown_tables(summary: dict) -> str:
    """Per vehicle: runs → adaptive | Sobol' (mean over the seeds, [min, max]), and the
    all-runs model."""
    def cell(ent, key, pct):
        e = ent.get(key)
        if e is None:
            return "–"
        f = (lambda v: f"{100 * v:.2f}") if pct else (lambda v: f"{v:.1f}")
        return f"{f(e['mean'])} [{f(e['min'])}, {f(e['max'])}]"

    out = []
    for v, d in summary.items():
        full = next(iter(d.get("full", {}).values()), {})
        out.append(f"\n**{v}** (mean of {full.get('seeds', '?')} seeds [min, max]; all "
                   f"{next(iter(d.get('full', {'?': 0})))} runs: p95 {cell(full, 'critical_p95_rel_error', True)} %, "
                   f"max {cell(full, 'critical_max_rel_error', True)} %, coverage "
                   f"{cell(full, 'interval_coverage', True)} %, median life at 99 % "
                   f"{cell(full, 'median_life_years_99', False)} y)\n")
        out.append("| runs | p95 error %: adaptive | Sobol' | max error %: adaptive | Sobol' | "
                   "90 % coverage at the critical section %: adaptive | Sobol' | "
                   "median life 99 % (years): adaptive | Sobol' |")
        out.append("|---|---|---|---|---|---|---|---|---|")
        for n in sorted(set(d.get("adaptive", {})) | set(d.get("sobol", {})), key=int):
            a, b = d.get("adaptive", {}).get(n, {}), d.get("sobol", {}).get(n, {})
            out.append(f"| {n} | {cell(a, 'critical_p95_rel_error', True)} | {cell(b, 'critical_p95_rel_error', True)} "
                       f"| {cell(a, 'critical_max_rel_error', True)} | {cell(b, 'critical_max_rel_error', True)} "
                       f"| {cell(a, 'interval_coverage', True)} | {cell(b, 'interval_coverage', True)} "
                       f"| {cell(a, 'median_life_years_99', False)} | {cell(b, 'median_life_years_99', False)} |")
    return "\n".join(out)


def _plot(rows, vehicles, path):
    from highfidelity.plots import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(2, len(vehicles), figsize=(5.2 * len(vehicles), 6.4), squeeze=False)
    for c, v in enumerate(vehicles):
        full = [r for r in rows if r["vehicle"] == v and r["design"] == "full"]
        ref_e = np.mean([r["critical_p95_rel_error"] for r in full]) if full else None
        ref_l = np.mean([r["median_life_years_99"] for r in full]) if full else None
        for d, col in (("adaptive", "C3"), ("sobol", "C0")):
            sel = [r for r in rows if r["vehicle"] == v and r["design"] == d]
            ns = sorted({r["runs"] for r in sel})
            for ax, key, scale in ((axes[0, c], "critical_p95_rel_error", 100.0),
                                   (axes[1, c], "median_life_years_99", None)):
                vals = [[r[key] for r in sel if r["runs"] == n] for n in ns]
                if scale is None:
                    vals = [[100 * (x / ref_l - 1) for x in vs] for vs in vals] if ref_l else vals
                else:
                    vals = [[scale * x for x in vs] for vs in vals]
                mean = [np.mean(vs) for vs in vals]
                ax.plot(ns, mean, "o-", color=col, label=d)
                ax.fill_between(ns, [min(vs) for vs in vals], [max(vs) for vs in vals],
                                color=col, alpha=0.15)
        if ref_e is not None:
            e = [100 * r["critical_p95_rel_error"] for r in full]
            axes[0, c].axhspan(min(e), max(e), color="k", alpha=0.12)
            axes[0, c].axhline(100 * ref_e, color="k", lw=0.8, label=f"all {full[0]['runs']} runs")
            axes[1, c].axhspan(-1, 1, color="k", alpha=0.08, label="±1 % of all-runs median")
            l = [100 * (r["median_life_years_99"] / ref_l - 1) for r in full]
            axes[1, c].axhspan(min(l), max(l), color="k", alpha=0.15)
        axes[0, c].set_title(f"{v}: held-out critical-section error p95")
        axes[0, c].set_ylabel("%")
        axes[1, c].set_title(f"{v}: median life at 99 % vs all runs' (mean)")
        axes[1, c].set_ylabel("%")
        axes[1, c].set_xlabel("solver runs used (incl. calibration runs)")
        for ax in axes[:, c]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("pool-based replay: adaptive vs Sobol' subsets (line: mean of the seeds; band: min–max)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    # Long: the replay's loop over vehicles, seeds and designs with its cache, then the outputs.
    global START_OFFSET
    a = _args(argv)
    START_OFFSET = a.start_offset
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    for name in ("surrogate", "optuna", "distributed", "reliability"):
        logging.getLogger(name).setLevel(logging.WARNING)
    vehicles = [v for v in a.vehicles.split(",") if v]
    sizes = sorted(int(s) for s in a.sizes.split(","))
    designs = set(a.designs.split(","))
    cache_dir = Path(a.cache)
    cache_dir.mkdir(parents=True, exist_ok=True)
    done = {}
    for v in vehicles:
        f = cache_dir / f"{v}.jsonl"
        for line in (f.read_text().splitlines() if f.is_file() else []):
            if line.strip():
                r = json.loads(line)
                done[(r["vehicle"], r["design"], r["runs"], r["seed"], r["setup"])] = r
    code = hashlib.sha256(b"".join((ROOT / "surrogate" / m).read_bytes() for m in
                                   ("acquisition.py", "rounds.py", "train.py"))).hexdigest()[:12]
    t0 = time.perf_counter()
    rows = []
    for v in vehicles:
        veh = Vehicle(v, Path(a.data), Path(a.models), a.samples)
        config = veh.base_config.replace(max_epochs=a.max_epochs, patience=a.patience)
        setup = hashlib.sha256(json.dumps(
            [veh.digest, code, config.to_dict(), a.ensemble, a.initial, a.batch, a.check0,
             a.check, a.samples, a.density_power, a.no_damage, a.start_offset],
            sort_keys=True).encode()).hexdigest()[:12]
        cache = cache_dir / f"{v}.jsonl"
        x_life = _life_x(veh)
        for seed in range(a.seeds):
            for d in ("adaptive", "sobol", "full"):
                if d not in designs:
                    continue
                want = ([512 + 1] if d == "full" else
                        [n for n in sizes if d != "sobol" or _sobol_fits(n, seed, len(veh.ids))])
                have = [done.get((v, d, n, seed, setup)) for n in want]
                if all(h is not None for h in have):
                    rows.extend(have)
                    continue
                t1 = time.perf_counter()

                def emit(row, _v=v, _seed=seed, _setup=setup):
                    row = {"vehicle": _v, "seed": _seed, "setup": _setup, **row}
                    rows.append(row)
                    with cache.open("a") as f:
                        f.write(json.dumps(row) + "\n")
                    log.info("%s %s n=%d seed %d: p95 %.2f %% max %.2f %% cov %s median99 %.1f y",
                             _v, row["design"], row["runs"], _seed,
                             100 * row["critical_p95_rel_error"], 100 * row["critical_max_rel_error"],
                             row["interval_coverage"], row["median_life_years_99"])

                if d == "full":
                    replay_full(veh, seed, config, a.ensemble, x_life, emit)
                elif d == "sobol":
                    replay_sobol(veh, seed, sizes, config, a.ensemble, x_life, emit)
                else:
                    replay_adaptive(veh, seed, sizes, config, a.ensemble, x_life, emit, a)
                log.info("%s %s seed %d: %.0f s", v, d, seed, time.perf_counter() - t1)
        if a.check_training:
            old = [r for (vv, _d, _n, _s, st), r in done.items() if vv == v and st == "shipped-training"]
            if len(old) >= 2:
                rows.extend(old)
            else:
                _check_training(veh, a, x_life, rows, cache)
    out = {"format": "frog-fatigue/active-learning-replay/1",
           "command": "python tools/active_learning_replay.py " + " ".join(sys.argv[1:]),
           "settings": {k: getattr(a, k) for k in ("seeds", "initial", "batch", "check0", "check",
                                                     "ensemble", "max_epochs", "patience", "samples")},
           "sizes": sizes, "wall_s": round(time.perf_counter() - t0, 1),
           "rows": [r for r in rows if r.get("training", "replay") == "replay"],
           "summary": _summary([r for r in rows if r.get("training", "replay") == "replay"], vehicles),
           "training_check": [r for r in rows if r.get("training") == "shipped"]}
    Path(a.out).write_text(json.dumps(out, indent=1, allow_nan=False))
    if a.markdown:
        print(markdown_tables(out["summary"]))
    _plot([r for r in rows if r.get("training", "replay") == "replay"], vehicles, a.plot)
    log.info("wrote %s and %s", a.out, a.plot)
    return 0


def _check_training(veh, a, x_life, rows, cache):
    """Seed 0 at ``--check-size`` with the shipped training (bias check of the cheap one)."""
    from surrogate.train import TrainConfig

    config = veh.base_config.replace(max_epochs=TrainConfig().max_epochs,
                                     patience=TrainConfig().patience)
    got = []

    def emit(row):
        if row["runs"] == a.check_size:
            got.append({"vehicle": veh.name, "seed": 0, "setup": "shipped-training",
                        "training": "shipped", **row})

    replay_sobol(veh, 0, [a.check_size], config, 5, x_life, emit)
    replay_adaptive(veh, 0, sorted({a.check_size}), config, 5, x_life, emit, a)
    for row in got:
        rows.append(row)
        with Path(cache).open("a") as f:
            f.write(json.dumps(row) + "\n")
        log.info("shipped training: %s %s n=%d p95 %.2f %%", veh.name, row["design"], row["runs"],
                 100 * row["critical_p95_rel_error"])


if __name__ == "__main__":
    sys.exit(main())
