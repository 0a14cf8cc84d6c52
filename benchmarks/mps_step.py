"""MPS throughput: particle-steps per second of the whole step (neighbour search and pressure
solve included) at about 31,000 fluid particles, with the time per stage and the memory per
particle. Target on the 2-core development machine: >= 500,000 particle-steps/s.

Set-up: the shared wave channel's still water, 5.0 m long, 0.155 m deep, dp = 5 mm
(1000 x 31 = 31,000 fluid particles), sub-step 5e-4 s.

    python benchmarks/mps_step.py      (sets OMP/OPENBLAS/MKL_NUM_THREADS=1 unless given)

Prints the best of ``--repeat`` runs of ``--steps`` steps by wall time, and the CPU time of
the same steps (on a machine shared with other jobs the CPU time is the steadier figure; on a
quiet machine the two agree for one thread). The AMG set-up (every ``--amg-reuse`` solves,
100 as in the solver) is included at its average rate: the measured set-up time divided by
that number.
``--reference`` runs the slow reference path (scipy CG with pyamg's cycle, every kernel on
the full neighbour list) for comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import time

# one BLAS thread unless told otherwise (oversubscribed BLAS made CG 15x slower here)
for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from cosim.config import build_settings  # noqa: E402
from solvers.mps import MPSSolver, Settings  # noqa: E402


def state_bytes(m: MPSSolver) -> int:
    arrays = [m.pos, m.vel, m.p, m.kind, m.group, m.column, m.ref, m.surface, m.ndens,
              m._nl[0], m._nl[1], m._nl_pos]
    if m._nl_n is not m._nl:
        arrays += [m._nl_n[0], m._nl_n[1], m._nl_lap[0], m._nl_lap[1]]
    return int(sum(a.nbytes for a in arrays))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--formulation", default="lownoise", choices=["plain", "lownoise"])
    ap.add_argument("--dt", type=float, default=5e-4)
    ap.add_argument("--amg-reuse", type=int, default=None, help="solves per AMG hierarchy "
                    "(default: the solver's, 100)")
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default: "
                    "NUMBA_NUM_THREADS or all cores; they run the particle kernels, and the "
                    "finest level of the solve with --amg-blocks > 1)")
    ap.add_argument("--amg-blocks", type=int, default=None,
                    help="override Settings.amg_blocks (Gauss-Seidel blocks of the solve)")
    ap.add_argument("--reference", action="store_true", help="the reference path")
    ap.add_argument("--set", default="{}", help="other solver settings as JSON, e.g. "
                    "'{\"re_n\": 3.1, \"re_lap\": 4.0}'")
    a = ap.parse_args()
    if a.threads:
        numba.set_num_threads(a.threads)
    tab = {"dp": 0.005, "formulation": a.formulation, "dt_max": a.dt,
           "tank": {"length": 5.0, "depth": 0.155, "wall_height": 0.05}}
    if a.amg_blocks:
        tab["amg_blocks"] = a.amg_blocks
    tab.update(json.loads(a.set))
    s = build_settings(Settings, tab)
    m = MPSSolver(s, reference=a.reference)
    m.initialize(0.0)
    ps = m.psolver
    if a.amg_reuse:
        ps.reuse_steps = a.amg_reuse
    reuse = ps.reuse_steps
    m.advance(10 * a.dt)          # compile and warm up
    nf = int(np.count_nonzero(m.kind == 0))
    # the AMG set-up on the current matrix, timed on its own
    c0 = time.process_time()
    w0 = time.perf_counter()
    ps._rebuild(ps._amg_matrix())
    setup_wall, setup_cpu = time.perf_counter() - w0, time.process_time() - c0
    best = None
    for _ in range(a.repeat):
        m.timings.clear()
        m.cpu_timings.clear()
        iters = []
        r0 = ps.rebuilds
        t0 = time.perf_counter()
        c0 = time.process_time()
        for _ in range(a.steps):
            m.advance(a.dt)
            iters.append(m.last_solve.iterations)
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        if best is None or wall < best[0]:
            best = (wall, cpu, dict(m.timings), dict(m.cpu_timings), float(np.mean(iters)),
                    ps.rebuilds - r0)
    wall, cpu, tim, ctim, it, nreb = best
    # count the set-ups at their average rate, not as they fell in the timed steps
    tim["solve"] = tim.get("solve", 0.0) - nreb * setup_wall
    ctim["solve"] = ctim.get("solve", 0.0) - nreb * setup_cpu
    wall += a.steps * setup_wall / reuse - nreb * setup_wall
    cpu += a.steps * setup_cpu / reuse - nreb * setup_cpu
    tim["amg setup"] = a.steps * setup_wall / reuse
    ctim["amg setup"] = a.steps * setup_cpu / reuse
    mat_bytes = sum(x.nbytes for x in ps._basis) if ps._basis is not None else 0
    amg_bytes = sum(x.nbytes for x in ps._packed) if ps._packed is not None else 0
    n = m.pos.shape[0]
    env = " ".join(f"{k}={os.environ.get(k, '-')}" for k in
                   ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"))
    print(f"{nf} fluid particles ({n} with walls), {a.formulation}"
          f"{', REFERENCE path' if a.reference else ''}, {a.steps} steps, best of {a.repeat}")
    print(f"threads: numba {numba.get_num_threads()} (the particle kernels; the solve's "
          f"finest level in amg_blocks = {s.amg_blocks}), {env}; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"particle-steps/s (fluid particles): {nf * a.steps / wall:,.0f} by wall time, "
          f"{nf * a.steps / cpu:,.0f} by CPU time (target >= 500,000)")
    print(f"time per step: {1e3 * wall / a.steps:.1f} ms wall, {1e3 * cpu / a.steps:.1f} ms CPU; "
          f"mean CG iterations {it:.1f}; neighbour-list rebuilds so far {m.rebuilds}; AMG "
          f"set-up {1e3 * setup_wall:.0f} ms every {reuse} solves")
    print("  stage         wall ms/step      CPU ms/step")
    for k, v in sorted(tim.items(), key=lambda kv: -kv[1]):
        print(f"  {k:12s} {1e3 * v / a.steps:7.2f} {100 * v / wall:5.1f} %   "
              f"{1e3 * ctim.get(k, 0.0) / a.steps:7.2f} {100 * ctim.get(k, 0.0) / cpu:5.1f} %")
    print(f"memory per particle: state + neighbour lists {state_bytes(m) / n:.0f} B; "
          f"PPE matrix {mat_bytes / n:.0f} B (the current one, transient, and the copy the "
          f"AMG hierarchy was built from, kept for restarts, each this size); coarse AMG "
          f"levels {amg_bytes / n:.0f} B")


if __name__ == "__main__":
    main()
