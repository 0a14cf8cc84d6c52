"""Violent shallow-water sloshing under pure sway: the MPS against Bouscasse, Antuono,
Colagrossi & Lugni (2013), series 5 (cases/sloshing/bouscasse_series5.toml).

    python -m cosim_validation.sloshing_bouscasse -o DIR [--across 6 9 15] [--dp DP ...]
                                                  [--set KEY=VALUE ...] [--quick] [--no-run]

Each resolution (``--across``: h/dp; ``--dp``: the spacing, m; h/dp must be a multiple of 3
for the 1 m tank to hold a whole number of spacings) runs the case file through
``cosim.run.Runner`` (after ``cosim.checks.preflight``, as ``cosim run`` does) into
``DIR/bouscasse_hN.h5`` (N = h/dp) and its wall time into ``DIR/bouscasse_hN.json``.
``--set`` changes keys of the case file for every run (a variant of the settings);
``--no-run`` only compares the run files already in DIR.

Figures, over t/T = 8.5-11 (T = 2 pi / omega, the sway period):

- the bores at the wave probe (0.05 m from the left wall, the highest fluid particle within dp
  of it plus dp/2, as a capacitance probe reads the top of the water): per period window
  [8.5, 9.5), [9.5, 10.5), [10.5, 11] T the arrival, the first up-crossing of eta =
  :data:`LEVEL` (linear interpolation), and the peak, the largest eta in the window, against
  the measured record's (its digitised points joined by straight lines); tolerances 0.02 T
  and 15 %;
- the RMS difference of the computed and measured elevation over the window (both
  interpolated at 0.001 T), over the largest measured elevation; at most 20 %;
- the same two of the probe read as the water column over it (series ``eta_column``, where the
  run recorded it), beside the judged reading: spray above the bore does not count there;
- the fluid volume: the particle count (constant unless the solver loses particles) and the
  compression of the interior, the mean number density of the fluid particles that are off
  the free surface and have no free-surface neighbour within re_n, over n0, at every snapshot
  (its change is the change of the volume the particles fill; at most 0.5 %);
- the fluid particles whose centre is outside the tank, x in [0, L], z in [-h, wall top], at
  every snapshot (none allowed);
- the wall pressure at the bore impacts: per period window the largest 2.5 ms mean (the
  probes' ``probe_sample = "mean"`` over each coupling step of 2.5 ms) at the two end-wall
  probes, 10 mm above the bottom; no measurement to match, so its change with dp;
- the fluid's mean kinetic energy (tank frame) per window: a periodic state repeats it;
- the run's wall time.

Writes ``DIR/sloshing_bouscasse.md`` (the tables) and ``DIR/sloshing_bouscasse.png`` (probe
elevation against the experiment, one line per resolution; left-wall pressure). ``--quick``:
h/dp = 6 over two periods, for a smoke run (volume, particles, time; no bores yet).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.case import Case, load_case, parse_override
from cosim.checks import preflight
from cosim.errors import SolverDiverged, Stopped
from cosim.io.hdf5 import read_status
from cosim.results import open_run
from cosim.run import Runner
from cosim.signals import read_csv
from cosim_validation import CASES, pyplot

HERE = CASES / "sloshing"
CASE = HERE / "bouscasse_series5.toml"
DATA = HERE / "data" / "bouscasse_2013_series5_probe.csv"
H = 0.03                                  # water depth, m
WINDOWS = (8.5, 9.5, 10.5, 11.0)          # t/T: one bore in each
LEVEL = 0.02                              # m: the bore arrives when eta rises through this
QUICK = {"across": 6, "periods": 2.0}
TOL = {"arrival": 0.02, "peak": 0.15, "rms": 0.20, "volume": 0.005}


@dataclass
class Result:
    """The figures of one resolution."""

    across: int
    dp: float
    t: np.ndarray              # t/T of the records
    eta: np.ndarray            # probe elevation, m (the highest particle: series eta)
    eta_column: np.ndarray | None        # the water column's reading (eta_column), if recorded
    p_wall: np.ndarray         # (records, 2): left and right wall probes, Pa (2.5 ms means)
    bores: list[tuple[float, float]]     # (arrival t/T, peak m) per window
    rms: float                 # over the largest measured elevation
    bores_column: list[tuple[float, float]]   # the same of the water column's reading
    rms_column: float
    n_fluid: tuple[float, float]         # the particle count's min and max
    compression: float         # largest |mean interior n / n0 - 1| over the snapshots
    outside: int               # most fluid centres outside the tank in any snapshot
    impacts: np.ndarray        # (windows, 2): the largest wall pressure per window, Pa
    energy: np.ndarray         # (windows,): the fluid's mean kinetic energy per window, J/m
    wall: float | None         # run's wall time, s
    n_total: int               # particles of every kind
    t_end: float               # t/T the run reached
    status: str                # the run file's status ("finished", "SolverDiverged: ...")


def measured() -> tuple[np.ndarray, np.ndarray]:
    """The experiment's (t/T, eta in m)."""
    _, data, _ = read_csv(DATA)
    return data[:, 0], data[:, 1]


def across_of(dp: float) -> int:
    return int(round(H / dp))


def simulate(across: int, out: Path, periods: float | None = None, execute: bool = True,
             extra: dict | None = None) -> tuple[Path, Case]:
    """Run the case at h/dp = across (and the ``extra`` overrides, as ``cosim run --set``)
    into ``out/bouscasse_hN.h5`` (``execute = False``: only load it); the wall time goes to
    ``out/bouscasse_hN.json``."""
    overrides = {**(extra or {}), "solvers.tank.dp": H / across}
    case = load_case(CASE, overrides)
    if periods is not None:
        overrides["case.t_end"] = round(periods * case.solvers["tank"].settings.sway.period, 2)
        case = load_case(CASE, overrides)
    h5 = out / f"bouscasse_h{across}.h5"
    if execute:
        preflight(case)
        t0 = time.perf_counter()
        try:
            Runner(case, h5, overwrite=True).run()
        except SolverDiverged as exc:   # the run file keeps the records up to the stop
            print(f"h/dp = {across}: the run stopped: {exc}", flush=True)
        wall = time.perf_counter() - t0
        h5.with_suffix(".json").write_text(json.dumps({"wall_s": wall}) + "\n")
    return h5, case


def bores(t: np.ndarray, eta: np.ndarray) -> list[tuple[float, float]]:
    """(arrival, peak) in each window of :data:`WINDOWS` that the record covers: the first
    up-crossing of :data:`LEVEL` (NaN if none) and the largest eta."""
    out = []
    for a, b in zip(WINDOWS[:-1], WINDOWS[1:], strict=True):
        sel = (t >= a) & (t <= b)
        if sel.sum() < 2 or t[sel][-1] < b - 0.05:
            continue
        ts, es = t[sel], eta[sel]
        up = np.nonzero((es[:-1] < LEVEL) & (es[1:] >= LEVEL))[0]
        arrival = float("nan")
        if up.size:
            i = int(up[0])
            arrival = float(ts[i] + (LEVEL - es[i]) * (ts[i + 1] - ts[i]) / (es[i + 1] - es[i]))
        out.append((arrival, float(np.nanmax(es))))
    return out


def rms_difference(t: np.ndarray, eta: np.ndarray) -> float:
    """RMS of computed - measured over the measured record's span in the window (both
    interpolated every 0.001 T), over the largest measured elevation; NaN if the run does not
    cover it."""
    tm, em = measured()
    lo, hi = max(WINDOWS[0], tm[0]), min(WINDOWS[-1], tm[-1])
    if t[-1] < hi:
        return float("nan")
    grid = np.arange(lo, hi, 0.001)
    d = np.interp(grid, t, eta) - np.interp(grid, tm, em)
    return float(np.sqrt(np.mean(d * d)) / em.max())


def interior_density(points: np.ndarray, kind: np.ndarray, surface: np.ndarray, dp: float,
                     re: float, n0: float) -> float:
    """Mean number density over n0 of the fluid particles off the free surface with no
    free-surface particle within re (weight re/r - 1 over the particles of every kind)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(points)
    pairs = tree.query_pairs(re, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    r = np.hypot(*(points[i] - points[j]).T)
    w = np.where(r > 0, re / np.maximum(r, 1e-12 * dp) - 1.0, 0.0)
    n = np.bincount(i, w, points.shape[0]) + np.bincount(j, w, points.shape[0])
    fl = kind == 0
    near_surface = surface.astype(bool) & fl
    touched = np.zeros(points.shape[0], dtype=bool)
    touched[i[near_surface[j]]] = True
    touched[j[near_surface[i]]] = True
    deep = fl & ~near_surface & ~touched
    return float(n[deep].mean() / n0) if deep.any() else float("nan")


def analyse(h5: Path, case: Case) -> Result:
    from solvers.mps.geometry import lattice_constants

    s = case.solvers["tank"].settings
    period = s.sway.period
    run = open_run(h5)
    ser = run["tank"].series
    t = ser["eta"].time / period
    eta = np.asarray(ser["eta"].values)[:, 0]
    col = np.asarray(ser["eta_column"].values)[:, 0] if "eta_column" in ser else None
    p = np.asarray(ser["probe_p"].values)
    nf = np.asarray(ser["n_fluid"].values)
    dp = s.dp
    re = s.re_n * dp
    n0 = lattice_constants(re, 0, dp)[0]
    top = s.tank.water_level + s.tank.wall_height
    comp, outside, n_total = 0.0, 0, 0
    ref = None
    for snap in run["tank"].snapshots:
        pts, kind = snap.points, snap["kind"]
        n_total = pts.shape[0]
        d = interior_density(pts, kind, snap["free_surface"], dp, re, n0)
        ref = d if ref is None else ref
        comp = max(comp, abs(d / ref - 1.0))
        fl = kind == 0
        x, z = pts[fl, 0], pts[fl, 1]
        outside = max(outside, int(np.count_nonzero(
            (x < 0) | (x > s.tank.length) | (z < -s.tank.depth) | (z > top))))
    impacts, energy = [], []
    ke = np.asarray(ser["kinetic_energy"].values)
    for a, b in zip(WINDOWS[:-1], WINDOWS[1:], strict=True):
        sel = (t >= a) & (t <= b)
        if sel.any() and t[sel][-1] >= b - 0.05:
            impacts.append(np.nanmax(p[sel], axis=0))
            energy.append(float(ke[sel].mean()))
    side = h5.with_suffix(".json")
    wall = json.loads(side.read_text())["wall_s"] if side.exists() else None
    return Result(across_of(dp), dp, t, eta, col, p, bores(t, eta), rms_difference(t, eta),
                  bores(t, col) if col is not None else [],
                  rms_difference(t, col) if col is not None else float("nan"),
                  (float(nf.min()), float(nf.max())), comp, outside,
                  np.array(impacts).reshape(-1, 2), np.array(energy), wall, n_total,
                  float(t[-1]),
                  read_status(h5))


def judge(r: Result) -> dict[str, bool]:
    """Each figure of one resolution against its tolerance (TOL)."""
    ref = bores(*measured())
    ok = {"ran to the end": r.status == "finished"}
    if r.bores:
        ok["arrival"] = all(abs(c[0] - m[0]) <= TOL["arrival"]
                            for c, m in zip(r.bores, ref, strict=True))
        ok["peak"] = all(abs(c[1] / m[1] - 1) <= TOL["peak"]
                         for c, m in zip(r.bores, ref, strict=True))
    if r.rms == r.rms:
        ok["rms"] = r.rms <= TOL["rms"]
    ok["volume"] = r.compression <= TOL["volume"] and r.n_fluid[0] == r.n_fluid[1]
    ok["in tank"] = r.outside == 0
    return ok


def table(results: list[Result]) -> list[str]:
    ref = bores(*measured())
    lines = ["Bores at the probe (arrival t/T; peak eta, mm), computed - measured:", "",
             "| h/dp | dp (mm) | " + " | ".join(f"bore {k + 1}" for k in range(len(ref)))
             + " | RMS / max measured |", "|---|---|" + "---|" * (len(ref) + 1),
             "| measured | | " + " | ".join(f"{a:.3f}; {1e3 * b:.1f}" for a, b in ref)
             + " | |"]
    rows = [(r, r.bores, r.rms, "") for r in results]
    rows += [(r, r.bores_column, r.rms_column, " (water column)") for r in results
             if r.eta_column is not None]
    for r, bs, rms_value, label in rows:
        cells = [f"{c[0]:.3f} ({c[0] - m[0]:+.3f} T); {1e3 * c[1]:.1f} "
                 f"({100 * (c[1] / m[1] - 1):+.0f} %)"
                 for c, m in zip(bs, ref, strict=False)]
        cells += ["(not reached)"] * (len(ref) - len(cells))
        rms = f"{100 * rms_value:.1f} %" if rms_value == rms_value else "-"
        lines.append(f"| {r.across}{label} | {1e3 * r.dp:.3f} | " + " | ".join(cells)
                     + f" | {rms} |")
    lines += ["", "Volume, particles, wall pressure at the impacts (largest 2.5 ms mean per "
              "window, left; right wall, Pa), run time:", "",
              "| h/dp | particles | n_fluid | interior n/n0 change | fluid outside the tank "
              "| impacts left | impacts right | mean kinetic energy (J/m) | run (t/T) "
              "| wall time |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        wall = f"{r.wall / 60:.1f} min" if r.wall is not None else "not recorded"
        nf = f"{r.n_fluid[0]:.0f}" + ("" if r.n_fluid[0] == r.n_fluid[1]
                                       else f"-{r.n_fluid[1]:.0f}")
        left, right = (", ".join(f"{v:.0f}" for v in r.impacts[:, k])
                       + (f" (mean {r.impacts[:, k].mean():.0f})" if r.impacts.size else "-")
                       for k in (0, 1))
        lines.append(f"| {r.across} | {r.n_total} | {nf} | {100 * r.compression:.2f} % | "
                     f"{r.outside} | {left} | {right} | "
                     f"{', '.join(f'{e:.3f}' for e in r.energy) or '-'} | {r.t_end:.2f}"
                     + ("" if r.status == "finished" else f" ({r.status.split(':')[0]})")
                     + f" | {wall} |")
    return lines


def plot(results: list[Result], path: Path) -> None:
    plt = pyplot()
    tm, em = measured()
    fig, ax = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    ax[0].plot(tm, 1e3 * em, "ko", ms=3.5, label="experiment (Bouscasse et al. 2013)")
    for r in results:
        line, = ax[0].plot(r.t, 1e3 * r.eta, lw=1, label=f"MPS h/dp = {r.across}")
        if r.eta_column is not None:
            ax[0].plot(r.t, 1e3 * r.eta_column, lw=0.8, ls=":", color=line.get_color(),
                       label=f"h/dp = {r.across}, water column")
        ax[1].plot(r.t, 1e-3 * r.p_wall[:, 0], lw=0.8, label=f"h/dp = {r.across}")
    ax[0].axhline(1e3 * LEVEL, color="0.7", lw=0.6, ls="--")
    ax[0].set_ylabel("probe elevation (mm)")
    ax[0].legend(fontsize=8, loc="upper left")
    ax[0].set_title("Series 5: probe 0.05 m from the left wall")
    ax[1].set_ylabel("left wall, 10 mm up:\n2.5 ms mean pressure (kPa)")
    ax[1].set_xlabel("t / T")
    ax[1].legend(fontsize=8, loc="upper left")
    ax[1].set_xlim(WINDOWS[0], WINDOWS[-1])
    shown = [r.p_wall[(r.t >= WINDOWS[0]) & (r.t <= WINDOWS[-1]), 0] for r in results]
    top = max((np.nanmax(v) for v in shown if v.size), default=0.0)
    if top > 0:
        ax[1].set_ylim(0.0, 1.1e-3 * top)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def check(quick: bool, plots: Path):
    """The report's figures at h/dp = 9 over 11 periods (about 15 min on one core): bore
    arrivals and peaks, RMS difference, volume, particles in the tank, run time. No quick
    version: the comparison window starts after 8.5 periods."""
    import tempfile

    from cosim.validate import Outcome

    with tempfile.TemporaryDirectory() as tmp:
        h5, case = simulate(9, Path(tmp))
        r = analyse(h5, case)
    ref = bores(*measured())
    ok = judge(r)
    figures = {
        "bore arrivals - measured (T)": ", ".join(
            f"{c[0] - m[0]:+.3f}" for c, m in zip(r.bores, ref, strict=True)),
        "bore peaks vs measured": ", ".join(
            f"{100 * (c[1] / m[1] - 1):+.0f} %" for c, m in zip(r.bores, ref, strict=True)),
        "RMS difference / largest measured elevation": f"{100 * r.rms:.1f} %",
        "interior number density change; fluid outside the tank": (
            f"{100 * r.compression:.2f} %; {r.outside}"),
        "run wall time": f"{r.wall / 60:.1f} min",
    }
    png = plots / "sloshing-bouscasse.png"
    plot([r], png)
    return Outcome(figures, all(ok.values()), png, note=f"h/dp = 9, {r.n_total} particles")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", required=True, type=Path,
                    help="directory for the run files, the table and the plot")
    ap.add_argument("--across", type=int, nargs="+", default=None, metavar="N",
                    help="resolutions h/dp (multiples of 3; default 6 9 15)")
    ap.add_argument("--dp", type=float, nargs="+", default=None,
                    help="resolutions as spacings, m (h/dp a multiple of 3)")
    ap.add_argument("--quick", action="store_true", help="h/dp = 6 over two periods")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="change a key of the case file, as cosim run --set (a variant)")
    ap.add_argument("--no-run", action="store_true", help="compare the run files already in "
                    "the directory (of the same --set) without running")
    a = ap.parse_args(argv)
    extra = dict(parse_override(x) for x in a.set)
    a.output.mkdir(parents=True, exist_ok=True)
    across = [QUICK["across"]] if a.quick else list(a.across or [])
    across += [across_of(dp) for dp in a.dp or []]
    across = sorted(set(across or [6, 9, 15]))
    periods = QUICK["periods"] if a.quick else None
    results = []
    for n in across:
        try:
            h5, case = simulate(n, a.output, periods, execute=not a.no_run, extra=extra)
        except Stopped as exc:   # SIGTERM or Ctrl-C: the run file and a checkpoint are kept
            print(f"sloshing_bouscasse: {exc}", file=sys.stderr)
            return 128 + exc.signum
        results.append(analyse(h5, case))
        print("\n".join(table(results[-1:])[5:6]), flush=True)
    lines = ["# MPS against Bouscasse et al. (2013), series 5" + " (--quick)" * a.quick, "",
             *([f"Variant: {', '.join(a.set)}", ""] if a.set else []), *table(results), "",
             "Within tolerance (arrival 0.02 T, peak 15 %, RMS 20 %, volume 0.5 %, no fluid "
             "outside):", ""]
    for r in results:
        ok = judge(r)
        lines.append(f"- h/dp = {r.across}: " + ", ".join(
            f"{k} {'yes' if v else 'NO'}" for k, v in ok.items()))
    text = "\n".join(lines) + "\n"
    (a.output / "sloshing_bouscasse.md").write_text(text)
    plot(results, a.output / "sloshing_bouscasse.png")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
