"""A particle patch (MPS with matching sides and bottom) driven by an exact linear standing wave.

A linear standing wave, mode 1 of a closed tank of length L and water depth h (k = pi / L):

    eta = a cos(k x) sin(omega t),    phi = (g a / omega) C(z) cos(k x) cos(omega t),
    C(z) = cosh(k (z + h)) / cosh(k h),  S(z) = sinh(k (z + h)) / cosh(k h),
    omega^2 = g k tanh(k h),   head q = -phi_t = g a C(z) cos(k x) sin(omega t).

The MPS patch is the window [x0, x1] x [-d, surface] of that tank (``tank.sides = "matching"``,
``tank.bottom = "matching"``; its own x runs from 0 at x0). It starts at t = 0, the wave's flat
phase, with the exact state a lattice can hold: a flat surface, the exact velocity
u = grad phi at every fluid particle and the hydrostatic pressure (phi_t = 0 then). Before
every coupling step dt the matching particles are handed the exact velocity at their rest
positions at the step's start (as an explicit exchange would), and above the still water the
exact field continued. No BEM in the loop. Recorded per coupling step:

* the free surface per particle column (the highest particle of those that started in the
  column + dp/2) against the exact eta at that particle's x;
* the head q = P/rho + g z that ``get_interface("matching")`` reports at each wet point,
  against the exact q at the point's current position, fitted per point by
  A sin(omega t) + B cos(omega t) + C (+ the patch's own first sloshing mode) and projected
  on the exact profile: amplitude ratio and phase per side and on the bottom;
* the water in the patch, the sum over the columns of dp (surface + d).

With ``--still`` the same patch in still water (a = 0) against the same tank with wall sides:
the RMS fluid speed over time.

    python -m cosim_validation.mps_patch [--dp 0.02] [--periods 3] [--no-side-flow]
    python -m cosim_validation.mps_patch --whole-tank     # the MPS's own error at this dp
    python -m cosim_validation.mps_patch --still [--t-end 10]

It drives the solver itself, as ``cosim_validation/mps_layer.py`` does: the exact drive on
the matching particles needs no second solver and no case file.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from cosim import Interface
from cosim.config import build_settings
from cosim_validation.mps_layer import harmonic_fit
from solvers.mps import FLUID

G = 9.81


def window_depth(d: float, dp: float) -> float:
    """The depth nearest d that the lattice holds above a matching row: (n + 1/2) dp."""
    return (max(round(d / dp - 0.5), 2) + 0.5) * dp


def build(dp: float, width: float, d: float, sides: str = "matching",
          overrides: dict | None = None):
    from solvers.mps import MPSSolver

    table = {"dp": dp, "tank": {"length": width, "depth": d, "bottom": "matching",
                                "sides": sides, "wall_height": 0.1}}
    table.update(overrides or {})
    return MPSSolver(build_settings(MPSSolver.Settings, table, "patch"), "patch")


class Wave:
    """The exact linear standing wave (mode 1 of a tank of length L, depth h, amplitude a)."""

    def __init__(self, L: float, h: float, a: float, g: float = G) -> None:
        self.k, self.h, self.a, self.g = np.pi / L, h, a, g
        self.omega = float(np.sqrt(g * self.k * np.tanh(self.k * h)))

    def _cs(self, z):
        ch = np.cosh(self.k * self.h)
        return np.cosh(self.k * (z + self.h)) / ch, np.sinh(self.k * (z + self.h)) / ch

    def velocity(self, x, z, t):
        """(u_x, u_z) = grad phi, m/s."""
        C, S = self._cs(z)
        c = self.g * self.a * self.k / self.omega * np.cos(self.omega * t)
        return -c * C * np.sin(self.k * x), c * S * np.cos(self.k * x)

    def eta(self, x, t):
        return self.a * np.cos(self.k * x) * np.sin(self.omega * t)

    def head(self, x, z, t):
        """-phi_t, m^2/s^2 (the dynamic head P/rho + g z of linear theory)."""
        return self.g * self.a * self._cs(z)[0] * np.cos(self.k * x) * np.sin(self.omega * t)


def column_top(mps, label: np.ndarray, n_col: int) -> tuple[np.ndarray, np.ndarray]:
    """The free surface per column of particles: for each column j of the initial lattice
    (label = j, 0 .. n_col - 1) the highest of its particles
    + dp/2, from the still-water level, and that particle's x. Following the particles
    rather than bins of fixed x keeps a column's top when the lattice sways sideways."""
    dp = mps.settings.dp
    nf = label.size
    z = mps.pos[:nf, 1]
    order = np.lexsort((z, label))                 # by column, highest last
    last = np.searchsorted(label[order], np.arange(n_col), side="right") - 1
    top = order[last]
    return z[top] + 0.5 * dp - mps.settings.tank.water_level, mps.pos[top, 0].copy()


def run(dp: float = 0.02, a: float = 0.005, periods: float = 3.0, L: float = 1.0,
        h: float = 0.5, x0: float = 0.2, x1: float = 0.8, d: float = 0.25,
        dt: float = 0.004, t_end: float | None = None, sides: str = "matching",
        overrides: dict | None = None, verbose: bool = True, side_flow: bool = True) -> dict:
    """Drive the patch [x0, x1] x [-d, surface] with the exact wave; returns time series.
    ``side_flow = False`` (a negative control): no horizontal velocity on the sides, which
    then move vertically only, as end walls riding on the row would."""
    wave = Wave(L, h, a)
    d = window_depth(d, dp)
    mps = build(dp, x1 - x0, d, sides, overrides)
    mps.initialize(0.0)
    fl = mps.kind == FLUID
    ux, uz = wave.velocity(mps.pos[fl, 0] + x0, mps.pos[fl, 1], 0.0)
    mps.vel[fl, 0], mps.vel[fl, 1] = ux, uz
    patch = sides == "matching"
    itf0 = mps.get_interface("matching")
    rest = itf0.points.copy()          # where the drive is evaluated (rest positions)
    wet = np.isfinite(itf0["p"]) if patch else np.ones(itf0.size, bool)
    # the drive as if it had been on before t = 0 (no start-up impulse at the particles)
    u0x, u0z = wave.velocity(rest[:, 0] + x0, rest[:, 1], 0.0)
    u0x = u0x if side_flow else 0.0 * u0x
    mps.match_uz_prev = u0z.copy()
    mps.match_uz_last = u0z * np.cos(wave.omega * dt)
    if patch:
        mps.match_ux_prev = u0x.copy()
        mps.match_ux_last = u0x * np.cos(wave.omega * dt)
    t_end = periods * 2 * np.pi / wave.omega if t_end is None else t_end
    steps = int(round(t_end / dt))
    nf = int(np.count_nonzero(fl))   # the fluid comes first and keeps its indices
    xf = mps.pos[:nf, 0]
    label = np.rint((xf - xf.min()) / dp).astype(int)   # the initial lattice's columns
    n_col = int(label.max()) + 1
    xc = xf.min() + dp * np.arange(n_col)
    out = {"t": np.zeros(steps), "eta": np.zeros((steps, n_col)),
           "eta_exact": np.zeros((steps, n_col)),
           "q": np.zeros((steps, int(wet.sum()))), "q_exact": np.zeros((steps, int(wet.sum()))),
           "rms_speed": np.zeros(steps), "volume": np.zeros(steps)}
    tic = time.perf_counter()
    for n in range(steps):
        if a > 0 or patch:
            vx, vz = wave.velocity(rest[:, 0] + x0, rest[:, 1], n * dt)
            if not side_flow:
                vx = np.zeros_like(vx)
            mps.set_interface("matching", Interface(rest, itf0.normals,
                                                    {"u_x": vx, "u_z": vz}, n * dt))
        mps.advance(dt)
        t = mps.time
        itf = mps.get_interface("matching")
        top, xt = column_top(mps, label, n_col)
        out["t"][n] = t
        out["eta"][n] = top
        out["eta_exact"][n] = wave.eta(xt + x0, t)
        q = itf["p"] / mps.settings.rho + G * itf["z"]
        out["q"][n] = q[wet]
        out["q_exact"][n] = wave.head(itf.points[wet, 0] + x0, itf.points[wet, 1], t)
        v = mps.vel[mps.kind == FLUID]
        out["rms_speed"][n] = float(np.sqrt((v ** 2).sum(1).mean()))
        out["volume"][n] = float(np.nansum(top + d - 0.5 * dp) * dp)
        if verbose and (n + 1) % 250 == 0:
            print(f"  t = {t:.2f} s  rms speed {1e3 * out['rms_speed'][n]:.2f} mm/s  "
                  f"[{time.perf_counter() - tic:.0f} s]", flush=True)
    out.update(x=xc + x0,
               volume0=n_col * dp * (d - 0.5 * dp), omega=wave.omega, a=a, d=d, dp=dp,
               k=wave.k, part=_parts(itf0.normals[wet]), wall=time.perf_counter() - tic,
               width=x1 - x0)
    return out


def run_whole(dp: float = 0.02, a: float = 0.005, periods: float = 3.0, L: float = 1.0,
              h: float = 0.5, x0: float = 0.2, x1: float = 0.8, dt: float = 0.004) -> dict:
    """The same wave in the MPS over the whole tank (fixed walls and bottom, started by
    ``initial.kind = "standing_flat"``), its surface recorded on the columns in [x0, x1] as
    :func:`run` records the patch's: the MPS's own error at this dp."""
    from solvers.mps import MPSSolver

    wave = Wave(L, h, a)
    mps = MPSSolver(build_settings(MPSSolver.Settings, {
        "dp": dp, "tank": {"length": L, "depth": h},
        "initial": {"kind": "standing_flat", "amplitude": a}}, "whole"), "whole")
    mps.initialize(0.0)
    nf = int(np.count_nonzero(mps.kind == FLUID))
    xf = mps.pos[:nf, 0]
    col = np.rint((xf - xf.min()) / dp).astype(int)
    inside = np.unique(col[(xf > x0) & (xf < x1)])
    label = np.searchsorted(inside, col)
    label[~np.isin(col, inside)] = inside.size   # the columns outside: one more label
    steps = int(round(periods * 2 * np.pi / wave.omega / dt))
    out = {"t": np.zeros(steps), "eta": np.zeros((steps, inside.size)),
           "eta_exact": np.zeros((steps, inside.size))}
    tic = time.perf_counter()
    for n in range(steps):
        mps.advance(dt)
        top, xt = column_top(mps, label, inside.size)
        out["t"][n], out["eta"][n], out["eta_exact"][n] = mps.time, top, wave.eta(xt, mps.time)
    out.update(omega=wave.omega, a=a, d=h, dp=dp, k=wave.k, width=L,
               wall=time.perf_counter() - tic)
    return out


def _parts(normals: np.ndarray) -> np.ndarray:
    """0 right side, 1 bottom, 2 left side (from the normals out of the fluid)."""
    return np.where(normals[:, 0] > 0.5, 0, np.where(normals[:, 0] < -0.5, 2, 1))


def _fit(t, Y, om, om_free, t0):
    """Complex amplitude (of sin(om t), phase + = leading) per column of Y over t >= t0
    (mps_layer.harmonic_fit, with the free oscillation at om_free unless None)."""
    c = harmonic_fit(t, Y, om, t0, om_free)
    return c[0] + 1j * c[1]


def report(r: dict, t0: float = 0.25) -> dict:
    """Figures of a wave run: surface RMS error (over columns and time, % of a; and per
    column), the surface's and the head's amplitude ratio and phase against the exact ones
    (per part of the polyline: right side, bottom, left side), the water's largest change."""
    a, om = r["a"], r["omega"]
    # the patch's first sloshing mode (sides and bottom at rest), which the start excites;
    # none in the whole tank, whose first mode is the wave
    kw = np.pi / r["width"]
    om_free = float(np.sqrt(G * kw * np.tanh(kw * r["d"]))) if "q" in r else None
    err = r["eta"] - r["eta_exact"]
    res = {"eta_rms": 100 * float(np.sqrt(np.nanmean(err ** 2))) / a,
           "eta_rms_column": 100 * np.sqrt(np.nanmean(err ** 2, axis=0)) / a}
    m, e = _fit(r["t"], r["eta"], om, om_free, t0), _fit(r["t"], r["eta_exact"], om, om_free,
                                                        t0)
    ratio = np.vdot(e, m) / np.vdot(e, e)
    res["eta_ratio"] = (float(abs(ratio)), float(np.degrees(np.angle(ratio))))
    if "q" not in r:   # the whole tank: its surface only
        return res
    m, e = _fit(r["t"], r["q"], om, om_free, t0), _fit(r["t"], r["q_exact"], om, om_free, t0)
    for name, sel in (("q", slice(None)), ("q_right", r["part"] == 0),
                      ("q_bottom", r["part"] == 1), ("q_left", r["part"] == 2)):
        ratio = np.vdot(e[sel], m[sel]) / np.vdot(e[sel], e[sel])
        res[name] = (float(abs(ratio)), float(np.degrees(np.angle(ratio))))
    res["q_rms"] = 100 * float(np.sqrt(np.mean(np.abs(m - e) ** 2) / np.mean(np.abs(e) ** 2)))
    res["volume"] = 100 * float(np.abs(r["volume"] / r["volume0"] - 1.0).max())
    return res


def still(dp: float = 0.02, t_end: float = 10.0, sides: str = "matching", **kw) -> dict:
    """The patch in still water (no drive: every matching particle at rest)."""
    return run(dp, a=0.0, t_end=t_end, sides=sides, **kw)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dp", type=float, default=0.02)
    ap.add_argument("--amplitude", type=float, default=0.005)
    ap.add_argument("--periods", type=float, default=3.0)
    ap.add_argument("--depth", type=float, default=0.25, help="window depth d (rounded to "
                    "(n + 1/2) dp)")
    ap.add_argument("--x0", type=float, default=0.2)
    ap.add_argument("--x1", type=float, default=0.8)
    ap.add_argument("--dt", type=float, default=0.004, help="coupling step (the drive is "
                    "held over it)")
    ap.add_argument("--no-side-flow", action="store_true", help="negative control: the "
                    "sides without their horizontal velocity")
    ap.add_argument("--whole-tank", action="store_true", help="the same wave in the MPS "
                    "over the whole tank, its surface on the patch's columns")
    ap.add_argument("--still", action="store_true", help="still water, against wall sides")
    ap.add_argument("--t-end", type=float, default=10.0, help="(--still) duration, s")
    args = ap.parse_args(argv)
    common = dict(x0=args.x0, x1=args.x1, d=args.depth, dt=args.dt, verbose=False)
    if args.still:
        for sides in ("matching", "wall"):
            r = still(args.dp, args.t_end, sides, **common)
            t, v = r["t"], 1e3 * r["rms_speed"]
            marks = [1.0, 2.0, 4.0, 6.0, 8.0, args.t_end]
            print(f"sides = {sides}: RMS fluid speed (mm/s) " + ", ".join(
                f"{v[np.searchsorted(t, m - 1e-9)]:.2f} at {m:g} s" for m in marks
                if m <= t[-1] + 1e-9) + f"; largest over the last half {v[t > t[-1] / 2].max():.2f}"
                f" [{r['wall']:.0f} s]")
        return 0
    if args.whole_tank:
        r = run_whole(args.dp, args.amplitude, args.periods, x0=args.x0, x1=args.x1,
                      dt=args.dt)
        res = report(r)
        print(f"whole tank in MPS, dp = {args.dp} m, a = {args.amplitude} m, surface on the "
              f"columns in [{args.x0}, {args.x1}] m: RMS error {res['eta_rms']:.1f} % of a; "
              f"amplitude ratio {res['eta_ratio'][0]:.3f}, phase {res['eta_ratio'][1]:+.1f} "
              f"deg [{r['wall']:.0f} s]")
        return 0
    r = run(args.dp, args.amplitude, args.periods, side_flow=not args.no_side_flow, **common)
    res = report(r)
    print(f"patch [{args.x0}, {args.x1}] x [-{r['d']:.3f} m, surface], dp = {args.dp} m, "
          f"a = {args.amplitude} m, {args.periods:g} periods (T = "
          f"{2 * np.pi / r['omega']:.3f} s), wall {r['wall']:.0f} s")
    print(f"  surface RMS error {res['eta_rms']:.1f} % of a; amplitude ratio "
          f"{res['eta_ratio'][0]:.3f}, phase {res['eta_ratio'][1]:+.1f} deg")
    print("  per column (% of a): " + " ".join(f"{v:.0f}" for v in res["eta_rms_column"]))
    for name in ("q", "q_right", "q_bottom", "q_left"):
        print(f"  head {name:8s}: amplitude ratio {res[name][0]:.3f}, phase "
              f"{res[name][1]:+.1f} deg")
    print(f"  head RMS error of the fitted amplitudes {res['q_rms']:.1f} %")
    print(f"  water in the patch: largest change {res['volume']:.3f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
