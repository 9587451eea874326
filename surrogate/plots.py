"""Figures of a training run: parity, error along the rail, learning curve (PNG, Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from highfidelity.plots import pyplot

__all__ = ["plot_parity", "plot_error_along_rail", "plot_learning_curve", "plot_training"]


_plt = pyplot  # matplotlib on Agg, loaded on call (highfidelity.plots)


def plot_parity(y_test, y_pred, sections_m, critical_section_m, path) -> Path:
    """Predicted vs solver peak stress (all sections grey, the critical one highlighted),
    and the same for the equivalent stress."""
    plt = _plt()
    ns = len(sections_m)
    crit = int(np.argmin(np.abs(np.asarray(sections_m) - critical_section_m)))
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, k, title in ((axes[0], 0, "peak stress"), (axes[1], 1, "damage-equivalent stress")):
        t = y_test[:, k * ns:(k + 1) * ns]
        p = y_pred[:, k * ns:(k + 1) * ns]
        ax.scatter(t.ravel(), p.ravel(), s=4, c="0.6", label="all sections")
        ax.scatter(t[:, crit], p[:, crit], s=12, c="C3",
                   label=f"critical section x = {critical_section_m:.2f} m")
        lo, hi = float(min(t.min(), p.min())), float(max(t.max(), p.max()))
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_xlabel(f"solver {title} (MPa)")
        ax.set_ylabel(f"surrogate {title} (MPa)")
        ax.set_title(f"{title}: held-out runs")
        ax.legend(loc="upper left", fontsize=8)
        ax.set_aspect("equal", adjustable="box")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_error_along_rail(y_test, y_pred, sections_m, r2, path, baselines=None) -> Path:
    """RMSE and R² of peak stress per section along the point rail."""
    plt = _plt()
    x = np.asarray(sections_m)
    ns = x.size
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    err = y_pred[:, :ns] - y_test[:, :ns]
    a1.plot(x, np.sqrt(np.mean(err ** 2, axis=0)), "o-", ms=3, label="network ensemble")
    a1.plot(x, np.percentile(np.abs(err), 95, axis=0), "--", lw=1, label="network |error| p95")
    for name, p in (baselines or {}).items():
        a1.plot(x, np.sqrt(np.mean((p[:, :ns] - y_test[:, :ns]) ** 2, axis=0)), lw=1,
                label=name.replace("_", " "))
    a1.set_ylabel("peak stress RMSE (MPa)")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.plot(x, r2, "o-", ms=3)
    a2.set_ylabel("R² (peak stress)")
    a2.set_xlabel("section x from the point-rail tip (m)")
    a2.set_ylim(max(-0.1, float(np.min(r2)) - 0.02), 1.005)
    a2.axhline(0.99, color="k", lw=0.6, ls=":")
    a2.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_learning_curve(curve: list[dict], path) -> Path:
    """Test RMSE of peak stress against the number of training runs."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    n = [r["n_train"] for r in curve]
    for key in ("network", "gaussian_process", "polynomial_ridge"):
        if key in curve[0]:
            ax.loglog(n, [r[key]["rmse_mpa"] for r in curve], "o-", label=key.replace("_", " "))
    ax.set_xlabel("training runs")
    ax.set_ylabel("test RMSE of peak stress (MPa)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_training(result, out_dir) -> dict[str, str]:
    """All figures of a :class:`surrogate.pipeline.TrainingResult`; returns name → path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rep = result.report
    s = result.model.sections_m
    figs = {
        "parity": plot_parity(result.y_test, result.y_pred, s, rep["critical_section_m"],
                              out / "parity.png"),
        "error_along_rail": plot_error_along_rail(result.y_test, result.y_pred, s,
                                                  rep["metrics"]["r2"], out / "error_along_rail.png",
                                                  result.baseline_pred),
    }
    if rep.get("learning_curve"):
        figs["learning_curve"] = plot_learning_curve(rep["learning_curve"], out / "learning_curve.png")
    return {k: str(v) for k, v in figs.items()}
