"""Floating-box throughput: particle-steps per second of the whole
coupled step of the seed paper's set-up at full resolution (``cases/floating_box/case_paper.toml``:
MPS above the matching line d = 0.2525 m with the free box, dp = 5 mm; linear BEM below; the
two exchanges), as ``cosim run`` steps it.

A particle-step is one fluid particle through one MPS sub-step (the case's coupling step of
1 ms is two MPS sub-steps of dt_max = 0.5 ms); the figure is fluid particles x MPS sub-steps
/ wall time of the coupled steps. Stages: the MPS advance (with the body; its own stages
from ``MPSSolver.timings``), the BEM advance, the two exchanges (get interface, transfers,
set interface) and the state copy ``cosim run`` keeps of every step to undo a diverging one
(``--no-keep-last-good``: left out).

Threads: one, for everything, unless ``--threads N``: NUMBA_NUM_THREADS, OMP/OPENBLAS/
MKL_NUM_THREADS are set before numba and numpy load, and threadpoolctl limits the BLAS pools
(``cosim run --threads 1`` does the same). The pools that can run threads: OpenBLAS
(numpy's; 2 threads by default on a 2-core machine), used by the BEM's dense solve/products
each step, and numba's ``prange`` in the MPS kernels and the BEM assembly. The
script prints the pools it finds and the CPU / wall ratio of every stage: ~1.0 for one thread
on an otherwise idle core.

    python benchmarks/floating_box.py --steps 20 --repeat 2
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from pathlib import Path


def _threads_from_argv() -> int:
    for i, a in enumerate(sys.argv):
        if a == "--threads" and i + 1 < len(sys.argv):
            return int(sys.argv[i + 1])
        if a.startswith("--threads="):
            return int(a.split("=", 1)[1])
    return 1


# before numba / numpy load: one thread unless told otherwise
_N = _threads_from_argv()
for _k in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_k] = str(_N)

ROOT = Path(__file__).resolve().parents[1]

import numba  # noqa: E402
import numpy as np  # noqa: E402
from threadpoolctl import threadpool_info, threadpool_limits  # noqa: E402

from cosim.case import case_from_dict  # noqa: E402
from cosim.config import read_toml  # noqa: E402
from cosim.coupling import LOCAL  # noqa: E402


class Clock:
    """Wall and CPU time per stage, by wrapping callables."""

    def __init__(self):
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}

    def wrap(self, key: str, fn):
        def timed(*a, **k):
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                return fn(*a, **k)
            finally:
                self.wall[key] = self.wall.get(key, 0.0) + time.perf_counter() - t0
                self.cpu[key] = self.cpu.get(key, 0.0) + time.process_time() - c0
        return timed

    def clear(self):
        self.wall.clear()
        self.cpu.clear()


def thread_ticks() -> dict[str, int]:
    """CPU clock ticks (user + system) of each OS thread of this process (Linux /proc)."""
    out = {}
    try:
        for t in os.listdir("/proc/self/task"):
            with open(f"/proc/self/task/{t}/stat") as f:
                st = f.read().rsplit(")", 1)[1].split()
            out[t] = int(st[11]) + int(st[12])
    except OSError:   # not Linux
        pass
    return out


def build(case_path: str, body: bool):
    data = read_toml(case_path)
    if not body:
        data["solvers"]["upper"].pop("body", None)
    case = case_from_dict(data, source=case_path)
    c = case.build(LOCAL)
    c.initialize(case.case.t_start)
    return case, c


def measure(case_path: str, body: bool, steps: int, repeat: int, keep: bool, warm: int):
    case, c = build(case_path, body)
    dt = case.case.dt
    up, lo = c.solvers["upper"], c.solvers["lower"]
    clock = Clock()
    up.advance = clock.wrap("MPS advance", up.advance)
    lo.advance = clock.wrap("BEM advance", lo.advance)
    c._run = clock.wrap("exchanges", c._run)

    def step():
        if keep:
            t0, c0 = time.perf_counter(), time.process_time()
            c.save_state()
            clock.wall["state copy"] = clock.wall.get("state copy", 0.0) + time.perf_counter() - t0
            clock.cpu["state copy"] = clock.cpu.get("state copy", 0.0) + time.process_time() - c0
        c.advance(dt)

    for _ in range(warm):          # compile and warm up
        step()
    nf = int(np.count_nonzero(up.kind == 0))
    best = None
    for _ in range(repeat):
        clock.clear()
        up.timings.clear()
        up.cpu_timings.clear()
        n0 = up.step_count
        k0 = thread_ticks()
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            step()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        k1 = thread_ticks()
        main_id = str(threading.get_native_id())
        dk = {t: k1[t] - k0.get(t, 0) for t in k1}
        sub = up.step_count - n0
        if best is None or wall < best["wall"]:
            best = {"wall": wall, "cpu": cpu, "sub": sub, "stages": dict(clock.wall),
                    "threads": len(k1), "other": sum(v for t, v in dk.items() if t != main_id)
                    / max(sum(dk.values()), 1),
                    "stages_cpu": dict(clock.cpu), "mps": dict(up.timings),
                    "mps_cpu": dict(up.cpu_timings)}
    best.update(nf=nf, n=int(up.pos.shape[0]), n_bem=int(getattr(lo, "n_nodes", 0) or 0),
                dt=dt)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20, help="coupled steps per repeat")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--warm", type=int, default=5, help="coupled steps before timing")
    ap.add_argument("--threads", type=int, default=1, help="numba and BLAS threads")
    ap.add_argument("--case", default=str(ROOT / "cases" / "floating_box" / "case_paper.toml"))
    ap.add_argument("--without-body", action="store_true",
                    help="also time the same hybrid without the body")
    ap.add_argument("--no-keep-last-good", action="store_true",
                    help="leave out the per-step state copy of cosim run")
    a = ap.parse_args()
    threadpool_limits(limits=a.threads)
    numba.set_num_threads(a.threads)
    pools = [f"{p['internal_api']} {p['num_threads']}" for p in threadpool_info()]
    print(f"threads: numba {numba.get_num_threads()} (layer {numba.config.THREADING_LAYER}), "
          f"BLAS/OpenMP pools: {', '.join(pools) or 'none'}; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rows = [("with body", measure(a.case, True, a.steps, a.repeat, not a.no_keep_last_good,
                                  a.warm))]
    if a.without_body:
        rows.append(("without body", measure(a.case, False, a.steps, a.repeat,
                                             not a.no_keep_last_good, a.warm)))
    for label, r in rows:
        ps = r["nf"] * r["sub"]
        print(f"{label}: {r['nf']} fluid particles ({r['n']} MPS particles with walls and "
              f"body), {a.steps} coupled steps of {r['dt']:g} s = {r['sub']} MPS sub-steps, best "
              f"of {a.repeat}: {1e3 * r['wall'] / a.steps:.1f} ms per coupled step wall, "
              f"**{ps / r['wall']:,.0f} particle-steps/s by wall time** (target >= 400,000); "
              f"CPU {1e3 * r['cpu'] / a.steps:.1f} ms = {ps / r['cpu']:,.0f} particle-steps/s "
              f"(CPU / wall {r['cpu'] / r['wall']:.2f}); {r['threads']} OS threads, "
              f"{100 * r['other']:.0f} % of the CPU time on threads other than the main one")
        acc = sum(r["stages"].values())
        st = sorted(r["stages"].items(), key=lambda kv: -kv[1])
        print("  stages (ms per coupled step, wall [CPU/wall]): " + ", ".join(
            f"{k} {1e3 * v / a.steps:.1f} [{r['stages_cpu'][k] / max(v, 1e-12):.2f}]"
            for k, v in st) + f", rest {1e3 * (r['wall'] - acc) / a.steps:.1f}")
        mst = sorted(r["mps"].items(), key=lambda kv: -kv[1])
        print("  MPS stages (ms per coupled step, wall): " + ", ".join(
            f"{k} {1e3 * v / a.steps:.1f}" for k, v in mst))
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
