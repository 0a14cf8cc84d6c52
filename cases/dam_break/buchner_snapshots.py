"""Pictures of the Buchner impact near the right wall (diagnostic).

Runs the Buchner set-up (as ``buchner.py``) and draws, at the given t* = t sqrt(g/H), the
particles within ``--width`` of the right wall: fluid coloured by p* = p/(rho g H) (free-surface
particles ringed in red), wall particles as squares, P1's height as a line. Each time is reached
in equal sub-steps (no sliver step, whose pressure would be that of a step of a different
length), and the title gives the P1 probe at that sub-step. It also prints, at each time, the
fluid in the band z = 0.1-0.25 m next to the wall (count, mean velocity, share flagged) and the
depth and speed of the incoming layer at x = 2.8-2.9 m; with ``--profile`` also the wall
particles' pressure and the fluid next to the wall by height.

    OMP_NUM_THREADS=1 python cases/dam_break/buchner_snapshots.py --dp 0.01 \\
        --set '{"wall_slip": true}' --times 2.3 2.5 2.7 2.9 3.2 3.6 -o impact.png
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))   # this checkout's solvers/
from common import ZP, G, H, L, advance_to, buchner_solver  # noqa: E402


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--formulation", default="lownoise", choices=["plain", "lownoise"])
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    ap.add_argument("--times", type=float, nargs="+", default=[2.3, 2.5, 2.7, 2.9, 3.2, 3.6])
    ap.add_argument("--width", type=float, default=0.6, help="m of the tank left of the wall")
    ap.add_argument("--height", type=float, default=0.65, help="m above the floor")
    ap.add_argument("--profile", action="store_true",
                    help="also print, in 2 cm bands of height up to 0.26 m, the wall "
                    "particles' p* and the fluid within 3 cm of the wall (p*, n/n0, flagged, w)")
    ap.add_argument("-o", "--output", default="buchner_snapshots.png")
    a = ap.parse_args()
    m = buchner_solver(a.dp, json.loads(a.set), a.formulation)
    scale = math.sqrt(G / H)
    rgh = m.settings.rho * G * H
    cols = min(3, len(a.times))
    rows = math.ceil(len(a.times) / cols)
    fig, axs = plt.subplots(rows, cols, figsize=(5 * cols, 4.5 * rows), squeeze=False)
    art = None
    for ax, ts in zip(list(axs.flat)[:len(a.times)], a.times, strict=True):
        advance_to(m, ts / scale)
        x, z = m.pos[:, 0], m.pos[:, 1] + H
        near = (x > L - a.width) & (z < a.height + 0.05)
        ps = m.p / rgh
        fl = near & (m.kind == 0)
        art = ax.scatter(x[fl], z[fl], c=ps[fl], s=6, cmap="viridis", vmin=0, vmax=1.5)
        fs = fl & m.surface
        ax.scatter(x[fs], z[fs], facecolors="none", edgecolors="r", s=14, lw=0.5)
        w = near & (m.kind == 1)
        ax.scatter(x[w], z[w], c=ps[w], s=6, marker="s", cmap="viridis", vmin=0, vmax=1.5)
        ax.axhline(ZP, color="k", lw=0.5)
        p1 = float(np.nan_to_num(m.probe_pressure(L, -H + ZP))) / rgh
        ax.set_title(f"t* = {ts:g}   P1 probe p* = {p1:.2f}")
        ax.set_aspect("equal")
        ax.set_xlim(L - a.width, L + 0.05)
        ax.set_ylim(-0.02, a.height)
        band = fl & (x > L - 0.1) & (z > 0.1) & (z < 0.25)
        inc = fl & (x > 2.8) & (x < 2.9)
        line = f"t* = {ts:g}: P1 p* {p1:.2f}"
        if band.any():
            line += (f"; wall band z = 0.1-0.25 m: {int(band.sum())} fluid, w "
                     f"{m.vel[band, 1].mean():.2f} m/s, u {m.vel[band, 0].mean():.2f} m/s, "
                     f"{100 * m.surface[band].mean():.0f} % flagged")
        if inc.any():
            line += (f"; incoming at x = 2.8-2.9 m: top {z[inc].max():.3f} m, "
                     f"u {m.vel[inc, 0].mean():.2f} m/s")
        print(line, flush=True)
        if a.profile:
            for z0 in np.arange(0.0, 0.259, 0.02):
                wb = (m.kind == 1) & (x > L) & (z >= z0) & (z < z0 + 0.02)
                fb = (m.kind == 0) & (x > L - 0.03) & (z >= z0) & (z < z0 + 0.02)
                pw = ps[wb].mean() if wb.any() else float("nan")
                row = f"    z {z0:.2f}-{z0 + 0.02:.2f} m: wall p* {pw:5.2f}"
                if fb.any():
                    row += (f" | fluid {int(fb.sum()):3d}: p* {ps[fb].mean():5.2f}, n/n0 "
                            f"{m.ndens[fb].mean() / m.n0:4.2f}, flagged "
                            f"{100 * m.surface[fb].mean():3.0f} %, w {m.vel[fb, 1].mean():5.2f}")
                print(row, flush=True)
    for ax in list(axs.flat)[len(a.times):]:
        ax.set_visible(False)
    fig.colorbar(art, ax=axs, shrink=0.6, label="p / (rho g H)")
    fig.savefig(a.output, dpi=80)
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
