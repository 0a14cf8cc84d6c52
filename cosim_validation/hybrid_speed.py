"""Hybrid (MPS above z = -d, linear BEM below) against MPS over the full depth, same dp:
wall-time ratio and free-surface RMS difference.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python -m cosim_validation.hybrid_speed \\
        [--case cases/wave_channel/case_b_coarse.toml] [--t-end 2] [--threads N]

The full-depth run is the same case file with the MPS tank 0.5 m deep on a fixed bottom and no
lower region. Prints the wall time of each, their ratio and the RMS difference of the surface
profiles over x in [0.3, 3.4] m at t_end as % of the full-depth run's wave height there.
"""

from __future__ import annotations

import argparse
import copy
import time
import tomllib
from pathlib import Path

import numpy as np

from cosim.case import case_from_dict
from cosim.validate import Outcome
from cosim_validation import CASES


def full_depth_variant(hybrid: dict) -> dict:
    """The hybrid case (a dict read from its TOML) as MPS over the whole depth: the particle
    tank as deep as the lower region, on a fixed bottom, with no lower region, exchange or
    matching row. The hybrid dict is not changed."""
    full = copy.deepcopy(hybrid)
    depth = full["solvers"]["lower"]["depth"]
    del full["solvers"]["lower"]
    full.pop("exchange", None)
    full["coupling"]["order"] = ["upper"]
    up = full["solvers"]["upper"]
    up["tank"]["depth"] = depth
    up["tank"]["bottom"] = "wall"
    up.pop("matching", None)
    return full


def run(data: dict, xs: np.ndarray) -> tuple[float, np.ndarray, str, str]:
    """Wall time, surface profile at xs, status, and a line of the particle solver's sub-steps,
    particles and CPU time per sub-step by stage."""
    # Stepped here rather than by cosim.run.Runner: the wall time is the figure, and the
    # Runner's records and checkpoints would add their I/O to it.
    case = case_from_dict(data, "benchmark")
    cpl = case.build()
    cpl.initialize(0.0)
    up = cpl.solvers["upper"]
    status = "finished"
    t0 = time.perf_counter()
    try:
        for _ in range(case.case.n_steps):
            cpl.advance(case.case.dt)
    except Exception as exc:      # a diverged run is reported, not hidden
        status = f"stopped: {exc}"
    wall = time.perf_counter() - t0
    n = max(up.step_count, 1)
    stages = ", ".join(f"{k} {1e3 * v / n:.1f}" for k, v in up.cpu_timings.items())
    detail = (f"{up.step_count} sub-steps, {up.pos.shape[0]} particles ({up.m} unknowns); "
              f"CPU ms per sub-step: {stages}")
    return wall, np.array([up.surface_elevation(x) for x in xs]), status, detail


def check(quick: bool, plots: Path) -> Outcome:
    """Case (b) at dp 5 mm, 2 s, on the threads numba has: hybrid against the MPS over the
    full depth (wall-time ratio; no bound)."""
    hyb = tomllib.loads((CASES / "wave_channel" / "case_b.toml").read_text())
    hyb["case"]["t_end"] = 2.0
    xs = np.arange(0.3, 3.4, 0.01)
    w_full, e_full, _, _ = run(full_depth_variant(hyb), xs)
    w_hyb, e_hyb, _, _ = run(hyb, xs)
    ok = np.isfinite(e_full) & np.isfinite(e_hyb)
    rms = float(np.sqrt(np.mean((e_hyb[ok] - e_full[ok]) ** 2)))
    height = float(np.nanmax(e_full) - np.nanmin(e_full))
    return Outcome({"wall time full depth / hybrid; ratio": f"{w_full:.0f} / {w_hyb:.0f} s; "
                    f"{w_full / w_hyb:.2f}", "surface RMS difference at 2 s":
                    f"{100 * rms / height:.1f} % of the height"}, None,
                   note="case_b.toml, dp 5 mm, 2 s")

def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=Path, default=Path("cases/wave_channel/case_b_coarse.toml"))
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--threads", type=int, default=1,
                    help="numba threads for both runs (BLAS stays as the environment says)")
    args = ap.parse_args(argv)
    import numba
    if not 1 <= args.threads <= numba.config.NUMBA_NUM_THREADS:
        ap.error(f"--threads {args.threads}: between 1 and NUMBA_NUM_THREADS "
                 f"({numba.config.NUMBA_NUM_THREADS})")
    numba.set_num_threads(args.threads)
    hyb = tomllib.loads(args.case.read_text())
    hyb["case"]["t_end"] = args.t_end
    full = full_depth_variant(hyb)
    depth = full["solvers"]["upper"]["tank"]["depth"]
    xs = np.arange(0.3, 3.4, 0.01)
    w_full, e_full, s_full, d_full = run(full, xs)
    w_hyb, e_hyb, s_hyb, d_hyb = run(hyb, xs)
    height = float(np.nanmax(e_full) - np.nanmin(e_full))
    ok = np.isfinite(e_full) & np.isfinite(e_hyb)
    rms = float(np.sqrt(np.mean((e_hyb[ok] - e_full[ok]) ** 2)))
    print(f"{args.case}, t_end = {args.t_end} s, {args.threads} numba thread(s)")
    print(f"  MPS full depth ({depth} m): {w_full:.1f} s wall, {s_full}")
    print(f"    {d_full}")
    print(f"  hybrid:                 {w_hyb:.1f} s wall, {s_hyb}")
    print(f"    {d_hyb}")
    print(f"  wall-time ratio full/hybrid {w_full / w_hyb:.2f}")
    print(f"  surface RMS difference {1e3 * rms:.1f} mm = {100 * rms / height:.0f} % of the "
          f"full-depth run's height {1e3 * height:.1f} mm at t = {args.t_end} s")


if __name__ == "__main__":
    main()
