"""The floating box in the hybrid channel's waves reads the run file
of ``python -m cosim run cases/floating_box/case_paper[_coarse].toml -o RUN.h5`` and prints
the motions, fluid count, volume, particles inside and water on deck.

* Motions (sway, heave, roll of G) over the last ``--periods`` wave periods: least-squares fit
  ``y = c0 + c1 t + c2 t^2 + a cos(w t) + b sin(w t)`` at the wave period (the quadratic takes
  the slow sway drift against the soft spring), amplitude ``sqrt(a^2 + b^2)``; the period that
  fits best (the same model, w scanned over 0.5..1.5 of the wave's); the zero up-crossing
  periods of the detrended signal (mean and spread); periodicity = the spread of the
  period-by-period amplitude (the same fit over each period alone): (max - min) / mean.
* Fluid particles: their number at every output (min / max; from the series), and inside the
  body: the solver's own count (``body_fluid_inside``, at every output) and an independent one
  from the snapshots (fluid centres inside the body's polygon placed from the series).
* Fluid volume, two measures: (a) count x dp^2 (the particle's nominal area; conserved iff the
  count is); (b) the wetted area: the fluid particles' Voronoi cells among all
  particles, each clipped to a disc of radius dp, on a raster of dp/4 (against walls, body and
  matching row the bisector; on the free surface dp off the top particles instead of dp/2, a
  bias of dp/2 times the surface's length, so the change from the start is the figure). (b)
  sees particles crowding (volume loss) or opening gaps wider than 2 dp (splashes).
* Water on deck: fluid particles above the deck within the box's footprint (body frame), at
  every snapshot; the largest count and when.
* Snapshots (PNG) around the body at ``--snapshots`` times of the last period (or the outputs
  with the most water on deck with ``--deck``). The run file's XDMF sidecar (RUN.xdmf, written
  by ``cosim run``) opens all snapshots in ParaView.

    python -m cosim_validation.floating_box_paper /tmp/box_c.h5 --png-dir /tmp/box_c_png
"""

from __future__ import annotations

import argparse
import math
import tomllib
from pathlib import Path

import numpy as np

from cosim.io.hdf5 import open_run_file
from cosim.validate import Outcome
from solvers.mps import polygon as P


# ----------------------------------------------------------------------------- fits
def _design(t: np.ndarray, w: float, t0: float) -> np.ndarray:
    s = t - t0
    return np.column_stack([np.ones_like(s), s, s * s, np.cos(w * t), np.sin(w * t)])


def harmonic_fit(t: np.ndarray, y: np.ndarray, period: float) -> tuple[float, float, float]:
    """Amplitude, phase (rad, of cos) and RMS residual of the fit at ``period`` (quadratic
    trend removed with it)."""
    t0 = 0.5 * (t[0] + t[-1])
    a = _design(t, 2 * math.pi / period, t0)
    c, *_ = np.linalg.lstsq(a, y, rcond=None)
    res = y - a @ c
    return float(math.hypot(c[3], c[4])), float(math.atan2(-c[4], c[3])), \
        float(np.sqrt(np.mean(res ** 2)))


def best_period(t: np.ndarray, y: np.ndarray, period: float) -> float:
    """The period whose harmonic fit (with the quadratic trend) leaves the least residual,
    scanned over 0.5..1.5 of ``period`` then refined by golden-section search."""
    grid = period * np.linspace(0.5, 1.5, 201)
    r = np.array([harmonic_fit(t, y, p)[2] for p in grid])
    k = int(np.argmin(r))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    g = (math.sqrt(5) - 1) / 2
    for _ in range(40):
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        if harmonic_fit(t, y, a)[2] < harmonic_fit(t, y, b)[2]:
            hi = b
        else:
            lo = a
    return 0.5 * (lo + hi)


def upcross_periods(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Intervals between zero up-crossings of y (linear interpolation)."""
    k = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    tz = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    return np.diff(tz)


def motion_figures(t: np.ndarray, y: np.ndarray, period: float, n_periods: int) -> dict:
    """Figures of one motion over the last ``n_periods`` whole wave periods."""
    sel = t >= t[-1] - n_periods * period - 1e-9
    ts, ys = t[sel], y[sel]
    amp, phase, rms = harmonic_fit(ts, ys, period)
    t0 = 0.5 * (ts[0] + ts[-1])
    a = _design(ts, 2 * math.pi / period, t0)
    c, *_ = np.linalg.lstsq(a, ys, rcond=None)
    detr = ys - a[:, :3] @ c[:3]
    zc = upcross_periods(ts, detr)
    per = []
    for k in range(n_periods):
        w = (ts >= ts[-1] - (k + 1) * period - 1e-9) & (ts <= ts[-1] - k * period + 1e-9)
        per.append(harmonic_fit(ts[w], detr[w] - detr[w].mean(), period)[0]
                   if np.count_nonzero(w) >= 8 else math.nan)
    per = np.array(per[::-1])
    return {"amplitude": amp, "phase": phase, "residual": rms,
            "mean": float(ys.mean()), "best_period": best_period(ts, ys, period),
            "upcross_mean": float(zc.mean()) if zc.size else math.nan,
            "upcross_spread": float(np.ptp(zc)) if zc.size else math.nan,
            "n_upcross": int(zc.size), "per_period": per,
            "periodicity": float(np.ptp(per) / np.mean(per)) if per.size else math.nan,
            "t_from": float(ts[0]), "t_to": float(ts[-1])}


# ----------------------------------------------------------------------------- geometry
def body_frame(case: dict, solver: str):
    """(vertices relative to G in the body frame, G at the start) of the case's body."""
    b = case["solvers"][solver]["body"]
    v = P.normalise(b["polygon"])
    pos = np.array(b.get("position", (0.0, 0.0)), dtype=float)
    qg = np.array(b["cog"], dtype=float) if b.get("cog") else P.area_properties(v)[1]
    # as solvers/mps/body.py: G starts at position + q_G, the roll series is the angle itself
    return v - qg, pos + qg, float(b.get("angle", 0.0))


def _rot(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def vertices_at(rel: np.ndarray, xg0: np.ndarray, sway: float, heave: float,
                roll: float) -> np.ndarray:
    return xg0 + np.array([sway, heave]) + rel @ _rot(roll).T


def wetted_area(pts: np.ndarray, kind: np.ndarray, dp: float, reach: float = 1.0,
                cell: float = 0.25) -> float:
    """Area of the fluid particles' Voronoi cells among all particles (fluid, walls, body,
    matching row), each clipped to the disc of radius ``reach dp`` about its particle: a raster
    point of ``cell dp`` spacing is water when its nearest particle is a fluid one within
    ``reach dp``. Against a wall the boundary is the bisector of the fluid and wall particles
    (exact on the lattice); on the free surface the outline stands ``reach dp`` off the top
    particles instead of dp/2; gaps wider than 2 reach dp inside the water count as dry."""
    from scipy.spatial import cKDTree

    fl = pts[kind == 0]
    h = cell * dp
    lo = fl.min(0) - 2 * dp
    # raster points only near the fluid: the dp-cells that hold fluid and their neighbours
    ij = np.unique(np.floor((fl - lo) / dp).astype(np.int64), axis=0)
    off = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)])
    ij = np.unique((ij[:, None, :] + off[None]).reshape(-1, 2), axis=0)
    m = int(round(1 / cell))
    sub = (np.arange(m) + 0.5) * h
    sx, sz = np.meshgrid(sub, sub, indexing="ij")
    subs = np.column_stack([sx.ravel(), sz.ravel()])
    centres = (lo + ij[:, None, :] * dp + subs[None]).reshape(-1, 2)
    near = np.all(np.abs(pts - fl.mean(0)) <= 0.5 * np.ptp(fl, axis=0) + 3 * dp, axis=1)
    d, j = cKDTree(pts[near]).query(centres, k=1)
    wet = (kind[near][j] == 0) & (d <= reach * dp)
    return float(np.count_nonzero(wet) * h * h)


# ----------------------------------------------------------------------------- run file
class Run:
    def __init__(self, path: str, solver: str = "upper"):
        self.path, self.solver = path, solver
        with open_run_file(path, "r") as f:
            self.case = tomllib.loads(f["meta/case_toml"][()].decode())
            self.status = f["meta/status"][()].decode().strip()
            s = f[f"{solver}/series"]
            self.series = {k: s[k][:] for k in s}
            g = f[f"{solver}/snapshots"]
            self.snap_t = g["time"][:]
            self.offset = g["offset"][:]
        n = min(len(self.snap_t), len(self.offset) - 1)   # a file still being written
        self.snap_t = self.snap_t[:n]
        self.series = {k: v[:len(self.series["time"])] for k, v in self.series.items()}
        self._f = None
        self.tab = self.case["solvers"][solver]
        self.dp = float(self.tab["dp"])
        self.period = float(self.tab["wavemaker"]["period"])
        self.rel, self.xg0, self.ang0 = body_frame(self.case, solver)

    def snapshot(self, i: int, fields=("points", "kind")) -> dict:
        if self._f is None:
            self._f = open_run_file(self.path, "r")
        g = self._f[f"{self.solver}/snapshots"]
        a, b = self.offset[i], self.offset[i + 1]
        return {k: g[k][a:b] for k in fields}

    def body_at(self, t: float) -> tuple[np.ndarray, float]:
        """Body polygon (tank frame) and roll at the series time nearest to t."""
        s = self.series
        k = int(np.argmin(np.abs(s["time"] - t)))
        return vertices_at(self.rel, self.xg0, s["body_sway"][k], s["body_heave"][k],
                           s["body_roll"][k]), float(s["body_roll"][k])


def deck_count(v: np.ndarray, roll: float, rel: np.ndarray, fl: np.ndarray) -> int:
    """Fluid particles above the deck within the footprint: body-frame coordinates."""
    xg = v[0] - rel[0] @ _rot(roll).T
    q = (fl - xg) @ _rot(roll)           # rows: R^T (r - X_G)
    x0, x1 = rel[:, 0].min(), rel[:, 0].max()
    top = rel[:, 1].max()
    return int(np.count_nonzero((q[:, 0] > x0) & (q[:, 0] < x1) & (q[:, 1] > top)))


def png(run: Run, i: int, path: Path, half_width: float = 0.6) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = run.snapshot(i, ("points", "kind", "body"))
    t = float(run.snap_t[i])
    v, roll = run.body_at(t)
    x, z = s["points"].T
    xc = v[:, 0].mean()
    near = np.abs(x - xc) < half_width
    fl = near & (s["kind"] == 0)
    bd = near & (s["body"] > 0)
    wl = near & (s["kind"] > 0) & (s["body"] == 0)
    q = (s["points"][fl] - (v[0] - run.rel[0] @ _rot(roll).T)) @ _rot(roll)
    on = ((q[:, 0] > run.rel[:, 0].min()) & (q[:, 0] < run.rel[:, 0].max())
          & (q[:, 1] > run.rel[:, 1].max()))
    ms = 0.5 * (0.8 * run.dp * 10 * 72 / (2 * half_width)) ** 2   # ~0.8 dp wide markers
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.scatter(x[wl], z[wl], s=ms, c="0.6", lw=0)
    xf, zf = x[fl], z[fl]
    ax.scatter(xf[~on], zf[~on], s=ms, c="tab:blue", lw=0)
    ax.scatter(xf[on], zf[on], s=ms, c="navy", lw=0, label=f"on deck ({int(on.sum())})")
    ax.scatter(x[bd], z[bd], s=ms, c="tab:red", lw=0)
    ax.plot(*np.vstack([v, v[:1]]).T, "k-", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlim(xc - half_width, xc + half_width)
    ax.set_title(f"t = {t:.2f} s, roll {math.degrees(roll):+.1f} deg, dp = {run.dp * 1e3:g} mm")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def check(quick: bool, plots: Path) -> Outcome:
    """Runs ``cases/floating_box/case_paper.toml`` (dp 5 mm, 15 s, hours on one core) and
    reports the motions over the last 5 periods, the fluid count and the fluid inside."""
    import tempfile

    from cosim_validation import CASES, run_file

    data = tomllib.loads((CASES / "floating_box" / "case_paper.toml").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        path = run_file(data, Path(tmp) / "box5.h5")
        run = Run(str(path), "upper")
        s, T = run.series, run.period
        t = s["time"]
        out = {}
        for k, scale, unit in (("body_sway", 1e3, "mm"), ("body_heave", 1e3, "mm"),
                               ("body_roll", 180 / math.pi, "deg")):
            r = motion_figures(t, s[k], T, 5)
            out[f"{k[5:]}: amplitude at the wave period; best-fit period"] = (
                f"{scale * r['amplitude']:.2f} {unit}; {r['best_period']:.3f} s")
        nf = s["n_fluid"]
        inside = int(s["body_fluid_inside"].max())
        out["fluid particles (min / max); fluid centres inside (max)"] = (
            f"{int(nf.min())} / {int(nf.max())}; {inside}")
    return Outcome(out, inside == 0 and nf.min() == nf.max(), note="dp 5 mm, 15 s")

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="run file (.h5) of case_paper*.toml")
    ap.add_argument("--solver", default="upper")
    ap.add_argument("--periods", type=int, default=3, help="last whole wave periods analysed")
    ap.add_argument("--volume-every", type=int, default=1,
                    help="wetted area at every k-th snapshot")
    ap.add_argument("--png-dir", default="", help="write snapshots (PNG) here")
    ap.add_argument("--snapshots", type=int, default=4, help="PNGs over the last period")
    a = ap.parse_args()
    run = Run(a.run, a.solver)
    s = run.series
    t = s["time"]
    T, dp = run.period, run.dp
    print(f"{a.run}: status '{run.status}', t = {t[0]:.2f}..{t[-1]:.2f} s, {len(t)} outputs, "
          f"dp = {dp} m, wave period {T} s")
    print(f"motions over the last {a.periods} wave periods (t = "
          f"{t[-1] - a.periods * T:.2f}..{t[-1]:.2f} s):")
    for k, scale, unit in (("body_sway", 1e3, "mm"), ("body_heave", 1e3, "mm"),
                           ("body_roll", 180 / math.pi, "deg")):
        r = motion_figures(t, s[k], T, a.periods)
        print(f"  {k[5:]:5s}: amplitude at T {scale * r['amplitude']:7.2f} {unit} (fit residual "
              f"{scale * r['residual']:.2f}), mean {scale * r['mean']:+7.2f} {unit}; best-fit "
              f"period {r['best_period']:.3f} s; up-crossings {r['n_upcross']} intervals, mean "
              f"{r['upcross_mean']:.3f} s, spread {r['upcross_spread']:.3f} s; per-period "
              f"amplitude " + " / ".join(f"{scale * x:.2f}" for x in r["per_period"])
              + f" {unit}, spread {100 * r['periodicity']:.1f} %")
    nf = s["n_fluid"]
    print(f"fluid particles: min {int(nf.min())}, max {int(nf.max())} over {len(t)} outputs "
          f"(start {int(nf[0])})")
    print(f"fluid particles inside the body (solver's count, every output): max "
          f"{int(s['body_fluid_inside'].max())}, at {int(np.count_nonzero(s['body_fluid_inside']))}"
          f" outputs; deepest {s['body_fluid_depth'].max() / dp:.2f} dp inside the boundary "
          f"(the wall layer stands at 0.5 dp)")
    if "body_fluid_returned" in s:
        ret = s["body_fluid_returned"]
        print(f"keep_out (centres that ended a step inside the polygon, put back on its boundary):"
              f" {int(ret[-1])} times over the run, at {int(np.count_nonzero(np.diff(ret)))} of "
              f"{len(ret) - 1} output intervals; deepest "
              f"{s['body_fluid_return_depth'].max() / dp:.2f} dp")
    # snapshots: independent inside count, water on deck, wetted area
    n_in, deck, area, area_t = [], [], [], []
    for i, ts in enumerate(run.snap_t):
        sn = run.snapshot(i)
        fl = sn["points"][sn["kind"] == 0]
        v, roll = run.body_at(ts)
        n_in.append(int(P.contains(v, fl).sum()))
        deck.append(deck_count(v, roll, run.rel, fl))
        if i % a.volume_every == 0 or i == len(run.snap_t) - 1:
            area.append(wetted_area(sn["points"], sn["kind"], dp))
            area_t.append(ts)
    n_in, deck, area = np.array(n_in), np.array(deck), np.array(area)
    print(f"fluid centres inside the polygon from the snapshots: max {n_in.max()} over "
          f"{len(n_in)} snapshots (at {int(np.count_nonzero(n_in))})")
    vol = nf * dp * dp
    print(f"fluid volume (a) count x dp^2: {vol[0]:.5f} m^2/m at the start, min {vol.min():.5f}, "
          f"max {vol.max():.5f}, end {vol[-1]:.5f} (relative range "
          f"{np.ptp(vol) / vol[0]:.2e})")
    print(f"fluid volume (b) wetted area (clipped Voronoi cells, {len(area)} snapshots): "
          f"{area[0]:.5f} "
          f"m^2/m at the start, min {area.min():.5f} ({100 * (area.min() / area[0] - 1):+.2f} %), "
          f"max {area.max():.5f} ({100 * (area.max() / area[0] - 1):+.2f} %), end "
          f"{area[-1]:.5f} ({100 * (area[-1] / area[0] - 1):+.2f} %)")
    if len(area) > 2:
        a1 = area[1:]
        print(f"  after the first output (t = {area_t[1]:.2f} s; the lattice start settles: "
              f"at dp 20 mm the "
              f"top row sank 0.13 dp in 0.04 s): range {100 * (a1.min() / a1[0] - 1):+.2f} .. "
              f"{100 * (a1.max() / a1[0] - 1):+.2f} %, end {100 * (a1[-1] / a1[0] - 1):+.2f} %")
    last = run.snap_t >= run.snap_t[-1] - a.periods * T - 1e-9
    k = int(np.argmax(deck))
    print(f"water on deck: max {deck.max()} fluid particles ({deck.max() * dp * dp * 1e4:.1f} "
          f"cm^2/m) at t = {run.snap_t[k]:.2f} s; on deck at {int(np.count_nonzero(deck[last]))} "
          f"of {int(last.sum())} snapshots of the last {a.periods} periods (max there "
          f"{deck[last].max()})")
    if a.png_dir:
        out = Path(a.png_dir)
        out.mkdir(parents=True, exist_ok=True)
        t_last = run.snap_t[-1]
        want = [t_last - T + (j + 1) * T / a.snapshots for j in range(a.snapshots)]
        idx = sorted({int(np.argmin(np.abs(run.snap_t - w))) for w in want} | {k})
        for i in idx:
            p = out / f"box_t{run.snap_t[i]:06.2f}.png"
            png(run, i, p)
            print(f"wrote {p} (water on deck: {deck[i]})")
    xdmf = Path(a.run).with_suffix(".xdmf")
    if xdmf.exists():
        print(f"ParaView: {xdmf} (all snapshots; field 'body' = 1 on body particles)")


if __name__ == "__main__":
    main()
