"""Diagnostics of the MPS hybrid from run files of ``cosim run`` (cases/wave_channel/README.md):
wave height and phase at the gauges, the matching row's slow deformation, and the
surface RMS difference next to the plunger, each against a fully nonlinear BEM run file.

    python cases/wave_channel/diagnose.py RUN.h5 [RUN2.h5 ...] --reference FNBEM.h5

* gauges x = 1, 2, 3 m: per 1 s window, the least-squares fit of ``c0 + c1 t + a cos(2 pi t/T)
  + b sin(2 pi t/T)`` to the recorded elevation (the trend term keeps a drifting mean level out
  of the harmonic); printed 2 sqrt(a^2 + b^2) (~ the wave height, mm) and the phase against the
  reference's (deg);
* row (hybrid runs only): the matching particles' z from /coupling, averaged over each period
  (the wave's oscillation drops out): its mean under the plunger (x < 0.25 m) and its spatial
  RMS over x > 0.5 m (mm);
* RMS difference of the surface over x in [0.5, 1.5] m (the first wavelength past the
  plunger, reached by the reference's waves at t = 2.5 s) as % of the reference height there.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

import numpy as np

from cosim.io.hdf5 import open_run_file

sys.path.insert(0, str(Path(__file__).resolve().parent))
from analyse import surface  # noqa: E402


def gauges(path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    with open_run_file(path, "r") as f:
        case = tomllib.loads(f["meta/case_toml"][()].decode())
        for name, tab in case["solvers"].items():
            if tab["type"] in ("mps", "fnbem"):
                period = tab["wavemaker"]["period"]
                g = f[f"{name}/series"]
                return g["time"][:], g["eta"][:], float(period)
    raise ValueError(f"{path}: no mps or fnbem solver")


def harmonic(t: np.ndarray, eta: np.ndarray, period: float, t0: float):
    """(height mm, phase deg) per gauge over [t0, t0 + period), or None if too few samples."""
    s = (t >= t0 - 1e-9) & (t < t0 + period - 1e-9)
    if s.sum() < 8:
        return None
    ts = t[s]
    w = 2 * np.pi / period
    B = np.column_stack([np.ones_like(ts), ts - ts.mean(), np.cos(w * ts), np.sin(w * ts)])
    out = []
    for j in range(eta.shape[1]):
        y = eta[s, j]
        ok = np.isfinite(y)
        c, *_ = np.linalg.lstsq(B[ok], y[ok], rcond=None)
        out.append((2e3 * np.hypot(c[2], c[3]), np.degrees(np.arctan2(c[3], c[2]))))
    return out


def row_deformation(path: Path, period: float):
    with open_run_file(path, "r") as f:
        key = [k for k in f["coupling"] if k.endswith("->upper.matching")]
        if not key:
            return []
        g = f["coupling"][key[0]]
        th, pts = g["time"][:], g["points"][:]
    rows = []
    for t0 in np.arange(1.0, th[-1] - period + 1e-9, period):
        s = (th >= t0 - 1e-9) & (th < t0 + period - 1e-9)
        z = pts[s, :, 1].mean(axis=0)
        x = pts[0, :, 0]
        z = z - z[x > 0.5].mean()
        rows.append((t0, 1e3 * z[x < 0.25].mean(), 1e3 * z[x > 0.5].std()))
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, nargs="+")
    ap.add_argument("--reference", type=Path, required=True)
    args = ap.parse_args(argv)
    tr, er, period = gauges(args.reference)
    xs = np.arange(0.5, 1.5, 0.01)
    for run in args.runs:
        t, e, _ = gauges(run)
        print(f"{run} (to t = {t[-1]:.2f} s)")
        for t0 in np.arange(1.0, min(t[-1], tr[-1]) - period + 1e-9, period):
            h, h0 = harmonic(t, e, period, t0), harmonic(tr, er, period, t0)
            if h is None or h0 is None:
                continue
            cells = [f"{a:5.1f} mm ({a0:5.1f}) {(p - p0 + 180) % 360 - 180:+5.0f} deg"
                     for (a, p), (a0, p0) in zip(h, h0, strict=True)]
            print(f"  gauges 1/2/3 m, t = {t0:.0f}-{t0 + period:.0f} s: " + " | ".join(cells))
        for t0, under, rms in row_deformation(run, period):
            print(f"  row, period-mean over t = {t0:.0f}-{t0 + period:.0f} s: under the plunger "
                  f"{under:+5.1f} mm, RMS over x > 0.5 m {rms:4.1f} mm")
        for tt in (2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 7.5, 10.0):
            e1, e0 = surface(run, tt, xs), surface(args.reference, tt, xs)
            if e1 is None or e0 is None:
                continue
            H = float(np.nanmax(e0) - np.nanmin(e0))
            ok = np.isfinite(e1)
            rms = float(np.sqrt(np.mean((e1[ok] - e0[ok]) ** 2)))
            print(f"  t = {tt:4.1f} s: surface RMS difference over x in [0.5, 1.5] m "
                  f"{100 * rms / H:4.1f} % of {1e3 * H:.0f} mm")


if __name__ == "__main__":
    main()
