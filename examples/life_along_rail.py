"""Fatigue life along the point rail for the default traffic mix, at the three survival
levels, from the shipped surrogates (runs from any directory after ``pip install``)::

    python examples/life_along_rail.py --out life_along_rail.png [--samples 200000]

Draws the median life (line) and the 1 %–50 % band of the life distribution over random
operating conditions per section, marks the critical section, and prints it with its
median life per level.  Sections where no cycle reaches the omission level (infinite
life) are left out of the plot.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def plot_life(plt, life, samples: int):
    """The figure: per survival level the median life along the rail (line), the
    1 %–50 % band (shaded) and the critical section (triangle); the legend outside the
    axes, right of them, so that it hides no curve."""
    fig, ax = plt.subplots(figsize=(8.6, 4.2))
    for lv, rows in life.groupby("survival_pct"):
        rows = rows[np.isfinite(rows["life_years_p50"])]
        line, = ax.plot(rows["section_m"], rows["life_years_p50"], label=f"{lv:g} % survival: median")
        ax.fill_between(rows["section_m"], rows["life_years_p1"], rows["life_years_p50"],
                        color=line.get_color(), alpha=0.2, lw=0, label=f"{lv:g} %: 1 %–50 % band")
        crit = rows[rows["is_critical_section"]].iloc[0]
        ax.plot([crit["section_m"]], [crit["life_years_p50"]], "v", color=line.get_color(),
                label=f"{lv:g} %: critical section")
        print(f"survival {lv:g} %: critical section x = {crit['section_m']:.2f} m, "
              f"median life {crit['life_years_p50']:.3g} years, 1 % life {crit['life_years_p1']:.3g} years")
    ax.set_yscale("log")
    ax.set_xlabel("distance from the point-rail tip x (m)")
    ax.set_ylabel("fatigue life (years)")
    ax.set_title(f"point-rail life, default traffic mix ({samples:,} samples per vehicle)",
                 fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="life_along_rail.png", help="figure (PNG)")
    ap.add_argument("--samples", type=int, default=200_000, help="Monte Carlo samples per vehicle")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import reliability

    life = reliability.fatigue_life(samples=args.samples, seed=args.seed)
    fig = plot_life(plt, life, args.samples)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)  # out/life.png in a fresh checkout
    fig.savefig(args.out, dpi=120)
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
