"""PNG figures of the solver's results, and :func:`pyplot`, the one way every figure of the
toolkit loads matplotlib (Agg backend, imported on first use).

Core layer: imports numpy (matplotlib on call).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["pyplot", "plot_passage", "plot_static", "plot_geometry"]


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, no display), imported on call
    so that a command that draws nothing never loads matplotlib."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


_plt = pyplot


def plot_passage(passage, out_dir: str | Path) -> dict[str, str]:
    """Write the three passage figures; returns {name: path}.

    * ``stress_time.png`` — rail-bottom stress history at the critical section
    * ``peak_stress.png`` — peak (and minimum) rail-bottom stress along the point rail
    * ``load_transfer.png`` — wing- vs point-rail normal force of each frog-side wheel
      against the wheel's position
    """
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = passage.meta["case"]
    title = f"{m['vehicle']} at {m['speed_kmh']:.0f} km/h"
    paths = {}

    crit = passage.critical_index
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if crit < passage.stress_mpa.shape[1]:
        ax.plot(passage.time_s, passage.stress_mpa[:, crit], lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("rail-bottom stress [MPa]")
    ax.set_title(f"{title}: point rail at x = {passage.critical_section_m:.2f} m")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths["stress_time"] = str(out / "stress_time.png")
    fig.savefig(paths["stress_time"], dpi=120)
    plt.close(fig)

    pm = passage.rail_mask("point")
    x = passage.section_x_m[pm]
    order = np.argsort(x)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(x[order], passage.peak_stress_mpa[pm][order], "o-", ms=2.5, label="peak (tension)")
    ax.plot(x[order], passage.min_stress_mpa[pm][order], "-", lw=0.8, label="minimum")
    ax.axvline(passage.critical_section_m, color="k", lw=0.6, ls="--")
    ax.set_xlabel("x from the point-rail tip [m]")
    ax.set_ylabel("rail-bottom stress [MPa]")
    ax.set_title(f"{title}: extremes along the point rail")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths["peak_stress"] = str(out / "peak_stress.png")
    fig.savefig(paths["peak_stress"], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    labels = list(passage.contact_labels)
    for axle in range(4):
        for rail, style in (("wing", "-"), ("point", "--")):
            lab = f"axle{axle + 1}-right-{rail}"
            if lab in labels:
                ax.plot(passage.axle_x_m[:, axle], passage.normal_force_kn[:, labels.index(lab)],
                        style, lw=0.8, label=f"axle {axle + 1} on {rail} rail")
    ax.set_xlim(-2, 4)
    ax.set_xlabel("wheel position x [m]")
    ax.set_ylabel("normal force [kN]")
    ax.set_title(f"{title}: wheel load transfer, wing → point rail")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths["load_transfer"] = str(out / "load_transfer.png")
    fig.savefig(paths["load_transfer"], dpi=120)
    plt.close(fig)
    return paths


def plot_static(result, path: str | Path) -> Path:
    """Deflection along every rail and rail-bottom stress along the loaded rail."""
    plt = _plt()
    path = Path(path)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for name, (x, w) in result.deflection.items():
        a1.plot(x, np.asarray(w) * 1e3, lw=0.9, label=name)
    a1.set_ylabel("deflection [mm] (down +)")
    a1.invert_yaxis()
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.plot(result.sections_m, np.asarray(result.stress_pa) * 1e-6, "o-", ms=2)
    a2.set_xlabel("x from the point-rail tip [m]")
    a2.set_ylabel(f"rail-bottom stress, {result.rail} rail [MPa]")
    a2.grid(alpha=0.3)
    a1.set_title(f"static load on the {result.rail} rail at x = {result.position_m:.2f} m")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_geometry(result: dict, out_dir: str | Path, prefix: str = "") -> dict[str, str]:
    """``{prefix}wheel_path.png`` (rigid path of the frog-side wheel and the two rails'
    gaps) and ``{prefix}contact_points.png`` (lateral contact positions on wing and point
    rail) of :func:`highfidelity.contact.frog_geometry.frog_geometry`."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    x = np.asarray(result["x_m"])
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for key, lab, st in (("wheel_path_mm", "wheel path, centred", "-"),
                         ("wheel_path_minus3mm_mm", "wheel path, y = −3 mm", ":"),
                         ("wheel_path_plus3mm_mm", "wheel path, y = +3 mm", "--")):
        ax.plot(x, result[key], st, label=lab)
    ax.plot(x, -np.asarray(result["wing_gap_mm"]), color="0.6", lw=0.8, label="wing rail (−gap)")
    pg = np.array([np.nan if v is None else -v for v in result["point_gap_mm"]])
    ax.plot(x, pg, color="0.3", lw=0.8, label="point rail (−gap)")
    for k in ("transfer_start_x_m", "transfer_end_x_m"):
        if result[k] is not None:
            ax.axvline(result[k], color="r", lw=0.6)
    ax.set_ylim(min(-4.0, float(np.nanmin(result["wheel_path_mm"])) - 0.5), 1.0)
    ax.set_xlabel("x from the point-rail tip [m]")
    ax.set_ylabel("height relative to plain track [mm]")
    ax.set_title(f"{result['vehicle']} ({result['wheel_profile']}): rigid wheel path over the frog")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p1 = out / f"{prefix}wheel_path.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(x, np.asarray(result["wing_contact_y_m"]) * 1e3, label="on the wing rail")
    ax.plot(x, np.asarray(result["point_contact_y_m"]) * 1e3, label="on the point rail")
    ax.set_xlabel("x from the point-rail tip [m]")
    ax.set_ylabel("contact point, lateral from the wheelset centre [mm]")
    ax.set_title("contact points of the centred frog-side wheel")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p2 = out / f"{prefix}contact_points.png"
    fig.savefig(p2, dpi=110)
    plt.close(fig)
    return {"wheel_path": str(p1), "contact_points": str(p2)}
