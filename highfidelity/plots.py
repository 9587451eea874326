"""PNG figures of the solver's results, and :func:`pyplot`, the one way every figure of the
toolkit loads matplotlib (Agg backend, imported on first use).

Core layer: imports numpy (matplotlib on call).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["pyplot", "plot_passage", "plot_static", "plot_geometry", "profile_title",
           "loaded_extent_m", "axle_groups", "SAME_CURVE_SHARE", "FROG_REGION_M",
           "peak_stress_figure", "load_transfer_figure"]

#: How a wheel profile's name is written for a reader (a profile file keeps its own name).
PROFILE_TITLES = {"lma": "LMA", "lm": "LM", "cone": "conical"}


def profile_title(name: str) -> str:
    """``lma`` → ``LMA``, ``lm`` → ``LM``, ``cone`` → ``conical``; any other name (a
    profile file) as it is."""
    return PROFILE_TITLES.get(str(name).lower(), str(name))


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

    paths["peak_stress"] = _plot_peak_stress(passage, out / "peak_stress.png", title)
    paths["load_transfer"] = _plot_load_transfer(passage, out / "load_transfer.png", title)
    return paths


#: The frog region of the point rail drawn in the peak-stress figure's second panel: the
#: transition from the tip to the full section (1.86 m in the drawing) and a sleeper
#: span or two beyond, where the wheel load passes over.
FROG_REGION_M = (0.0, 3.0)


def loaded_extent_m(passage) -> tuple[float, float]:
    """(x the trailing axle reached, x the leading axle reached): every axle of the
    passage passed the point-rail sections up to the first, the leading axles only those
    up to the second, and no wheel came nearer the sections beyond (the run stops when
    the trailing axle reaches ``trail_end_m``)."""
    ax = np.asarray(passage.axle_x_m)
    return float(ax[-1].min()), float(ax.max())


def _plot_peak_stress(passage, path: Path, title: str) -> str:
    plt = _plt()
    fig = peak_stress_figure(passage, title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)


def peak_stress_figure(passage, title: str):
    """Peak and minimum stress along the point rail where the passage loads it (0 to the
    leading axle's last position; beyond it the peak is that of a wheel that never came),
    the part only the leading axles passed shaded, and the frog region in a second panel."""
    plt = _plt()
    pm = passage.rail_mask("point")
    x = passage.section_x_m[pm]
    order = np.argsort(x)
    xs, peak, low = x[order], passage.peak_stress_mpa[pm][order], passage.min_stress_mpa[pm][order]
    all_axles_m, lead_m = loaded_extent_m(passage)
    keep = xs <= lead_m + 1e-9
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6), gridspec_kw={"width_ratios": [1.6, 1]})
    for ax, sel in ((a1, keep), (a2, keep & (xs >= FROG_REGION_M[0]) & (xs <= FROG_REGION_M[1]))):
        ax.plot(xs[sel], peak[sel], "o-", ms=2.0, lw=1, label="peak (tension)")
        ax.plot(xs[sel], low[sel], "-", lw=0.8, label="minimum")
        ax.axvline(passage.critical_section_m, color="k", lw=0.6, ls="--",
                   label=f"critical section x = {passage.critical_section_m:.2f} m")
        ax.set_xlabel("x from the point-rail tip [m]")
        ax.grid(alpha=0.3)
    if lead_m > all_axles_m:
        a1.axvspan(all_axles_m, min(lead_m, float(xs[keep].max())), color="0.92", lw=0,
                   label="passed by the leading axles only")
    top = float(np.max(peak[keep])) if keep.any() else 1.0
    bottom = float(np.min(low[keep])) if keep.any() else 0.0
    a1.set_ylim(min(0.0, 1.1 * bottom), 1.5 * top)  # room for the legend above the curves
    a2.set_ylim(*a1.get_ylim())
    a1.set_xlim(0.0, float(xs[keep].max()) if keep.any() else 1.0)
    a2.set_xlim(*FROG_REGION_M)
    a1.set_ylabel("rail-bottom stress [MPa]")
    a1.set_title(f"{title}: along the loaded point rail", fontsize=10)
    a2.set_title("the frog region (transfer and transition)", fontsize=10)
    a1.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


#: Axles whose wing-/point-rail force curves differ by no more than this share of the
#: figure's largest force (at every position of the figure: 5 % is about a line width
#: and a half at this size, differences below it do not show) are drawn as one curve.
SAME_CURVE_SHARE = 0.05


def axle_groups(x_by_axle, f_by_axle, *, grid, tol_kn: float) -> list[list[int]]:
    """Group axles whose force curves (force against the axle's own position) agree within
    ``tol_kn`` on ``grid``: [[0, 1, 2, 3]] when all four lie on top of each other."""
    curves = [np.interp(grid, np.asarray(xa), np.asarray(fa), left=np.nan, right=np.nan)
              for xa, fa in zip(x_by_axle, f_by_axle)]
    groups: list[list[int]] = []
    for k, c in enumerate(curves):
        for g in groups:
            d = np.abs(c - curves[g[0]])
            if np.all(np.isnan(d) | (d <= tol_kn)):
                g.append(k)
                break
        else:
            groups.append([k])
    return groups


def _axles_text(g: list[int]) -> str:
    n = [k + 1 for k in g]
    if len(n) == 1:
        return f"axle {n[0]}"
    if n == list(range(n[0], n[-1] + 1)):
        return f"axles {n[0]}–{n[-1]}"
    return "axles " + ", ".join(map(str, n))


def _plot_load_transfer(passage, path: Path, title: str) -> str:
    plt = _plt()
    fig = load_transfer_figure(passage, title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)


def load_transfer_figure(passage, title: str):
    """Wing- and point-rail normal force of the frog-side wheels against each wheel's own
    position: one curve per rail where the axles agree (within :data:`SAME_CURVE_SHARE`
    of the largest force), an axle of its own only where it differs."""
    plt = _plt()
    labels = list(passage.contact_labels)
    lo, hi = -2.0, 4.0
    grid = np.linspace(lo, hi, 601)
    frog = [i for i, lab in enumerate(labels) if lab.endswith(("-wing", "-point"))
            and "-right-" in lab]
    tol = SAME_CURVE_SHARE * float(np.max(passage.normal_force_kn[:, frog])) if frog else 1.0
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for rail, colour, style in (("wing", "C0", "-"), ("point", "C3", "--")):
        axles = [a for a in range(4) if f"axle{a + 1}-right-{rail}" in labels]
        if not axles:
            continue
        xs = [passage.axle_x_m[:, a] for a in axles]
        fs = [passage.normal_force_kn[:, labels.index(f"axle{a + 1}-right-{rail}")] for a in axles]
        for gi, g in enumerate(axle_groups(xs, fs, grid=grid, tol_kn=tol)):
            k = g[0]
            ax.plot(xs[k], fs[k], style, color=colour, lw=1.1 if gi == 0 else 0.8,
                    alpha=1.0 if gi == 0 else 0.7,
                    label=f"{rail} rail, {_axles_text([axles[i] for i in g])}")
    ax.set_xlim(lo, hi)
    ax.set_xlabel("wheel position x [m]")
    ax.set_ylabel("normal force [kN]")
    ax.set_title(f"{title}: wheel load transfer, wing → point rail")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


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
    xs, ss = result.stress_line()  # sections and load points: the max lies on it
    a2.plot(xs, ss * 1e-6, "-", lw=0.9)
    a2.plot(result.sections_m, np.asarray(result.stress_pa) * 1e-6, "o", ms=2)
    lx, ls = result.load_points()
    if lx.size:
        a2.plot(lx, ls * 1e-6, "v", ms=5, color="C3", label="under a wheel load")
        a2.legend(fontsize=8)
    max_pa, max_x = result.max_stress()
    a2.annotate(f"max {max_pa * 1e-6:.1f} MPa at x = {max_x:.3f} m", (max_x, max_pa * 1e-6),
                textcoords="offset points", xytext=(8, -4), fontsize=8)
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
    ax.set_title(f"{result['vehicle']} ({profile_title(result['wheel_profile'])} wheel): rigid "
                 "wheel path over the frog")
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
