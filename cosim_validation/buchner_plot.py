"""Plot Buchner dam-break wall pressures saved by ``buchner.py --save`` against the references.

Two panels, p* = p/(rho g H) against t* = t sqrt(g/H): at P1 (0.16 m = 0.267 H) the MPS runs,
Buchner's (2002) and Lobovsky et al.'s (2014) experiments and De Courcy et al.'s (2024) 2D
incompressible delta-SPH at H/dp = 400; at 0.06 m (0.1 H) the MPS runs and De Courcy et al.
Grey bands mark the plateau window [3.5, 5].

    OMP_NUM_THREADS=1 python -m cosim_validation.buchner --dp 0.01 --formulation lownoise \
        --set '{"wall_slip": true, "shifting": 0.01}' --save b10
    python -m cosim_validation.buchner_plot b10_lownoise.npz -o buchner_p1.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from cosim_validation.dam_break import (
    DECOURCY,
    decourcy_wall_series,
    lobovsky_wall_series,
    read_csv,
)


def running_mean(ts: np.ndarray, ps: np.ndarray, width: float = 0.05) -> np.ndarray:
    """Running mean of p*(t*) over ``width`` in t* (the smoothing ``buchner.figures`` uses
    before it takes the peak)."""
    k = max(1, int(round(width / np.median(np.diff(ts)))))
    out = np.convolve(ps, np.ones(k) / k, mode="same")
    out[:k // 2], out[len(out) - (k - 1) // 2:] = np.nan, np.nan   # no mean over a cut window
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="NPZ files written by buchner.py --save")
    ap.add_argument("-o", "--output", default="buchner_p1.png")
    a = ap.parse_args()
    runs = []
    for name in a.runs:
        path = Path(name)
        if not path.is_file():
            print(f"buchner_plot: {name}: no such file (write one with buchner.py --save)",
                  file=sys.stderr)
            sys.exit(2)
        runs.append((path.stem, np.load(path)))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    low = min(DECOURCY)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharex=True)
    exp = read_csv("buchner_2002_dambreak_P1.csv")
    ax = axes[0]
    ax.plot(exp[:, 0], exp[:, 1], "ko", ms=3, label="Buchner 2002 (experiment)")
    ax.plot(*lobovsky_wall_series(), "k--", lw=1, label="Lobovsky et al. 2014 (experiment, H/2)")
    ax.plot(*decourcy_wall_series(), "r-", lw=2, label="De Courcy et al. 2024 (δ-SPH, H/400)")
    axes[1].plot(*decourcy_wall_series(low), "r-", lw=2, label="De Courcy et al. 2024")
    for k, (label, d) in enumerate(runs):
        colour = f"C{k}"
        series = [(ax, d["ps"])]
        if f"p_at_{low:g}" in d:
            series.append((axes[1], d[f"p_at_{low:g}"]))
        for axis, p in series:
            axis.plot(d["ts"], p, lw=0.6, color=colour, alpha=0.35)
            axis.plot(d["ts"], running_mean(d["ts"], p), lw=1.5, color=colour,
                      label=f"MPS {label} (0.05 running mean; thin: raw)")
    for k, (ax, title) in enumerate(zip(axes, ("P1, 0.16 m (0.267 H)", f"{low} m (0.1 H)"),
                                        strict=True)):
        ax.axvspan(3.5, 5.0, color="0.9", zorder=0)
        ax.set_xlim(2.0, 6.0)
        ax.set_xlabel("t (g/H)^0.5")
        ax.set_title(title)
        ax.legend(fontsize=8, loc="upper left" if k == 0 else "upper right")
    axes[0].set_ylabel("p / (rho g H)")
    fig.tight_layout()
    fig.savefig(a.output, dpi=120)
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
