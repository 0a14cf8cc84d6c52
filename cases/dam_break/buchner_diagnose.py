"""Which term throws a particle in the Buchner dam break (diagnostic).

Runs the Buchner set-up (as ``buchner.py``) with the default low-noise formulation and, after
every sub-step whose largest velocity change of a fluid particle exceeds ``--kick`` g dt (or
every 500 steps), prints that particle's state and the split of its velocity change into the
corrected pressure gradient, the short-range repulsion and the collision model, with its
pressure p, neighbourhood minimum p_hat, n/n0, free-surface flag and neighbours within re.
The solver's gradient is evaluated by the separate kernels (the reference path; the same
result as the fused one, see tests/unit/test_mps_kernels.py).

    OMP_NUM_THREADS=1 python cases/dam_break/buchner_diagnose.py --dp 0.01 --t-end 5.1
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
from common import G, H, buchner_solver  # noqa: E402

from solvers.mps import _kernels as K  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=5.1, help="end time in t* = t sqrt(g/H)")
    ap.add_argument("--kick", type=float, default=50.0, help="report sub-steps with a "
                    "velocity change above KICK g dt")
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    m = buchner_solver(a.dp, json.loads(a.set))
    s = m.settings
    terms: dict = {}
    base_gradient = m._gradient

    def gradient(phat):
        g = base_gradient(phat)
        ph = K.neighbourhood_minimum(m.pos, m.p, m.kind, *m._nl_n, m.re_n)
        terms["phat"] = ph
        terms["rep"] = K.short_range_repulsion(
            m.pos, s.repulsion * m.p, s.repulsion * ph, m.kind, *m._nl_n, s.dp, m.grad_coef,
            s.repulsion_floor * s.rho * s.g * s.dp, K.DUMMY)
        terms["grad"] = g
        return g

    collision = K.collision

    def collide(*args):
        terms["coll"] = collision(*args)
        return terms["coll"]

    m._gradient = gradient
    K.collision = collide
    scale = math.sqrt(G / H)
    k = 0
    while m.time < a.t_end / scale:
        h = m.max_stable_dt()
        v0 = m.vel.copy()
        m.advance(h)
        k += 1
        fl = np.nonzero(m.kind == K.FLUID)[0]
        dv = np.sqrt(((m.vel - v0)[fl] ** 2).sum(1))
        i = fl[int(np.argmax(dv))]
        if dv.max() <= a.kick * G * h and k % 500:
            continue
        nb = m._nl_n[1][m._nl_n[0][i]:m._nl_n[0][i + 1]]
        r = np.sqrt(((m.pos[nb] - m.pos[i]) ** 2).sum(1))
        near = r < m.re_n
        rep = -terms["rep"][i] * h / s.rho
        grad = -terms["grad"][i] * h / s.rho - rep
        col = terms["coll"][i]
        umax = np.sqrt((m.vel[fl] ** 2).sum(1)).max()
        print(f"step {k} t* {m.time * scale:.3f} dt {h:.2e} s max|u| {umax:.2f} m/s; "
              f"largest kick {dv.max():.2f} m/s on #{i} at ({m.pos[i, 0]:.3f}, "
              f"{m.pos[i, 1]:.3f}) u ({m.vel[i, 0]:.2f}, {m.vel[i, 1]:.2f}) p {m.p[i]:.0f} Pa "
              f"p_hat {terms['phat'][i]:.0f} n/n0 {m.ndens[i] / m.n0:.2f} surface "
              f"{bool(m.surface[i])} neighbours {int(near.sum())} (fluid "
              f"{int((near & (m.kind[nb] == K.FLUID)).sum())}); du: gradient ({grad[0]:.2f}, "
              f"{grad[1]:.2f}) repulsion ({rep[0]:.2f}, {rep[1]:.2f}) collision "
              f"({col[0]:.2f}, {col[1]:.2f})", flush=True)


if __name__ == "__main__":
    main()
