"""Buchner P1 in the impact phase against the steady corner flow of the arriving layer.

Until the water piled at the wall falls back (t* ~ 3.5), the flow at the right wall is a
layer turned up it. If the turn is quasi-steady, the pressure at P1 is the exact corner-flow
pressure (``common.corner_wall_pressure``, checked for the MPS by ``corner_flow.py``) of the
layer that arrives: p1 = rho U^2 / 2 * f(ZP / h). This script prints, in bins of 0.1 in t*:

* the experiment's mean p* at P1;
* the MPS's mean p* at P1 (the probe of ``buchner.py``, averaged over the sub-steps);
* the quasi-steady p* of the MPS's own arriving layer: its depth (fluid area over width) and
  mean speed in x in [L - 0.25, L - 0.15] m, taken 0.2 m / U earlier (the travel time to the
  wall);
* the quasi-steady p* of Ritter's shallow-water layer at the wall.

It also prints where the front (the largest fluid x) is at t* = 1, 1.5, 2 and when it reaches
the wall.

Gravity is left out of the estimate (the jet's hydrostatic head below P1 is rho g (h - ZP) < 0
while the layer is thinner than 0.16 m).

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python cases/dam_break/buchner_quasi_steady.py \\
        --dp 0.01 --set '{"wall_slip": true}'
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
from common import (  # noqa: E402
    ZP,
    G,
    H,
    L,
    W,
    buchner_solver,
    corner_wall_pressure,
    next_substep,
    read_csv,
    ritter,
)

from solvers.mps import _kernels as K  # noqa: E402

X0, X1 = L - 0.25, L - 0.15          # the section where the arriving layer is measured


def quasi_steady(h, u):
    """p* at P1 of the steady corner flow of a layer h deep at speed u (0 where h = 0)."""
    h = np.asarray(h, dtype=float)
    f = np.where(h > 0, corner_wall_pressure(ZP / np.maximum(h, 1e-9), 1.0), 0.0)
    return f * 0.5 * np.asarray(u) ** 2 / (G * H)


def run(dp: float, extra: dict | None, t_star_end: float = 3.6) -> dict:
    m = buchner_solver(dp, extra)
    scale = math.sqrt(G / H)
    out_dt = 0.01 / scale
    ts, p1, hs, us, front = [], [], [], [], []
    while m.time < t_star_end / scale - 1e-12:
        t_out, acc = m.time + out_dt, 0.0
        while m.time < t_out - 1e-12:
            dt = next_substep(m, t_out)
            m.advance(dt)
            acc += dt * np.nan_to_num(m.probe_pressure(L, -H + ZP))
        fl = np.flatnonzero(m.kind == K.FLUID)
        sec = fl[(m.pos[fl, 0] > X0) & (m.pos[fl, 0] < X1)]
        ts.append(m.time * scale)
        p1.append(acc / out_dt / (m.settings.rho * G * H))
        hs.append(sec.size * dp * dp / (X1 - X0))
        us.append(float(m.vel[sec, 0].mean()) if sec.size else 0.0)
        front.append(float(m.pos[fl, 0].max()))
    return {"ts": np.array(ts), "p1": np.array(p1), "h": np.array(hs), "u": np.array(us),
            "front": np.array(front)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    r = run(a.dp, json.loads(a.set))
    ts = r["ts"]
    scale = math.sqrt(G / H)
    # the layer measured at the section reaches the wall (L - 0.2 m upstream) 0.2 m / U later
    lag = np.where(r["u"] > 0.1, 0.2 / np.maximum(r["u"], 0.1), 0.0) * scale
    arrive = np.maximum.accumulate(ts + lag)      # arrival times, kept increasing for interp
    qs_mps = np.interp(ts, arrive, quasi_steady(r["h"], r["u"]))
    hr, ur = ritter(L - W, ts / scale, H)
    qs_ritter = quasi_steady(hr, ur)
    exp = read_csv("buchner_2002_dambreak_P1.csv")
    print(f"dp = {a.dp} m, settings {a.set}")
    hit = ts[np.argmax(r["front"] >= L - a.dp)]
    print("front (largest fluid x), m, at t* = 1.0 / 1.5 / 2.0: "
          + " / ".join(f"{np.interp(t, ts, r['front']):.3f}" for t in (1.0, 1.5, 2.0))
          + f"; within dp of the wall at t* = {hit:.2f}")
    print("   t*   | exp. P1 | MPS P1 | MPS layer h (m), U (m/s), quasi-steady | Ritter h, U, "
          "quasi-steady")
    for b0 in np.arange(2.3, 3.55, 0.1):
        sel = (ts >= b0) & (ts < b0 + 0.1)
        se = (exp[:, 0] >= b0) & (exp[:, 0] < b0 + 0.1)
        pe = exp[se, 1].mean() if se.any() else float("nan")
        print(f"{b0:.1f}-{b0 + 0.1:.1f} | {pe:7.3f} | {r['p1'][sel].mean():6.3f} | "
              f"{np.interp(b0 + 0.05, arrive, r['h']):.3f} "
              f"{np.interp(b0 + 0.05, arrive, r['u']):.2f} {qs_mps[sel].mean():6.3f} | "
              f"{hr[sel].mean():.3f} {ur[sel].mean():.2f} {qs_ritter[sel].mean():6.3f}")


if __name__ == "__main__":
    main()
