"""Still water: the spurious fluid speed (max and RMS) vs time in a hydrostatic tank.

Good MPS codes keep still water at a few mm/s; this prints how far from that we are. Settings
of the solver can be overridden as JSON, e.g. ``--set '{"formulation": "plain"}'``.

Run from the repository root::

    OMP_NUM_THREADS=1 python -m cosim_validation.still_water --dp 0.02 --width 0.3 --depth 0.3

It drives the solver itself rather than run a case file through ``cosim.run.Runner``: it reads
the speed of every fluid particle after every output interval, which a run file does not hold.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from cosim.config import build_settings
from solvers.mps import MPSSolver, Settings


def run(dp: float = 0.02, width: float = 0.3, depth: float = 0.3, t_end: float = 0.5,
        every: float = 0.05, settings: dict | None = None, verbose: bool = False) -> list:
    """Return ``[(t, max |u|, rms |u|, (x, z) of the fastest fluid particle), ...]`` at every
    ``every`` seconds (m/s, m)."""
    tab = {"dp": dp, "tank": {"length": width, "depth": depth, "wall_height": 0.1}}
    tab.update(settings or {})
    m = MPSSolver(build_settings(Settings, tab))
    m.initialize(0.0)
    fl = m.kind == 0
    out = []
    for _ in range(int(round(t_end / every))):
        m.advance(every)
        u = np.hypot(m.vel[fl, 0], m.vel[fl, 1])
        j = int(np.argmax(u))
        out.append((m.time, float(u.max()), float(np.sqrt(np.mean(u * u))),
                    tuple(m.pos[fl][j])))
        if verbose:
            t, um, ur, (x, z) = out[-1]
            print(f"t = {t:5.2f} s  max |u| {1e3 * um:7.1f} mm/s  rms {1e3 * ur:7.1f} mm/s  "
                  f"fastest at x = {x:.3f}, z = {z:.3f} m", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.02)
    ap.add_argument("--width", type=float, default=0.3)
    ap.add_argument("--depth", type=float, default=0.3)
    ap.add_argument("--t-end", type=float, default=0.5)
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    run(a.dp, a.width, a.depth, a.t_end, settings=json.loads(a.set), verbose=True)


if __name__ == "__main__":
    main()
