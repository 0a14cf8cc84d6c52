"""Still water over a long time: RMS fluid speed, free-surface displacement and hydrostatic
pressure error against time, and the summary figures a quiet solver must meet.

At every ``--every`` seconds: the RMS and max fluid speed; the RMS over the columns of the
top particle's height minus its initial height (in dp); the RMS over the fluid of
``p - rho g (z_s - z)`` (in rho g H, H the water depth; ``z_s`` the still-water level, the
top of the top row's cells). The summary: the largest RMS speed over the outputs (in
sqrt(g H)), the mean RMS speed over t = 1-10 s and over the last 10 s, the largest surface
displacement, the pressure error at the end::

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python -m cosim_validation.still_water_long \\
        --dp 0.02 --t-end 60

With ``--box``, the tank is the floating box's ``cases/floating_box/case_still.toml`` (the box
floating at its Archimedes draft) and the summary adds the largest draft error (draft from the
mean water level away from the body, in % of the draft) and the largest roll (deg).
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from cosim.config import build_settings
from solvers.mps import MPSSolver, Settings


def run(dp: float = 0.02, width: float = 1.6, depth: float = 0.3, t_end: float = 60.0,
        every: float = 0.5, settings: dict | None = None, verbose: bool = False,
        box: bool = False) -> dict:
    """Run the tank at rest and return ``{"t", "u_rms", "u_max", "surface", "p_err"}``
    (arrays over the outputs; m/s, m/s, dp, rho g H) and the summary ``u_rms_max``,
    ``mean_early`` (t in [1, 10] s), ``mean_late`` (the last 10 s), in sqrt(g H), and
    ``surface_max`` (dp), ``p_err_end`` (rho g H), ``cpu`` (s). With ``box`` (the floating box
    tank; ``width`` and ``depth`` are the case's), also ``draft_err`` (fraction of the draft)
    and ``roll`` (deg) over the outputs and their largest values."""
    if box:
        from cosim_validation.floating_box import box_dims, table
        from cosim_validation.floating_box_still import level_columns

        tab = table("case_still.toml", dp=dp, **(settings or {}))
        width, depth = tab["tank"]["length"], tab["tank"]["depth"]
        beam, draft, _ = box_dims(tab)
        level_x = level_columns(tab, beam, dp)
    else:
        tab = {"dp": dp, "tank": {"length": width, "depth": depth, "wall_height": 0.1}}
        tab.update(settings or {})
    s = build_settings(Settings, tab)
    m = MPSSolver(s)
    m.initialize(0.0)
    fl = np.nonzero(m.kind == 0)[0]
    col = np.rint(m.pos[fl, 0] / dp - 0.5).astype(int)
    ncol = col.max() + 1
    top0 = np.full(ncol, -np.inf)
    np.maximum.at(top0, col, m.pos[fl, 1])
    rgh = s.rho * s.g * depth
    out = {k: [] for k in ("t", "u_rms", "u_max", "surface", "p_err")
           + (("draft_err", "roll", "draft_err_z0") if box else ())}
    c0 = time.process_time()
    for _ in range(int(round(t_end / every))):
        m.advance(every)
        x, z = m.pos[fl, 0], m.pos[fl, 1]
        u = np.hypot(m.vel[fl, 0], m.vel[fl, 1])
        c = np.clip(np.floor(x / dp).astype(int), 0, ncol - 1)
        top = np.full(ncol, -np.inf)
        np.maximum.at(top, c, z)
        ok = np.isfinite(top)
        pex = s.rho * s.g * np.maximum(s.tank.water_level - z, 0.0)
        row = (m.time, float(np.sqrt(np.mean(u * u))), float(u.max()),
               float(np.sqrt(np.mean((top[ok] - top0[ok]) ** 2)) / dp),
               float(np.sqrt(np.mean((m.p[fl] - pex) ** 2)) / rgh))
        if box:
            level = np.mean([m.surface_elevation(xc) for xc in level_x])
            ser = m.series()
            row += (abs(level - ser["body_heave"]) / draft, math.degrees(ser["body_roll"]),
                    abs(ser["body_heave"]) / draft)
        for k, v in zip(out, row, strict=True):
            out[k].append(v)
        if verbose:
            print(f"t = {row[0]:5.1f} s  rms |u| {1e3 * row[1]:6.2f}  max {1e3 * row[2]:6.1f} "
                  f"mm/s  surface {row[3]:.3f} dp  p error {100 * row[4]:.2f} % rho g H"
                  + (f"  draft error {100 * row[5]:.2f} % (from z = 0 {100 * row[7]:.2f} %)"
                     f"  roll {row[6]:+.3f} deg" if box else ""), flush=True)
    res = {k: np.array(v) for k, v in out.items()}
    t, ur = res["t"], res["u_rms"]
    scale = math.sqrt(s.g * depth)
    early = (t >= 1.0 - 1e-9) & (t <= 10.0 + 1e-9)
    late = t >= t[-1] - 10.0 + 1e-9
    res.update(u_rms_max=float(ur.max()) / scale,
               mean_early=float(ur[early].mean()) / scale if early.any() else math.nan,
               mean_late=float(ur[late].mean()) / scale,
               surface_max=float(res["surface"].max()), p_err_end=float(res["p_err"][-1]),
               cpu=time.process_time() - c0)
    if box:
        res.update(draft_err_max=float(res["draft_err"].max()),
                   draft_err_z0_max=float(res["draft_err_z0"].max()),
                   roll_max=float(np.abs(res["roll"]).max()))
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.02)
    ap.add_argument("--width", type=float, default=1.6)
    ap.add_argument("--depth", type=float, default=0.3)
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--every", type=float, default=0.5)
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    ap.add_argument("--box", action="store_true",
                    help="the floating box's tank (cases/floating_box/case_still.toml)")
    a = ap.parse_args()
    r = run(a.dp, a.width, a.depth, a.t_end, a.every, json.loads(a.set), verbose=True,
            box=a.box)
    size = "the floating box's tank" if a.box else f"{a.width} x {a.depth} m"
    print(f"# {a.set}: dp {a.dp} m, {size}, {a.t_end} s, {r['cpu']:.0f} s CPU")
    print(f"largest RMS speed {r['u_rms_max']:.2e} sqrt(gH) (limit 2e-3); mean t = 1-10 s "
          f"{r['mean_early']:.2e}, last 10 s {r['mean_late']:.2e}; surface RMS up to "
          f"{r['surface_max']:.3f} dp (limit 0.25); pressure RMS error at the end "
          f"{100 * r['p_err_end']:.2f} % rho g H (limit 1 %)")
    if a.box:
        print(f"box: largest draft error {100 * r['draft_err_max']:.2f} % (limit 1 %; from z = 0 "
              f"{100 * r['draft_err_z0_max']:.2f} %), largest "
              f"roll {r['roll_max']:.3f} deg (limit 0.2)")


if __name__ == "__main__":
    main()
