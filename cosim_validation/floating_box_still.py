"""Still-water equilibrium of the floating box (Archimedes).

(a) released at its Archimedes draft D: largest draft error and roll over 5 s (targets: 2 %
and 0.5 deg); (b) released 20 % deeper than its equilibrium (a lighter box at the same initial
draft): the draft oscillates and settles back (target: mean draft over the last second within
2 %; run for 10 s, the box needs ~8 s to settle in this closed tank). Tank ``case_still.toml``:
0.6 m x 0.3 m, dp 10 mm.

The draft is measured from the water level away from the body (``level``: the mean of the
solver's free-surface elevation over every column clear of the body and the end walls), not
from z = 0: when the box of (b) rises by D - D_eq the level falls by B (D - D_eq) / L (5.3 mm,
8 % of D_eq, in this 0.6 m tank), and the particle surface itself rises slowly in still water
(about 0.2 dp over 6 s at dp 10 mm, with or without a body, while the interior number density
stays at n0); the box follows the water it floats in. The draft from z = 0 is printed beside.

Run from the repository root::

    OMP_NUM_THREADS=1 python -m cosim_validation.floating_box_still      # dp 10 mm, 5 s / 10 s
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cosim.validate import Outcome
from cosim_validation.floating_box import box_dims, run, table

CASE = "case_still.toml"


def level_columns(tab: dict, beam: float, dp: float) -> np.ndarray:
    """x of the columns where the water level is read: every dp across the tank, clear of
    the end walls and of the body by a spacing."""
    x = np.arange(dp, tab["tank"]["length"] - 0.5 * dp, dp)
    xb = tab["body"]["position"][0]
    return x[np.abs(x - xb) > 0.5 * beam + dp]


def drafts(res: dict, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Draft of the body-frame origin (the waterline centre at rest) below the water level
    and below z = 0: D - heave + level, D - heave."""
    from_zero = d - res["body_heave"]
    return from_zero + res["level"], from_zero


def windows(res: dict, err: np.ndarray, roll: np.ndarray) -> None:
    """The figures over growing windows, beside the fluid's RMS speed."""
    t = res["t"]
    rms = np.sqrt(2 * res["kinetic_energy"] / (1000.0 * res["volume"]))
    for w in (1.0, 2.0, 3.0, t[-1]):
        sel = t <= w + 1e-9
        print(f"    t <= {w:.1f} s: max |draft/D - 1| {100 * err[sel].max():.2f} %, max |roll| "
              f"{roll[sel].max():.3f} deg; fluid RMS speed at {w:.1f} s "
              f"{1e3 * rms[sel][-1]:.1f} mm/s")


def check(quick: bool, plots: Path) -> Outcome:
    """(a) at the Archimedes draft, 5 s (quick: 2 s), and in the full version (b) released
    20 % deeper, 10 s; dp 10 mm; the targets of the module docstring."""
    dp = 0.01
    base = table(CASE, dp=dp)
    bw, d, _ = box_dims(base)
    cols = level_columns(base, bw, dp)
    t_a = 2.0 if quick else 5.0
    res = run(base, t_a, level_x=cols)
    dr, _ = drafts(res, d)
    err = float(np.abs(dr / d - 1).max())
    roll = float(np.degrees(np.abs(res["body_roll"])).max())
    out = {f"(a) at the Archimedes draft, {t_a:g} s: max draft error; max roll; fluid inside":
           f"{100 * err:.2f} %; {roll:.3f} deg; {int(res['body_fluid_inside'].max())}"}
    ok = err < 0.02 and roll < 0.5
    if not quick:
        d_eq = d / 1.2
        tab = table(CASE, dp=dp, body={"mass": 1000.0 * bw * d_eq})
        res = run(tab, 10.0, level_x=cols)
        dr, _ = drafts(res, d)
        last = res["t"] >= res["t"][-1] - 1.0
        mean = float(dr[last].mean() / d_eq)
        out["(b) released 20 % deeper, 10 s: last-second mean draft / D_eq; range"] = (
            f"{mean:.4f} ({100 * (mean - 1):+.2f} %); {dr[last].min() / d_eq:.3f}-"
            f"{dr[last].max() / d_eq:.3f}")
        ok &= abs(mean - 1) < 0.02
    return Outcome(out, ok, note=f"case_still.toml, dp 10 mm, B {bw} m, D {d} m")

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=5.0, help="(a): simulated time, s")
    ap.add_argument("--t-end-b", type=float, default=10.0, help="(b): simulated time, s")
    ap.add_argument("--deeper", type=float, default=0.2, help="initial extra draft / D")
    ap.add_argument("--only", choices=("a", "b"), default=None)
    ap.add_argument("--set", default="{}", help="solver settings overrides as JSON")
    a = ap.parse_args()
    over = json.loads(a.set)
    base = table(CASE, dp=a.dp, **over)
    bw, d, fb = box_dims(base)
    print(f"box B = {bw} m, D = {d} m, freeboard {fb} m, dp = {a.dp} m (D/dp = {d / a.dp:.1f}); "
          f"tank {base['tank']['length']} m, body at x = {base['body']['position'][0]} m")
    cols = level_columns(base, bw, a.dp)
    if a.only in (None, "a"):
        res = run(base, a.t_end, verbose=True, level_x=cols)
        dr, dr0 = drafts(res, d)
        err, err0 = np.abs(dr / d - 1), np.abs(dr0 / d - 1)
        roll = np.degrees(np.abs(res["body_roll"]))
        print(f"(a) at the Archimedes draft, {a.t_end} s: max |draft/D - 1| = "
              f"{100 * err.max():.2f} % (at t = {res['t'][err.argmax()]:.2f} s), mean "
              f"{100 * (dr.mean() / d - 1):+.2f} %; from z = 0: max {100 * err0.max():.2f} %; "
              f"water level {1e3 * res['level'].min():+.2f} .. {1e3 * res['level'].max():+.2f} "
              f"mm; max |roll| = {roll.max():.3f} deg; max |sway| = "
              f"{1e3 * np.abs(res['body_sway']).max():.1f} mm; fluid particles inside the body "
              f"(max) {int(res['body_fluid_inside'].max())}; {res['steps']} steps in "
              f"{res['wall']:.0f} s")
        print(f"    targets: 2 % and 0.5 deg -> {'PASS' if err.max() < 0.02 else 'FAIL'} / "
              f"{'PASS' if roll.max() < 0.5 else 'FAIL'}")
        windows(res, err, roll)
    if a.only in (None, "b"):
        # released 20 % deeper than its equilibrium: the box stays where the fluid lattice
        # fits it (draft D) and is made lighter, M = rho B D / 1.2, so that its Archimedes
        # draft is D / 1.2 (a box moved off the lattice starts with a gap of fluid under it)
        d_eq = d / (1 + a.deeper)
        tab = table(CASE, dp=a.dp, body={**over.get("body", {}), "mass": 1000.0 * bw * d_eq},
                    **{k: v for k, v in over.items() if k != "body"})
        res = run(tab, a.t_end_b, verbose=True, level_x=cols)
        dr, dr0 = drafts(res, d)
        t = res["t"]
        last = t >= t[-1] - 1.0
        mean_last, mean0 = dr[last].mean(), dr0[last].mean()
        roll = np.degrees(np.abs(res["body_roll"]))
        print(f"    water level: {1e3 * res['level'][last].mean():+.2f} mm over the last second "
              f"(the box's rise alone: {-1e3 * bw * (d - d_eq) / tab['tank']['length']:+.2f} mm)")
        print(f"(b) released {100 * a.deeper:.0f} % deeper than the equilibrium draft "
              f"D_eq = {d_eq:.4f} m: largest draft after release {dr.max() / d_eq:.3f} D_eq, "
              f"first minimum {dr[t < 1.0].min() / d_eq:.3f} D_eq at t = "
              f"{t[np.argmin(np.where(t < 1.0, dr, np.inf))]:.2f} s; over the last second mean "
              f"draft {mean_last / d_eq:.4f} D_eq ({100 * (mean_last / d_eq - 1):+.2f} %), "
              f"range {dr[last].min() / d_eq:.4f}..{dr[last].max() / d_eq:.4f} D_eq (from z = 0: "
              f"{100 * (mean0 / d_eq - 1):+.2f} %); max |roll| {roll.max():.3f} deg, over the "
              f"last second {roll[last].max():.3f} deg; inside (max) "
              f"{int(res['body_fluid_inside'].max())}")
        ok = abs(mean_last / d_eq - 1) < 0.02
        print(f"    target: mean of the last second within 2 % of D_eq -> "
              f"{'PASS' if ok else 'FAIL'}")


if __name__ == "__main__":
    main()
