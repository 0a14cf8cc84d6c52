"""Cost of a hybrid's sub-steps from one state: run a case to ``--t0`` once, then for each
variant time ``--steps`` coupling steps from that same state and print the sub-steps, Verlet-list
rebuilds, wall and CPU ms per sub-step, and CPU ms per sub-step by stage.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 NUMBA_NUM_THREADS=2 \\
        python cases/wave_channel/step_costs.py cases/wave_channel/case_b.toml \\
        --t0 2.4 --steps 150 skin=0.3 skin=1.0 threads=1 threads=2

Variants: ``skin=S`` (the MPS Verlet skin in dp; it changes no result, only the cost),
``threads=N`` (numba threads; at most NUMBA_NUM_THREADS), ``blocks=B`` and ``reuse=R`` (the
MPS settings ``amg_blocks`` and ``amg_reuse``; they change the result at the level of the
solver tolerance). A variant may combine them with commas: ``threads=2,blocks=2``. With more
than one thread the CPU time counts the waiting threads too: the wall time per stage is
printed beside it. The exchange's own state (time
integral, filters) is not rolled back between variants, so they start from the same particles
but not the same phi: compare costs, not results.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import time
import tomllib
from pathlib import Path

import numba

from cosim.case import case_from_dict


def _set_skin(up, skin: float) -> None:
    """Give the MPS solver ``up`` a new Verlet skin (the cell grid follows it)."""
    up.settings = dataclasses.replace(up.settings, skin=skin)
    up.rc = up.re_lap + skin * up.settings.dp
    up.cell = up.rc
    up.ncx = int(math.ceil((up.box[1] - up.box[0]) / up.cell)) + 1
    up.ncz = int(math.ceil((up.box[3] - up.box[2]) / up.cell)) + 1
    up._nl = None


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", type=Path)
    ap.add_argument("--t0", type=float, default=2.4, help="time of the common state, s")
    ap.add_argument("--steps", type=int, default=150, help="coupling steps per variant")
    ap.add_argument("--full-depth", action="store_true",
                    help="time the benchmark's full-depth MPS run of the case instead "
                    "(benchmark.py's variant: the MPS tank over the whole depth, no BEM)")
    ap.add_argument("variants", nargs="+", help="skin=S or threads=N")
    args = ap.parse_args(argv)
    variants = []
    for v in args.variants:
        kv = {}
        for part in v.split(","):
            key, _, val = part.partition("=")
            if key not in ("skin", "threads", "blocks", "reuse") or not val:
                ap.error(f"variant {v!r}: use skin=S, threads=N, blocks=B, reuse=R "
                         "(comma-separated)")
            kv[key] = float(val) if key == "skin" else int(val)
        variants.append((v, kv))
    data = tomllib.loads(args.case.read_text())
    if args.full_depth:
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from benchmark import full_depth_variant

        data = full_depth_variant(data)
    data["case"]["t_end"] = args.t0 + args.steps * data["case"]["dt"] + 1.0
    case = case_from_dict(data, str(args.case))
    cpl = case.build()
    cpl.initialize(0.0)
    up, lo = cpl.solvers["upper"], cpl.solvers.get("lower")
    skin0, blocks0, reuse0 = up.settings.skin, up.settings.amg_blocks, up.settings.amg_reuse
    numba.set_num_threads(1)
    for _ in range(int(round(args.t0 / case.case.dt))):
        cpl.advance(case.case.dt)
    st_up = copy.deepcopy(up.save_state())
    st_lo = copy.deepcopy(lo.save_state()) if lo is not None else None
    for v, kv in variants:
        up.restore_state(copy.deepcopy(st_up))
        if lo is not None:
            lo.restore_state(copy.deepcopy(st_lo))
        _set_skin(up, kv.get("skin", skin0))
        up.psolver.blocks = kv.get("blocks", blocks0)
        up.psolver.reuse_steps = kv.get("reuse", reuse0)
        up.psolver.reset()          # the next solve builds the hierarchy (and its blocks)
        numba.set_num_threads(kv.get("threads", 1))
        up.timings, up.cpu_timings = {}, {}
        r0, s0 = up.rebuilds, up.step_count
        w0, c0 = time.perf_counter(), time.process_time()
        for _ in range(args.steps):
            cpl.advance(case.case.dt)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        ns = max(up.step_count - s0, 1)
        stages = ", ".join(f"{k} {1e3 * x / ns:.1f}" for k, x in up.cpu_timings.items())
        walls = ", ".join(f"{k} {1e3 * x / ns:.1f}" for k, x in up.timings.items())
        rest = wall - sum(up.timings.values())
        print(f"{v}: {ns} sub-steps, {up.rebuilds - r0} list rebuilds, wall {1e3 * wall / ns:.1f}"
              f" ms / sub-step, CPU {1e3 * cpu / ns:.1f}; by stage (CPU ms): {stages}; "
              f"(wall ms): {walls}, outside the MPS step {1e3 * rest / ns:.1f}", flush=True)


if __name__ == "__main__":
    main()
