"""The coupled particle patch: an MPS patch in the window of a fully nonlinear BEM tank
(cases/patch/standing.toml) against the same tank all in fnbem (cases/patch/alone.toml).

The linear standing wave, mode 1, of a closed tank (L = 2 m, h = 0.5 m, a = 10 mm) starts at
its flat phase in both. Recorded every coupling step:

* the free surface at x = 0.3 m (left of the window; fnbem's gauge) in both runs;
* inside the window the patch's surface per particle column (the highest particle of those
  that started in the column + dp/2, ``mps_patch.column_top``) against the tank alone's
  surface at that particle's x;
* the error of fnbem's velocity on the window against the linear wave's, at the window's two
  bottom corners (their double nodes) and the largest elsewhere;
* the water: fnbem's ``volume_balance`` (its volume change plus what left through the window)
  and the patch's, the width times the columns' mean rise; their sum is the coupled run's
  volume error, the patch's alone the window's net inflow as the particles hold it.

    python -m cosim_validation.patch_standing [--periods 3] [--set key=value ...]

``--set`` overrides a key of standing.toml (e.g. ``solvers.patch.dp=0.01``).
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from cosim.case import apply_overrides, case_from_dict, parse_override
from cosim_validation.mps_patch import Wave, _fit, column_top
from solvers.mps import FLUID

CASES = Path(__file__).resolve().parents[1] / "cases" / "patch"
G = 9.81


def _build(name: str | Path, t_end: float, overrides: dict | None = None):
    data = tomllib.loads((CASES / name).read_text())
    data = apply_overrides(data, overrides or {})
    data["case"]["t_end"] = t_end
    case = case_from_dict(data, str(CASES / name))
    cpl = case.build()
    cpl.initialize(0.0)
    return case, cpl


def surface_at(fn, x: np.ndarray) -> np.ndarray:
    """fnbem's free surface (its nodes x, z) at the points x, linearly."""
    return np.interp(x, fn.x, fn.z)


def run(periods: float = 3.0, overrides: dict | None = None, verbose: bool = True,
        case_file: str | Path = "standing.toml") -> dict:
    """Both runs over ``periods`` periods of the wave; time series (see the module)."""
    case, cpl = _build(case_file, 1.0, overrides)
    patch, tank = cpl.solvers["patch"], cpl.solvers["tank"]
    ini = tank.settings.initial
    k = np.pi / tank.settings.length
    omega = float(np.sqrt(G * k * np.tanh(k * tank.settings.depth)))
    dt = case.case.dt
    steps = int(round(periods * 2 * np.pi / omega / dt))
    _, alone = _build("alone.toml", 1.0)
    ref = alone.solvers["tank"]
    x0, width = patch.settings.initial.x_offset, patch.settings.tank.length
    dp = patch.settings.dp
    nf = int(np.count_nonzero(patch.kind == FLUID))
    xf = patch.pos[:nf, 0]
    label = np.rint((xf - xf.min()) / dp).astype(int)
    n_col = int(label.max()) + 1
    out = {k_: np.zeros(steps) for k_ in ("t", "eta_left", "eta_left_ref", "volume_tank",
                                          "volume_patch", "u_corner", "u_window")}
    win = tank.get_interface("window").points
    d = tank.settings.window.depth
    corner = (np.abs(win[:, 1] + d) < 1e-9) & ((np.abs(win[:, 0] - x0) < 1e-9)
                                                | (np.abs(win[:, 0] - x0 - width) < 1e-9))
    wave = Wave(tank.settings.length, tank.settings.depth, ini.amplitude)
    out["eta"], out["eta_ref"] = np.zeros((steps, n_col)), np.zeros((steps, n_col))
    tic = time.perf_counter()
    for n in range(steps):
        cpl.advance(dt)
        alone.advance(dt)
        top, xt = column_top(patch, label, n_col)
        out["t"][n] = cpl.time
        out["eta_left"][n] = float(tank.series()["eta"][0])
        out["eta_left_ref"][n] = float(ref.series()["eta"][0])
        out["eta"][n], out["eta_ref"][n] = top, surface_at(ref, xt + x0)
        out["volume_tank"][n] = float(tank.series()["volume_balance"])
        out["volume_patch"][n] = width * float(np.mean(top))
        itf = tank.get_interface("window")
        ux, uz = wave.velocity(*itf.points.T, cpl.time)
        err = np.hypot(itf["u_x"] - ux, itf["u_z"] - uz)
        out["u_corner"][n], out["u_window"][n] = err[corner].max(), err[~corner].max()
        if verbose and (n + 1) % 25 == 0:
            print(f"  t = {cpl.time:.2f} s  eta(0.3) {1e3 * out['eta_left'][n]:+.2f} / "
                  f"{1e3 * out['eta_left_ref'][n]:+.2f} mm  patch rise "
                  f"{1e3 * np.mean(top):+.2f} mm  window u error: bottom corners "
                  f"{1e3 * out['u_corner'][n]:.1f}, elsewhere {1e3 * out['u_window'][n]:.1f} "
                  f"mm/s  [{time.perf_counter() - tic:.0f} s]",
                  flush=True)
    out.update(a=ini.amplitude, omega=omega, width=width, length=tank.settings.length,
               wall=time.perf_counter() - tic, x=xf.min() + dp * np.arange(n_col) + x0)
    return out


def report(r: dict, t0: float = 0.25) -> dict:
    """RMS differences (% of a) from the tank alone at x = 0.3 m and over the patch's
    columns, the surfaces' amplitude ratio and phase there (a fit of sin, cos of the wave and
    a constant after t0, or after the middle of a shorter run), and the largest volume error
    and patch water change as a mean level over the tank, % of a."""
    a, om = r["a"], r["omega"]
    t0 = min(t0, 0.5 * float(r["t"][-1]))   # a short run: fit from its middle
    res = {"left_rms": 100 * float(np.sqrt(np.mean((r["eta_left"] - r["eta_left_ref"]) ** 2))) / a,
           "patch_rms": 100 * float(np.sqrt(np.mean((r["eta"] - r["eta_ref"]) ** 2))) / a}
    for name, m, e in (("left", r["eta_left"][:, None], r["eta_left_ref"][:, None]),
                       ("patch", r["eta"], r["eta_ref"])):
        cm, ce = _fit(r["t"], m, om, None, t0), _fit(r["t"], e, om, None, t0)
        ratio = np.vdot(ce, cm) / np.vdot(ce, ce)
        res[f"{name}_ratio"] = (float(abs(ratio)), float(np.degrees(np.angle(ratio))))
    total = r["volume_tank"] + r["volume_patch"]
    res["volume"] = 100 * float(np.abs(total).max()) / r["length"] / a
    res["patch_water"] = 100 * float(np.abs(r["volume_patch"]).max()) / r["length"] / a
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=float, default=3.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--case", default="standing.toml", help="the coupled case file")
    args = ap.parse_args(argv)
    r = run(args.periods, dict(parse_override(s) for s in args.set), case_file=args.case)
    f = report(r)
    print(f"surface at x = 0.3 m: RMS {f['left_rms']:.1f} % of a, ratio {f['left_ratio'][0]:.3f}"
          f", phase {f['left_ratio'][1]:+.1f} deg")
    print(f"patch surface: RMS {f['patch_rms']:.1f} % of a, ratio {f['patch_ratio'][0]:.3f}, "
          f"phase {f['patch_ratio'][1]:+.1f} deg")
    print(f"volume error (fnbem + patch) {f['volume']:.2f} % of a as a level over the tank; "
          f"patch water change {f['patch_water']:.2f} %")
    print(f"[{r['wall']:.0f} s]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
