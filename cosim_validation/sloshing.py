"""Sloshing: shallow water in a tank swayed for a few periods, then free; the period of the free
oscillation (of the fluid's horizontal centre of mass, dominated by mode 1) against linear
theory ``omega_1^2 = g k_1 tanh(k_1 h)``, ``k_1 = pi / L`` (cosim.waves.sloshing_frequency).
Like the seed paper's Fig. 1 (shallow water in a swayed tank).

    OMP_NUM_THREADS=1 python -m cosim_validation.sloshing --dp 0.01

It drives the solver itself rather than run a case file through ``cosim.run.Runner``: it reads
the fluid's centre of mass every 0.01 s, which a run file does not hold.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from cosim.config import build_settings
from cosim.validate import Outcome
from cosim.waves import sloshing_frequency, zero_crossings
from solvers.mps import MPSSolver, Settings


def run(dp: float = 0.01, length: float = 1.0, h: float = 0.15, amplitude: float = 0.005,
        cycles: int = 3, free_periods: float = 4.0) -> dict:
    w1 = sloshing_frequency(1, length, h)
    t1 = 2 * math.pi / w1
    s = build_settings(Settings, {
        "dp": dp, "tank": {"length": length, "depth": h, "wall_height": 0.15},
        "sway": {"amplitude": amplitude, "period": t1, "ramp_periods": 1.0,
                 "cycles": float(cycles)}})
    m = MPSSolver(s)
    m.initialize(0.0)
    t_force = cycles * t1
    ts, eta = [], []
    t0 = time.perf_counter()
    while m.time < t_force + free_periods * t1 - 1e-9:
        m.advance(0.01)
        ts.append(m.time)
        eta.append(float(m.pos[m.kind == 0, 0].mean()))
    ts, eta = np.array(ts), np.array(eta)
    free = ts > t_force + 0.25 * t1
    zc = zero_crossings(ts[free], eta[free] - eta[free].mean())
    period = 2 * float(np.mean(np.diff(zc))) if zc.size >= 3 else float("nan")
    return {"T_theory": t1, "T_mps": period, "err": period / t1 - 1,
            "amp": float(np.abs(eta[free] - eta[free].mean()).max()),
            "wall": time.perf_counter() - t0,
            "steps": m.step_count, "n_fluid": m.n_fluid0}


def check(quick: bool, plots: Path) -> Outcome:
    """dp 10 mm, quick and full alike (at 20 mm the 0.15 m depth is not a whole number of
    spacings, which the solver rejects)."""
    r = run(0.01)
    return Outcome({"free period of the centre of mass; linear theory": (
        f"{r['T_mps']:.4f} s; {r['T_theory']:.4f} s ({100 * r['err']:+.2f} %)")},
        abs(r["err"]) <= 0.02, note=f"L = 1 m, h = 0.15 m, dp 10 mm, {r['n_fluid']} fluid")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    a = ap.parse_args()
    r = run(a.dp)
    print(f"sloshing L = 1 m, h = 0.15 m, dp = {a.dp} m ({r['n_fluid']} fluid, {r['steps']} "
          f"steps, {r['wall']:.0f} s): free period {r['T_mps']:.4f} s vs linear theory "
          f"{r['T_theory']:.4f} s ({100 * r['err']:+.2f} %); centre-of-mass amplitude "
          f"{1e3 * r['amp']:.2f} mm")


if __name__ == "__main__":
    main()
