"""Energy of the Buchner dam break's fluid (diagnostic).

Runs the Buchner set-up (as ``buchner.py``) and prints every 0.25 in t* = t sqrt(g/H): the
fluid's kinetic plus potential energy relative to the start (inviscid flow keeps it until the
return wave breaks; a drag of the walls loses it), the largest particle speed and the height
of the highest particle above the floor (the run-up jet).

    OMP_NUM_THREADS=1 python cases/dam_break/buchner_energy.py --dp 0.02 --set '{"wall_slip": true}'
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
from common import G, H, advance_to, buchner_solver  # noqa: E402

from solvers.mps import _kernels as K  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.02)
    ap.add_argument("--t-end", type=float, default=4.0, help="end time in t*")
    ap.add_argument("--formulation", default="lownoise", choices=["plain", "lownoise"])
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    m = buchner_solver(a.dp, json.loads(a.set), a.formulation)
    s = m.settings
    scale = math.sqrt(G / H)
    mass = s.rho * s.dp * s.dp
    fl = m.kind == K.FLUID

    def energy() -> float:
        return float(0.5 * mass * (m.vel[fl] ** 2).sum() + mass * G * (m.pos[fl, 1] + H).sum())

    e0 = energy()
    print(f"dp = {s.dp} m, {a.formulation}, {a.set}: E0 = {e0:.1f} J/m", flush=True)
    for ts in np.arange(0.5, a.t_end + 1e-9, 0.25):
        advance_to(m, ts / scale)
        speed = np.hypot(m.vel[fl, 0], m.vel[fl, 1])
        print(f"t* {ts:.2f}: energy {100 * (energy() / e0 - 1):+5.1f} %, max speed "
              f"{speed.max():4.1f} m/s, highest particle {m.pos[fl, 1].max() + H:.2f} m",
              flush=True)


if __name__ == "__main__":
    main()
