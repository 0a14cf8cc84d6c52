"""Hydrostatic tank: MPS pressure against p = rho g (z_s - z), surface level, surface flags.

Default case: 0.5 m deep, dp = 10 mm, 2 s. A good run has a pressure RMS error within 2 % of
rho g H over the fluid, the free surface within 0.5 dp of its start and, after 0.5 s, no
interior particle flagged as free surface.

Run from the repository root::

    OMP_NUM_THREADS=1 python -m cosim_validation.hydrostatic --dp 0.01 --t-end 2

It drives the solver itself rather than run a case file through ``cosim.run.Runner``: it reads
the pressure error over every fluid particle and the flags after every output interval, which a
run file does not hold.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from cosim.config import build_settings
from cosim.validate import Outcome
from solvers.mps import MPSSolver, Settings


def run(dp: float = 0.01, t_end: float = 2.0, formulation: str = "lownoise",
        depth: float = 0.5, width: float = 0.5, out_every: float = 0.01,
        verbose: bool = False, extra: dict | None = None) -> dict:
    """Run the still-water tank and return its figures.

    Returns
    -------
    dict with ``rms_final`` (pressure RMS error over the fluid at t_end / (rho g H)),
    ``rms_max_late`` (largest such error at output times t >= 0.5 s), ``surface_shift``
    (largest |mean top-row height - initial| over output times, in dp), ``surface_shift_max``
    (largest single-column shift at t_end, in dp), ``misflagged`` (largest number of particles
    more than dp below the mean height of the top particles flagged as free surface at an
    output time t >= 0.5 s), ``u_max`` and ``u_rms_max`` (largest max and RMS fluid speed over
    output times, m/s), ``wall`` (s),
    ``steps``, ``n_fluid``.
    """
    s = build_settings(Settings, {"dp": dp, "formulation": formulation,
                                  "tank": {"length": width, "depth": depth,
                                           "wall_height": 0.1}, **(extra or {})})
    m = MPSSolver(s)
    m.initialize(0.0)
    rho_g_h = s.rho * s.g * depth
    fl = m.kind == 0
    cols = np.round(m.pos[fl, 0] / dp).astype(int)
    ucols = np.unique(cols)
    top0 = np.array([m.pos[fl, 1][cols == c].max() for c in ucols])
    res = {"rms_max_late": 0.0, "surface_shift": 0.0, "misflagged": 0, "n_fluid": int(fl.sum()),
           "u_max": 0.0, "u_rms_max": 0.0}
    t0 = time.perf_counter()
    nout = int(round(t_end / out_every))
    for k in range(nout):
        m.advance(out_every)
        z = m.pos[fl, 1]
        u = np.hypot(m.vel[fl, 0], m.vel[fl, 1])
        res["u_max"] = max(res["u_max"], float(u.max()))
        res["u_rms_max"] = max(res["u_rms_max"], float(np.sqrt(np.mean(u * u))))
        pex = s.rho * s.g * np.maximum(s.tank.water_level - z, 0.0)
        rms = float(np.sqrt(np.mean((m.p[fl] - pex) ** 2)) / rho_g_h)
        cols = np.round(m.pos[fl, 0] / dp).astype(int)
        top = np.array([z[cols == c].max() if np.any(cols == c) else np.nan for c in ucols])
        shift = float(abs(np.nanmean(top - top0)) / dp)
        res["surface_shift"] = max(res["surface_shift"], shift)
        level = float(np.nanmean(top))
        mis = int(np.count_nonzero(m.surface[fl] & (z < level - dp)))
        if m.time >= 0.5 - 1e-9:
            res["rms_max_late"] = max(res["rms_max_late"], rms)
            res["misflagged"] = max(res["misflagged"], mis)
        if verbose and (k + 1) % max(1, nout // 20) == 0:
            print(f"t = {m.time:5.2f} s  p RMS error {100 * rms:5.2f} % rho g H  surface "
                  f"{shift:5.3f} dp  misflagged {mis}  CG it {m.last_solve.iterations}",
                  flush=True)
    res["rms_final"] = rms
    res["surface_shift_max"] = float(np.nanmax(np.abs(top - top0)) / dp)
    res["wall"] = time.perf_counter() - t0
    res["steps"] = m.step_count
    return res


def check(quick: bool, plots: Path) -> Outcome:
    """The default formulation at dp 10 mm over 2 s (quick: 1 s) against the targets of the
    module docstring; the full version also runs ``plain`` beside it (no bound)."""
    t_end = 1.0 if quick else 2.0
    r = run(0.01, t_end)
    figures = {
        f"lownoise: pressure RMS error at {t_end:g} s; worst for t >= 0.5 s":
            f"{100 * r['rms_final']:.2f} %; {100 * r['rms_max_late']:.2f} % of rho g H",
        "lownoise: mean surface shift (max over time)": f"{r['surface_shift']:.3f} dp",
        "lownoise: interior particles flagged, t >= 0.5 s": str(r["misflagged"]),
        "lownoise: max / RMS fluid speed": f"{1e3 * r['u_max']:.1f} / "
                                           f"{1e3 * r['u_rms_max']:.1f} mm/s",
    }
    if not quick:
        q = run(0.01, t_end, "plain")
        figures["plain: pressure RMS error; worst for t >= 0.5 s; flagged"] = (
            f"{100 * q['rms_final']:.2f} %; {100 * q['rms_max_late']:.2f} %; {q['misflagged']}")
    ok = r["rms_final"] <= 0.02 and r["surface_shift"] <= 0.5 and r["misflagged"] == 0
    return Outcome(figures, ok, note=f"H = 0.5 m, dp 10 mm, {r['n_fluid']} fluid particles, "
                   f"{t_end:g} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--formulation", default="lownoise", choices=["plain", "lownoise"])
    ap.add_argument("--set", default="{}", help="further solver settings as JSON, e.g. "
                    "'{\"sound_speed\": 34.3}'")
    a = ap.parse_args()
    r = run(a.dp, a.t_end, a.formulation, verbose=True,
            extra=json.loads(a.set))
    print(f"\nhydrostatic tank, H = 0.5 m, dp = {a.dp} m, {a.formulation}, {r['n_fluid']} fluid "
          f"particles, {r['steps']} steps, {r['wall']:.1f} s wall")
    print(f"pressure RMS error at t_end         : {100 * r['rms_final']:.2f} % of rho g H "
          "(target <= 2 %)")
    print(f"largest RMS error for t >= 0.5 s    : {100 * r['rms_max_late']:.2f} % of rho g H")
    print(f"mean surface shift (max over time)  : {r['surface_shift']:.3f} dp (target <= 0.5)")
    print(f"largest column shift at t_end       : {r['surface_shift_max']:.3f} dp")
    print(f"interior particles flagged, t >= 0.5: {r['misflagged']} (target 0)")
    print(f"largest fluid speed (max, rms)      : {1e3 * r['u_max']:.1f}, "
          f"{1e3 * r['u_rms_max']:.1f} mm/s")


if __name__ == "__main__":
    main()
