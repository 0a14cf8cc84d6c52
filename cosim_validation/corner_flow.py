"""A layer turned up a wall: the MPS wall pressure against steady potential flow (no gravity).

The impact phase of the Buchner dam break in isolation. A layer h deep moving at U along the
floor reaches the right wall and turns up it; after the start-up the flow at the corner is
steady, and its wall pressure is known exactly
(``cosim_validation.dam_break.corner_wall_pressure``: the speed q U on the wall at height z
follows from ``z = (4h/pi) (artanh q + arctan q)``, and p = (1 - q^2) rho U^2 / 2; the wall
force is the layer's momentum flux rho U^2 h).

Set-up: h = 0.1 m, U = 1 m/s, g = 0, the layer 1.55 m long with its front 0.05 m from the wall
of a tank 1.6 m long; the wall stands 8 m high (the jet rises freely). The pressure of the
right wall's wall particles is averaged over t in [0.55, 1.35] s and compared with the exact
profile over z in [0, 4h]. The front hits at 0.05 s; the steady state takes time to reach up
the wall (at 20 across the mean over 0.25 h/U is within 10 % of steady at z = h after 2 h/U,
at 2h after 3 h/U, at 3h only after 6-8 h/U, rising from below); the layer's tail reaches
the corner after 1.6 s. Printed per resolution: the RMS error of p / (rho U^2 / 2), the wall
force over rho U^2 h, p at z = 0, h, 2h, 3h, and the share of the jet's core (z in [1.5h,
4h], less than 0.6 h from the wall) flagged as free surface (a sound jet has none; a torn one
many).

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python -m cosim_validation.corner_flow \\
        --across 10 20 40 --set '{"wall_slip": true, "shifting": 0.01}'

It drives the solver itself rather than run a case file through ``cosim.run.Runner``: it reads
the wall particles' pressure and the jet's flags after every sub-step, which a run file does
not hold.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from cosim.config import build_settings
from cosim.validate import Outcome
from cosim_validation import pyplot
from cosim_validation.dam_break import corner_wall_pressure, next_substep
from solvers.mps import FLUID, WALL, MPSSolver, Settings

RHO = 1000.0


def run(n_across: int, extra: dict | None = None, h: float = 0.1, speed: float = 1.0,
        length: float = 1.6, gap: float = 0.05, t_end: float = 1.35,
        window: tuple[float, float] = (0.55, 1.35)) -> dict:
    """The corner flow with n_across particles over the layer's depth h; the time-mean wall
    pressure over ``window`` against the exact steady profile (see the module docstring)."""
    dp = h / n_across
    table = {"dp": dp, "g": 0.0,
             "tank": {"length": length, "depth": h, "water_x0": 0.0, "water_x1": length - gap,
                      "wall_height": 8.0}}
    m = MPSSolver(build_settings(Settings, {**table, **(extra or {})}))
    m.initialize(0.0)
    fl = np.flatnonzero(m.kind == FLUID)   # the particles are never reordered
    m.vel[fl, 0] = speed
    wall = np.flatnonzero((m.kind == WALL) & (m.pos[:, 0] > length) & (m.pos[:, 1] > -h))
    wall = wall[np.argsort(m.pos[wall, 1])]
    z = m.pos[wall, 1] + h
    acc = np.zeros(z.size)
    span = 0.0
    flagged = []
    steps = 0
    c0 = time.perf_counter()
    while m.time < t_end - 1e-12:
        dt = next_substep(m, t_end)
        m.advance(dt)
        steps += 1
        if window[0] <= m.time <= window[1] + 1e-12:
            acc += dt * m.p[wall]
            span += dt
            xw = length - m.pos[fl, 0]
            zf = m.pos[fl, 1] + h
            core = (zf > 1.5 * h) & (zf < 4.0 * h) & (xw < 0.6 * h)
            if core.any():
                flagged.append(float(np.mean(m.surface[fl[core]])))
    p = acc / span / (0.5 * RHO * speed ** 2)
    exact = corner_wall_pressure(z, h)
    band = z < 4.0 * h
    return {
        "dp": dp, "n_fluid": int(fl.size), "steps": steps,
        "wall": time.perf_counter() - c0, "z": z, "p": p, "exact": exact,
        "rms": float(np.sqrt(np.mean((p - exact)[band] ** 2))),
        "force": float(np.sum(p[z < 1.0]) * dp * 0.5 / h),   # over rho U^2 h (exact 1)
        "p_at": np.interp(np.array([0.0, 1.0, 2.0, 3.0]) * h, z, p),
        "exact_at": corner_wall_pressure(np.array([0.0, 1.0, 2.0, 3.0]) * h, h),
        "jet_flagged": float(np.mean(flagged)) if flagged else float("nan"),
    }


SETTINGS = {"wall_slip": True, "shifting": 0.05, "shifting_scale": "displacement"}


def check(quick: bool, plots: Path) -> Outcome:
    """``SETTINGS`` at 10, 20 and 40 across (quick: 10; 40 takes about 19 min) with the bounds
    of tests/verification/test_mps_corner_flow.py (those of 20 across for 40)."""
    across = (10,) if quick else (10, 20, 40)
    res = [run(n, SETTINGS) for n in across]
    out, ok = {}, True
    for n, r in zip(across, res, strict=True):
        out[f"{n} across: RMS error of p/(rho U^2/2); force/(rho U^2 h); jet core flagged"] = (
            f"{r['rms']:.3f}; {r['force']:.3f}; {100 * r['jet_flagged']:.1f} %")
        ok &= (r["rms"] <= (0.06 if n == 10 else 0.03) and abs(r["force"] - 1) <= 0.06
               and r["jet_flagged"] < 0.02)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    z = np.linspace(0, 4, 200)
    ax.plot(corner_wall_pressure(z, 1.0), z, "k-", label="exact")
    for n, r in zip(across, res, strict=True):
        ax.plot(r["p"], r["z"] / 0.1, ".", ms=3, label=f"MPS, {n} across")
    ax.set_ylim(0, 4)
    ax.set_xlabel("p / (rho U^2 / 2)")
    ax.set_ylabel("z / h")
    ax.legend()
    fig.tight_layout()
    png = plots / "mps-corner-flow.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return Outcome(out, ok, png, note="h = 0.1 m, U = 1 m/s, g = 0; mean over 5.5-13.5 h/U")

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--across", type=int, nargs="+", default=[10, 20],
                    help="particles over the layer's depth, one run each")
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    extra = json.loads(a.set)
    ex = corner_wall_pressure(np.array([0.0, 1.0, 2.0, 3.0]), 1.0)
    print("exact: p / (rho U^2/2) at z = 0, h, 2h, 3h: " + " ".join(f"{v:.3f}" for v in ex)
          + "; wall force 1 rho U^2 h")
    prev = None
    for n in a.across:
        r = run(n, extra)
        order = ""
        if prev is not None and r["rms"] > 0 and prev["rms"] > 0:
            order = (f", observed order "
                     f"{math.log(prev['rms'] / r['rms']) / math.log(prev['dp'] / r['dp']):.2f}")
        print(f"{n:3d} across ({r['n_fluid']} fluid, {r['steps']} steps, {r['wall']:.0f} s): "
              f"RMS error {r['rms']:.3f}{order}; force {r['force']:.3f}; p at 0, h, 2h, 3h "
              + " ".join(f"{v:.3f}" for v in r["p_at"])
              + f"; jet core flagged {100 * r['jet_flagged']:.1f} %", flush=True)
        prev = r


if __name__ == "__main__":
    main()
