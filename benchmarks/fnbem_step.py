"""Time of one RK4 step of the fully nonlinear BEM tank against the number of boundary nodes.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/fnbem_step.py [--repeat 5]

The shared channel (5 m, h = 0.5 m, plunger box, beach): free-surface, bottom and wall element
counts in the ratio 4:2:1, scaled to N ~ 250, 500, 1000 nodes. A step is four boundary-value
problems: four assemblies of the influence matrices (shared kernel) and, with linear_solver =
"reuse", iterative refinement with a kept LU (renewed now and then). Prints the best of
``--repeat`` steps (on a shared machine take the best) and the parts of one stage.
"""

from __future__ import annotations

import argparse
import os
import time

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from cosim.config import build_settings  # noqa: E402
from solvers.fnbem import FNBEMSolver, Settings, _bem, _kernels  # noqa: E402


def tank(nf: int, mode: str) -> FNBEMSolver:
    s = build_settings(Settings, {
        "length": 5.0, "depth": 0.5, "linear_solver": mode,
        "mesh": {"free_surface": nf, "bottom": nf // 2, "walls": nf // 4, "wall_grading": 4.0,
                 "body": 8},
        "wavemaker": {"kind": "plunger", "amplitude": 0.03, "period": 1.0},
        "beach": {"x_start": 3.5, "x_end": 5.0}})
    sv = FNBEMSolver(s, "bench")
    sv.initialize(0.0)
    return sv


def best(f, repeat):
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return min(out)


def parts(b, repeat):
    """Best times of one assembly (shared kernel), one mixed-system build, one LU."""
    n = b.nodes.shape[0]
    t_asm = best(lambda: _bem.influence_matrices(b.nodes, b.elements), repeat)
    G, H = _bem.influence_matrices(b.nodes, b.elements)
    phi = np.zeros(n)
    t_sys = best(lambda: _kernels.mixed_system(G, H, b.dirichlet, phi, b.qn, b.pairs), repeat)
    A, _ = _kernels.mixed_system(G, H, b.dirichlet, phi, b.qn, b.pairs)
    t_lu = best(lambda: sla.lu_factor(A), repeat)
    return n, t_asm, t_sys, t_lu


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args(argv)
    print(f"{'N':>5} {'step reuse':>11} {'step direct':>12} {'assembly':>9} {'system':>7} "
          f"{'LU':>7}   (seconds, best of {args.repeat})")
    for nf in (125, 250, 500):
        sv = tank(nf, "reuse")
        sv.advance(0.005)  # compile / warm up
        t_reuse = best(lambda sv=sv: sv.advance(0.005), args.repeat)
        sd = tank(nf, "direct")
        sd.advance(0.005)
        t_direct = best(lambda sd=sd: sd.advance(0.005), args.repeat)
        n, t_asm, t_sys, t_lu = parts(sv._current().bnd, args.repeat)
        print(f"{n:5d} {t_reuse:11.4f} {t_direct:12.4f} {t_asm:9.4f} {t_sys:7.4f} {t_lu:7.4f}"
              f"   step/assembly = {t_reuse / t_asm:.1f}")
    print("An RK4 step needs four assemblies: step/assembly near 4 means the shared kernel's "
          "assembly is the whole cost.")


if __name__ == "__main__":
    main()
