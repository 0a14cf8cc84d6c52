"""Floating-box throughput (issue 8): particle-steps per second of the MPS upper region of
the seed paper's set-up at full resolution (``cases/floating_box/case_paper.toml``: 5.0 m x
0.25 m above the matching line, dp = 5 mm, plunger, box B 0.32 m x 0.12 m with a free body),
against the same region without the body. Target: >= 400,000 particle-steps/s.

The matching row is held still (u_z = 0; no lower region here): the cost of the MPS step and
of the body (particle placement, load, dynamics) is what is timed.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/floating_box.py --steps 30 --repeat 3
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))   # this checkout's solvers/ first

from cosim.config import build_settings  # noqa: E402
from solvers.mps import MPSSolver, Settings  # noqa: E402


def measure(tab: dict, steps: int, repeat: int,
            dt: float) -> tuple[int, int, float, dict, float]:
    m = MPSSolver(build_settings(Settings, tab))
    m.initialize(0.0)
    m.advance(10 * dt)            # compile and warm up
    nf = int(np.count_nonzero(m.kind == 0))
    best = None
    for _ in range(repeat):
        m.timings.clear()
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            m.advance(dt)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if best is None or wall < best[0]:
            best = (wall, dict(m.timings), cpu)
    return nf, int(m.pos.shape[0]), best[0], best[1], best[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--case", default=str(ROOT / "cases" / "floating_box" / "case_paper.toml"))
    a = ap.parse_args()
    with open(a.case, "rb") as f:
        tab = tomllib.load(f)["solvers"]["upper"]
    tab = {k: v for k, v in tab.items() if k not in ("type", "rank")}
    dt = float(tab.get("dt_max", 1e-3))
    rows = []
    for label, t in (("with body", tab), ("without body",
                                          {k: v for k, v in tab.items() if k != "body"})):
        nf, n, wall, tim, cpu = measure(t, a.steps, a.repeat, dt)
        rows.append((label, nf, n, wall, tim, cpu))
    for label, nf, n, wall, _, cpu in rows:
        print(f"{label:13s}: {nf} fluid particles ({n} with walls), {a.steps} steps of {dt:g} s, "
              f"best of {a.repeat}: {1e3 * wall / a.steps:.1f} ms/step wall, "
              f"{nf * a.steps / wall:,.0f} particle-steps/s (target >= 400,000); CPU "
              f"{1e3 * cpu / a.steps:.1f} ms/step = {nf * a.steps / cpu:,.0f} particle-steps/s")
    stages = sorted(rows[0][4].items(), key=lambda kv: -kv[1])
    print("stages with the body (ms/step): "
          + ", ".join(f"{k} {1e3 * v / a.steps:.1f}" for k, v in stages))
    print(f"the body costs {100 * (rows[0][5] / rows[1][5] - 1):+.1f} % of the step's CPU time "
          f"(same run, noisy machine: compare repeats)")


if __name__ == "__main__":
    main()
