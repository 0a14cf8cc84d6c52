"""Still-water equilibrium of the floating box (issue 8, acceptance 1).

(a) released at its Archimedes draft D: largest draft error and roll over t_end (targets: 2 %
and 0.5 deg over 5 s); (b) released 20 % deeper than its equilibrium (a lighter box at the
same initial draft): the draft oscillates and settles back (target: mean draft over the last
second within 2 %).

Run from the worktree root::

    OMP_NUM_THREADS=1 python cases/floating_box/still_water.py --dp 0.02 --t-end 5
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from common import HERE, box_dims, run, save, table

CASE = "case_still.toml"


def draft_series(res: dict, d: float, z0: float) -> np.ndarray:
    """Draft of the body-frame origin (the waterline centre at rest): D - (z0 + heave)."""
    return d - (z0 + res["body_heave"])


def windows(res: dict, err: np.ndarray, roll: np.ndarray) -> None:
    """The figures over growing windows, beside the fluid's RMS speed: the MPS still water
    itself is not quiet yet (its spurious speed grows, with or without a body)."""
    t = res["t"]
    rms = np.sqrt(2 * res["kinetic_energy"] / (1000.0 * res["volume"]))
    for w in (1.0, 2.0, 3.0, t[-1]):
        sel = t <= w + 1e-9
        print(f"    t <= {w:.1f} s: max |draft/D - 1| {100 * err[sel].max():.2f} %, max |roll| "
              f"{roll[sel].max():.3f} deg; fluid RMS speed at {w:.1f} s "
              f"{1e3 * rms[sel][-1]:.1f} mm/s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.02)
    ap.add_argument("--t-end", type=float, default=5.0)
    ap.add_argument("--deeper", type=float, default=0.2, help="initial extra draft / D")
    ap.add_argument("--only", choices=("a", "b"), default=None)
    ap.add_argument("--set", default="{}", help="solver settings overrides as JSON")
    a = ap.parse_args()
    over = json.loads(a.set)
    base = table(CASE, dp=a.dp, **over)
    bw, d, fb = box_dims(base)
    print(f"box B = {bw} m, D = {d} m, freeboard {fb} m, dp = {a.dp} m (D/dp = {d / a.dp:.1f})")
    if a.only in (None, "a"):
        res = run(table(CASE, dp=a.dp, **over), a.t_end, verbose=True)
        dr = draft_series(res, d, 0.0)
        err = np.abs(dr / d - 1)
        roll = np.degrees(np.abs(res["body_roll"]))
        print(f"(a) at the Archimedes draft, {a.t_end} s: max |draft/D - 1| = "
              f"{100 * err.max():.2f} % (at t = {res['t'][err.argmax()]:.2f} s), mean "
              f"{100 * (dr.mean() / d - 1):+.2f} %; max |roll| = {roll.max():.3f} deg; "
              f"max |sway| = {1e3 * np.abs(res['body_sway']).max():.1f} mm; fluid particles "
              f"inside the body (max) {int(res['body_fluid_inside'].max())}; "
              f"{res['steps']} steps in {res['wall']:.0f} s")
        print(f"    targets: 2 % and 0.5 deg -> {'PASS' if err.max() < 0.02 else 'FAIL'} / "
              f"{'PASS' if roll.max() < 0.5 else 'FAIL'}")
        windows(res, err, roll)
        save(HERE / f"still_a_dp{a.dp:g}.npz", res)
    if a.only in (None, "b"):
        # released 20 % deeper than its equilibrium: the box stays where the fluid lattice
        # fits it (draft D) and is made lighter, M = rho B D / 1.2, so that its Archimedes
        # draft is D / 1.2 (a box moved off the lattice starts with a gap of fluid under it)
        d_eq = d / (1 + a.deeper)
        mass = 1000.0 * bw * d_eq
        res = run(table(CASE, dp=a.dp, body={**over.get("body", {}), "mass": mass},
                        **{k: v for k, v in over.items() if k != "body"}), a.t_end, verbose=True)
        dr = draft_series(res, d, 0.0)
        last = res["t"] >= res["t"][-1] - 1.0
        mean_last = dr[last].mean()
        print(f"(b) released {100 * a.deeper:.0f} % deeper than the equilibrium draft "
              f"D_eq = {d_eq:.4f} m: largest draft after release {dr.max() / d_eq:.3f} D_eq, "
              f"first minimum {dr[res['t'] < 1.0].min() / d_eq:.3f} D_eq at t = "
              f"{res['t'][np.argmin(np.where(res['t'] < 1.0, dr, np.inf))]:.2f} s; over the "
              f"last second mean draft {mean_last / d_eq:.4f} D_eq "
              f"({100 * (mean_last / d_eq - 1):+.2f} %), range {dr[last].min() / d_eq:.4f}.."
              f"{dr[last].max() / d_eq:.4f} D_eq; max |roll| "
              f"{np.degrees(np.abs(res['body_roll'])).max():.3f} deg; inside (max) "
              f"{int(res['body_fluid_inside'].max())}")
        ok = abs(mean_last / d_eq - 1) < 0.02
        print(f"    target: mean of the last second within 2 % of D_eq -> "
              f"{'PASS' if ok else 'FAIL'}")
        save(HERE / f"still_b_dp{a.dp:g}.npz", res)


if __name__ == "__main__":
    main()
