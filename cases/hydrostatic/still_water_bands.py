"""Still water, where the spurious motion is: RMS fluid speed per depth band, u_x / u_z, the
density error, every ``--every`` seconds.

Columns: t, RMS |u| over all fluid, over the top two rows / rows 3-6 / the rows between / the
bottom two rows (mm/s), RMS u_x and u_z (mm/s), the correlation of u_x between neighbouring
columns (+1: smooth in x, -1: alternating columns), the RMS of n/n0 - 1 off the free surface,
the number of free-surface fluid particles. Run from the worktree root::

    OMP_NUM_THREADS=1 python cases/hydrostatic/still_water_bands.py --t-end 8 \\
        --set '{"dt_max": 0.0005}'
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))   # this checkout's solvers/

from cosim.config import build_settings  # noqa: E402
from solvers.mps import MPSSolver, Settings  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.02)
    ap.add_argument("--width", type=float, default=1.6)
    ap.add_argument("--depth", type=float, default=0.3)
    ap.add_argument("--t-end", type=float, default=8.0)
    ap.add_argument("--every", type=float, default=1.0)
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    dp = a.dp
    tab = {"dp": dp, "tank": {"length": a.width, "depth": a.depth, "wall_height": 0.1}}
    tab.update(json.loads(a.set))
    m = MPSSolver(build_settings(Settings, tab))
    m.initialize(0.0)
    fl = np.nonzero(m.kind == 0)[0]
    row = np.rint(-m.pos[fl, 1] / dp - 0.5).astype(int)   # 0 = the top row
    col = np.rint(m.pos[fl, 0] / dp - 0.5).astype(int)
    nrow = row.max() + 1
    print(f"# {a.set}: {fl.size} fluid particles, {nrow} rows")
    print("   t   rms |  top2  r3-6   mid  bot2 |  u_x   u_z | x-corr | n/n0-1 | surface")
    for _ in range(int(round(a.t_end / a.every))):
        m.advance(a.every)
        u = m.vel[fl]
        sp = np.hypot(u[:, 0], u[:, 1])

        def band(sel, sp=sp):
            return 1e3 * np.sqrt(np.mean(sp[sel] ** 2))

        ux = np.zeros((nrow, col.max() + 1))
        ux[row, col] = u[:, 0]
        corr = (ux[:, :-1] * ux[:, 1:]).sum() / max((ux ** 2).sum(), 1e-30)
        inner = ~m.surface[fl]
        dn = (m.ndens[fl][inner] - m.n0) / m.n0
        print(f"{m.time:4.2f} {band(slice(None)):5.1f} | {band(row < 2):5.1f} "
              f"{band((row >= 2) & (row < 6)):5.1f} {band((row >= 6) & (row < nrow - 2)):5.1f} "
              f"{band(row >= nrow - 2):5.1f} | {1e3 * np.sqrt(np.mean(u[:, 0] ** 2)):4.1f} "
              f"{1e3 * np.sqrt(np.mean(u[:, 1] ** 2)):5.1f} | {corr:+.2f}  | "
              f"{np.sqrt(np.mean(dn ** 2)):.4f} | {int(m.surface[fl].sum())}", flush=True)


if __name__ == "__main__":
    main()
