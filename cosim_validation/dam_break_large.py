"""Dam break at the scale of PySPH's ``dam_break_2d`` example: largest particle speed to t = 2 s.

A column 1 m wide and 2 m tall against the left wall of a 4 m tank (H = 2 m); the water
reaches the far wall at about t = 0.67 s and runs up it as a jet. A jet that leaves the water
at speed v rises and falls back at g, so no particle should exceed a few sqrt(g H); the
threshold printed is 4 sqrt(g H) = 17.7 m/s. The walls are ``--wall-height`` above the still
water (12 m keeps the run-up jet inside the domain). dp = 1 / N m with N = ``--across``
particles across the column (whole spacings of 1, 2 and 4 m).

    python -m cosim_validation.dam_break_large --across 66 [--set JSON] [--wall-height 12]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from cosim import SolverDiverged
from cosim.config import build_settings
from solvers.mps import FLUID, MPSSolver, Settings

H, WIDTH, LENGTH, G = 2.0, 1.0, 4.0, 9.81


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--across", type=int, default=66, help="particles across the 1 m column")
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--wall-height", type=float, default=12.0, help="walls above the water, m")
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    dp = WIDTH / a.across
    s = build_settings(Settings, {"dp": dp, "tank": {
        "length": LENGTH, "depth": H, "water_x1": WIDTH, "wall_height": a.wall_height},
        **json.loads(a.set)})
    m = MPSSolver(s)
    m.initialize(0.0)
    limit = 4.0 * math.sqrt(G * H)
    c0, largest, how = time.process_time(), 0.0, f"reached t = {a.t_end} s"
    try:
        while m.time < a.t_end - 1e-9:
            m.advance(0.01)
            v = np.hypot(*m.vel[m.kind == FLUID].T)
            largest = max(largest, float(v.max()))
            if abs(10 * m.time - round(10 * m.time)) < 1e-6:
                print(f"t = {m.time:4.2f} s  largest speed {v.max():6.1f} m/s  "
                      f"above {limit:.1f} m/s: {int((v > limit).sum())}", flush=True)
    except SolverDiverged as exc:
        how = f"stopped at t = {m.time:.3f} s ({exc})"
    print(f"dp {1e3 * dp:.2f} mm, {json.dumps(json.loads(a.set))}: {how}; largest speed "
          f"{largest:.1f} m/s (threshold {limit:.1f}); {time.process_time() - c0:.0f} s CPU")


if __name__ == "__main__":
    main()
