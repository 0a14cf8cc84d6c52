"""Where on the right wall the Buchner impact puts its pressure (diagnostic).

Runs the Buchner set-up (as ``buchner.py``) and prints, for windows of t* = t sqrt(g/H) from
2.4 to 5, time means over the sub-steps of: the force per metre of tank width on the right wall
(the wall particles' pressures times dp, wall face above the floor), the depth-integrated
momentum flux of the incoming layer ``rho u^2 h`` (fluid particles with x in [2.8, 3.0] m; for
a layer that is turned upwards at the wall the two agree when the momentum balance holds), and
the mean p* of the wall particles in height bands (P1 is at z = 0.16 m).

    OMP_NUM_THREADS=1 python cases/dam_break/buchner_wall.py --dp 0.01 \\
        --set '{"wall_slip": true, "sound_speed": 34.3}'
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
from common import G, H, L, advance_to, buchner_solver, next_substep  # noqa: E402

from solvers.mps import _kernels as K  # noqa: E402

BANDS = (0.0, 0.04, 0.08, 0.12, 0.2, 0.3, 0.45, 0.6, 1.0)
WINDOWS = ((2.4, 2.8), (2.8, 3.2), (3.2, 3.6), (3.6, 4.0), (4.0, 4.5), (4.5, 5.0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--formulation", default="lownoise", choices=["plain", "lownoise"])
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    m = buchner_solver(a.dp, json.loads(a.set), a.formulation)
    s = m.settings
    dp = s.dp
    scale = math.sqrt(G / H)
    rgh = s.rho * G * H
    zb = np.array(BANDS)
    wall = (m.kind == K.WALL) & (m.pos[:, 0] > L) & (m.pos[:, 0] < L + dp) & (m.pos[:, 1] > -H)
    zw = m.pos[wall, 1] + H
    bands = [(zw >= zb[k]) & (zw < zb[k + 1]) for k in range(len(zb) - 1)]
    print(f"dp = {dp} m, {a.formulation}, {a.set}; P1 at z = 0.16 m", flush=True)
    for t0, t1 in WINDOWS:
        advance_to(m, t0 / scale)
        acc = np.zeros(len(bands))
        force = flux = span = 0.0
        while m.time < t1 / scale - 1e-12:
            h = next_substep(m, t1 / scale)
            m.advance(h)
            pw = m.p[wall]
            acc += h * np.array([pw[b].mean() for b in bands])
            force += h * pw.sum() * dp
            inc = (m.kind == K.FLUID) & (m.pos[:, 0] > 2.8) & (m.pos[:, 0] < 3.0)
            flux += h * s.rho * (m.vel[inc, 0] ** 2).sum() * dp * dp / 0.2
            span += h
        prof = " ".join(f"{zb[k]:.2f}-{zb[k + 1]:.2f}: {acc[k] / span / rgh:.2f}"
                        for k in range(len(bands)))
        print(f"t* {t0:.1f}-{t1:.1f}: wall force {force / span:5.0f} N/m, incoming momentum flux "
              f"{flux / span:5.0f} N/m; wall p* by z (m) {prof}", flush=True)


if __name__ == "__main__":
    main()
