"""How dense is the fluid that reaches Buchner's sensor (diagnostic).

Runs the Buchner set-up (as ``buchner.py``) and prints, every 0.2 in t* = t sqrt(g/H), for the
fluid near the right wall (x > L - 0.3 m, less than 0.3 m above the floor): its volume (number
of particles times dp^2, litres per metre of tank width), the share of it flagged free surface
(p = 0), its mean n/n0, and the P1 probe's p*; and, for the incoming layer, the
mean n/n0 and the interior free-surface flags (particles more than 4 dp below the local top)
per 0.2 m of x, and the rows of the layer beyond x = 1.3 m by height above the floor (mean
horizontal speed, n/n0, share flagged free surface): a layer sliding over a free-slip floor
moves at one speed at every height. A coherent water layer has n/n0 ~ 1 and surface flags only
on its top row.

    OMP_NUM_THREADS=1 python cases/dam_break/buchner_density.py --dp 0.01 --t-end 3.6 \\
        --set '{"sound_speed": 34.3}'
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

from solvers.mps import _kernels as K  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=3.6, help="end time in t*")
    ap.add_argument("--layer-at", type=float, default=2.0, help="t* of the incoming-layer "
                    "table")
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    m = buchner_solver(a.dp, json.loads(a.set))
    s = m.settings
    scale = math.sqrt(G / H)
    rgh = s.rho * G * H
    dp = s.dp
    marks = sorted(set(np.round(np.arange(2.0, a.t_end + 1e-9, 0.2), 6)) | {a.layer_at})
    for ts in marks:
        advance_to(m, ts / scale)
        fl = m.kind == K.FLUID
        x, z = m.pos[:, 0], m.pos[:, 1] + H
        near = fl & (x > L - 0.3) & (z < 0.3)
        nn = float(np.mean(m.ndens[near]) / m.n0) if near.any() else float("nan")
        print(f"t* {ts:.2f}: near the wall {near.sum() * dp * dp * 1e3:5.1f} L/m, "
              f"free surface {int((near & m.surface).sum())}/{int(near.sum())}, mean n/n0 "
              f"{nn:.3f}; probe p* {m.probe_pressure(L, -H + ZP) / rgh:.2f}", flush=True)
        if abs(ts - a.layer_at) < 1e-9:
            for x0 in np.arange(1.2, L - 1e-9, 0.2):
                c = fl & (x >= x0) & (x < x0 + 0.2)
                if c.sum() < 5:
                    continue
                inner = c & (z < z[c].max() - 4 * dp)
                print(f"    layer x {x0:.1f}-{x0 + 0.2:.1f} m: depth (volume) "
                      f"{c.sum() * dp * dp / 0.2:.3f} m, mean n/n0 "
                      f"{np.mean(m.ndens[c]) / m.n0:.3f}, interior surface flags "
                      f"{int((inner & m.surface).sum())}/{int(inner.sum())}", flush=True)
            for lo, hi in ((0, 1), (1, 2), (2, 3), (3, 5), (5, 10)):
                r = fl & (x > 1.3) & (z >= lo * dp) & (z < hi * dp)
                if r.any():
                    print(f"    rows z/dp in [{lo}, {hi}): u {np.mean(m.vel[r, 0]):.2f} m/s, "
                          f"n/n0 {np.mean(m.ndens[r]) / m.n0:.3f}, free surface "
                          f"{np.mean(m.surface[r]):.2f}", flush=True)


if __name__ == "__main__":
    main()
