"""Still water, where the spurious motion is: RMS fluid speed per depth band, u_x / u_z, the
density error, every ``--every`` seconds.

Columns: t, RMS |u| over all fluid, over the top two rows / rows 3-6 / the rows between / the
bottom two rows (mm/s), RMS u_x and u_z (mm/s), the correlation of u_x between neighbouring
columns (+1: smooth in x, -1: alternating columns), the RMS of n/n0 - 1 off the free surface,
the number of free-surface fluid particles. Run from the repository root::

    OMP_NUM_THREADS=1 python -m cosim_validation.still_water_bands --t-end 8 \\
        --set '{"dt_max": 0.0005}'

It drives the solver itself rather than run a case file through ``cosim.run.Runner``: it reads
the speed per depth band and the density error after every output interval, which a run file
does not hold.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cosim.config import build_settings
from cosim.validate import Outcome
from cosim_validation import pyplot
from solvers.mps import FLUID, MPSSolver, Settings


def bands(dp: float = 0.02, width: float = 1.6, depth: float = 0.3, t_end: float = 8.0,
          every: float = 1.0, settings: dict | None = None) -> tuple[int, int, list[dict]]:
    """Fluid particles, rows, and every ``every`` s the figures of the module docstring
    (``t``, ``rms``, ``top2``, ``r3_6``, ``mid``, ``bot2``, ``ux``, ``uz`` in mm/s, ``corr``,
    ``dn``, ``surface``)."""
    tab = {"dp": dp, "tank": {"length": width, "depth": depth, "wall_height": 0.1}}
    tab.update(settings or {})
    m = MPSSolver(build_settings(Settings, tab))
    m.initialize(0.0)
    fl = np.nonzero(m.kind == FLUID)[0]
    row = np.rint(-m.pos[fl, 1] / dp - 0.5).astype(int)   # 0 = the top row
    col = np.rint(m.pos[fl, 0] / dp - 0.5).astype(int)
    nrow = row.max() + 1
    out = []
    for _ in range(int(round(t_end / every))):
        m.advance(every)
        u = m.vel[fl]
        sp = np.hypot(u[:, 0], u[:, 1])

        def band(sel, sp=sp):
            return float(1e3 * np.sqrt(np.mean(sp[sel] ** 2)))

        ux = np.zeros((nrow, col.max() + 1))
        ux[row, col] = u[:, 0]
        inner = ~m.surface[fl]
        dn = (m.ndens[fl][inner] - m.n0) / m.n0
        out.append({
            "t": m.time, "rms": band(slice(None)), "top2": band(row < 2),
            "r3_6": band((row >= 2) & (row < 6)), "mid": band((row >= 6) & (row < nrow - 2)),
            "bot2": band(row >= nrow - 2), "ux": float(1e3 * np.sqrt(np.mean(u[:, 0] ** 2))),
            "uz": float(1e3 * np.sqrt(np.mean(u[:, 1] ** 2))),
            "corr": float((ux[:, :-1] * ux[:, 1:]).sum() / max((ux ** 2).sum(), 1e-30)),
            "dn": float(np.sqrt(np.mean(dn ** 2))), "surface": int(m.surface[fl].sum())})
    return int(fl.size), int(nrow), out


def check(quick: bool, plots: Path) -> Outcome:
    """The default settings over 8 s (quick: 2 s), RMS speed every 0.5 s; no bound."""
    t_end = 2.0 if quick else 8.0
    n, _, rows = bands(t_end=t_end, every=0.5)
    t = np.array([r["t"] for r in rows])
    rms = np.array([r["rms"] for r in rows])
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.semilogy(t, rms, "o-")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("RMS fluid speed (mm/s)")
    ax.set_title("MPS still water, 1.6 m x 0.3 m, dp 20 mm")
    fig.tight_layout()
    png = plots / "mps-still-water.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    every_2 = [r for r in rows if abs(r["t"] / 2 - round(r["t"] / 2)) < 1e-6]
    return Outcome({"RMS fluid speed at t = " + " / ".join(f"{r['t']:g}" for r in every_2)
                    + " s": " / ".join(f"{r['rms']:.1f}" for r in every_2) + " mm/s"},
                   None, png, note=f"{n} fluid particles, {t_end:g} s, default settings")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.02)
    ap.add_argument("--width", type=float, default=1.6)
    ap.add_argument("--depth", type=float, default=0.3)
    ap.add_argument("--t-end", type=float, default=8.0)
    ap.add_argument("--every", type=float, default=1.0)
    ap.add_argument("--set", default="{}", help="solver settings as JSON")
    a = ap.parse_args()
    n, nrow, rows = bands(a.dp, a.width, a.depth, a.t_end, a.every, json.loads(a.set))
    print(f"# {a.set}: {n} fluid particles, {nrow} rows")
    print("   t   rms |  top2  r3-6   mid  bot2 |  u_x   u_z | x-corr | n/n0-1 | surface")
    for r in rows:
        print(f"{r['t']:4.2f} {r['rms']:5.1f} | {r['top2']:5.1f} {r['r3_6']:5.1f} "
              f"{r['mid']:5.1f} {r['bot2']:5.1f} | {r['ux']:4.1f} {r['uz']:5.1f} | "
              f"{r['corr']:+.2f}  | {r['dn']:.4f} | {r['surface']}", flush=True)


if __name__ == "__main__":
    main()
