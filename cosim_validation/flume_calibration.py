"""The NTNU flume without the model: fnbem driven by the measured flap stroke, against the
measured wave probes of the calibration runs (Sundsdal, Greco, Hanssen & Lugni 2025).

    python -m cosim_validation.flume_calibration -o DIR [--quick] [--runs 1061 1101_1 1102]
                                                   [--set KEY=VALUE ...] [--no-run]

For each run R the case ``flume_R.toml`` beside this script runs through ``cosim.run.Runner``
(after ``cosim.checks.preflight``, as ``cosim run`` does) into ``DIR/flume_R.h5``; its gauges
are compared with the probes of the record ``data/R.csv`` that drives the flap.

The comparison, at WP1 (x = 3.00 m), WP4 (5.50 m) and WP6 (8.50 m): the first harmonic,
``a cos(omega t) + b sin(omega t)`` (plus a constant) fitted by least squares over whole
periods of the steady window, amplitude ``sqrt(a^2 + b^2)`` and phase ``atan2(-b, a)``
(eta = A cos(omega t + phase)), of the measured and of the computed elevation over the same
window of the run's time. The period: the mean of the stroke's up-crossing intervals while the
flap moves at full stroke. The steady window at a probe x: from the end of the flap's ramp
(the first cycle at 97 % of the full stroke) plus x / c_g to the earlier of the end of full
stroke plus x / c_g and the return of the front reflected at the beach's end,
(2 X_REFLECT - x) / c_g after the flap starts; c_g is linear theory's group velocity
(cosim.waves.group_velocity), the flap's start the first sample 2 % of the full stroke away
from rest.

Writes ``DIR/flume_calibration.md`` (the table: probe, measured amplitude and phase,
computed, errors; the wavenumber that the phase change from WP1 to WP6 gives, over linear
dispersion's; the scatter between the measured repetitions 1061_1, 1102_1 and their runs)
and ``DIR/flume_R.png`` (measured and computed elevation at WP1, WP4, WP6 with the window
shaded). ``--quick``: the coarse mesh of :data:`QUICK` and 14 s of the run (a window at WP1
only), for CI-sized checks. ``--no-run``: only the comparison, from the run files in DIR.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from cosim.case import Case, load_case, parse_override
from cosim.checks import preflight
from cosim.run import Runner
from cosim.signals import read_csv
from cosim.waves import group_velocity, wavenumber
from cosim_validation import CASES

HERE = CASES / "ship_section"
RUNS = ("1061", "1101_1", "1102")
REPEATS = {"1061": "1061_1", "1102": "1102_1"}
PROBES = {"WP1": (3.00, "WP_1 [m]"), "WP4": (5.50, "WP_4 [m]"), "WP6": (8.50, "WP_6 [m]")}
X_REFLECT = 13.20
"""Where the flume's beach ends (0.43 m before the end wall), m: the reflection point of the
steady window (the paper's reflection time takes the path model-beach-model as 12 m)."""
DEPTH = 1.0
STEADY = 0.97
"""A cycle of the stroke at this fraction of the full stroke counts as full stroke."""
QUICK = {"solvers.flume.mesh.free_surface": 180, "solvers.flume.mesh.bottom": 30,
         "solvers.flume.mesh.walls": 16, "case.t_end": 14.0}
"""Overrides of ``--quick``: 17 elements per wavelength at T = 0.897 s, 28 at 1.158 s."""


@dataclass
class Harmonic:
    amplitude: float  # m
    phase: float  # rad, eta = amplitude cos(omega t + phase)
    window: tuple[float, float]  # s, whole periods


def first_harmonic(t: np.ndarray, y: np.ndarray, omega: float,
                   window: tuple[float, float]) -> Harmonic | None:
    """Least-squares ``c + a cos(omega t) + b sin(omega t)`` over the whole periods of the
    window that start at its beginning; None when the window holds less than one period."""
    period = 2.0 * math.pi / omega
    n = math.floor((window[1] - window[0]) / period + 1e-9)
    if n < 1:
        return None
    lo, hi = window[0], window[0] + n * period
    m = (t >= lo - 1e-9) & (t < hi - 1e-9)
    A = np.column_stack((np.ones(m.sum()), np.cos(omega * t[m]), np.sin(omega * t[m])))
    _, a, b = np.linalg.lstsq(A, y[m], rcond=None)[0]
    return Harmonic(math.hypot(a, b), math.atan2(-b, a), (lo, hi))


@dataclass
class Flap:
    """What the stroke record says: period, start, full-stroke interval (record time, s)."""

    period: float
    start: float
    full: tuple[float, float]

    @property
    def omega(self) -> float:
        return 2.0 * math.pi / self.period


def flap_timing(t: np.ndarray, stroke: np.ndarray) -> Flap:
    """Period, start and full-stroke interval of a regular-wave stroke record."""
    rest = stroke[t < t[0] + 2.0].mean()
    s = stroke - rest
    up = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    tz = t[up] - s[up] * (t[up + 1] - t[up]) / (s[up + 1] - s[up])
    amp = np.array([0.5 * np.ptp(s[(t >= a) & (t < b)]) for a, b in zip(tz[:-1], tz[1:],
                                                                            strict=True)])
    full = np.nonzero(amp >= STEADY * np.median(amp[amp > 0.5 * amp.max()]))[0]
    k0, k1 = full[0], full[-1]
    period = float(np.mean(np.diff(tz[k0:k1 + 2])))
    start = float(t[np.argmax(np.abs(s) > 0.02 * amp[full].mean())])
    return Flap(period, start, (float(tz[k0]), float(tz[k1 + 1])))


def steady_window(flap: Flap, x: float, t_shift: float) -> tuple[float, float]:
    """The steady window at probe x in the run's time (module docstring)."""
    cg = group_velocity(flap.omega, DEPTH)
    lo = flap.full[0] + x / cg
    hi = min(flap.full[1] + x / cg, flap.start + (2.0 * X_REFLECT - x) / cg)
    return lo - t_shift, hi - t_shift


def measured(run: str) -> tuple[np.ndarray, dict[str, np.ndarray], Flap]:
    names, data, _ = read_csv(HERE / "data" / f"{run}.csv")
    cols = {n: data[:, i] for i, n in enumerate(names)}
    t = cols["Time [s]"]
    return t, cols, flap_timing(t, cols["WM_Position [m]"])


def computed(path: Path, solver: str = "flume") -> tuple[np.ndarray, np.ndarray]:
    with h5py.File(path, "r") as f:
        g = f[f"{solver}/series"]
        return g["time"][:], g["eta"][:]


def wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    return -((-angle + math.pi) % (2.0 * math.pi) - math.pi)


def simulate(run: str, out: Path, overrides: dict, execute: bool = True) -> tuple[Path, Case]:
    """Run the case of ``run`` into ``out/flume_RUN.h5`` (``execute = False``: only load it)."""
    case = load_case(HERE / f"flume_{run}.toml", overrides)
    preflight(case)
    h5 = out / f"flume_{run}.h5"
    if execute:
        Runner(case, h5, overwrite=True).run()
    return h5, case


def compare(run: str, h5: Path, case: Case) -> tuple[list[dict], dict]:
    s = case.solvers["flume"].settings
    t_shift = s.wavemaker.signal.t_shift
    gauges = list(s.output.gauges)
    t_rec, cols, flap = measured(run)
    tc, eta = computed(h5)
    rows = []
    for probe, (x, col) in PROBES.items():
        win = steady_window(flap, x, t_shift)
        win = (win[0], min(win[1], float(tc[-1])))
        meas = first_harmonic(t_rec - t_shift, cols[col], flap.omega, win)
        comp = first_harmonic(tc, eta[:, gauges.index(x)], flap.omega, win)
        row = {"run": run, "probe": probe, "x": x, "window": win, "meas": meas, "comp": comp}
        if meas and comp:
            row["amp_err"] = comp.amplitude / meas.amplitude - 1.0
            row["phase_err"] = math.degrees(wrap(comp.phase - meas.phase))
        rows.append(row)
    return rows, {"flap": flap, "t_shift": t_shift, "t_rec": t_rec, "cols": cols, "tc": tc,
                  "eta": eta, "gauges": gauges}


def wavenumbers(run: str, rows: list[dict], omega: float) -> str | None:
    """The wavenumber from the phase change between WP1 and WP6 (measured and computed)
    over linear dispersion's: a line of the table of :func:`main`."""
    r1 = next((r for r in rows if r["probe"] == "WP1" and r["comp"]), None)
    r6 = next((r for r in rows if r["probe"] == "WP6" and r["comp"]), None)
    if r1 is None or r6 is None:
        return None
    k = wavenumber(omega, DEPTH)
    dx = r6["x"] - r1["x"]
    out = []
    for side in ("meas", "comp"):
        dphi = r1[side].phase - r6[side].phase   # eta ~ cos(omega t - k x): k dx = -dphi
        n = round((k * dx - dphi) / (2.0 * math.pi))
        out.append((dphi + 2.0 * math.pi * n) / dx / k)
    return f"| {run} | {k:.4f} | {out[0]:.4f} | {out[1]:.4f} |"


def repeat_scatter(run: str) -> list[str]:
    """The first harmonic of the repetition against the run, each in its own steady window
    and phase taken relative to its own stroke's: the measured scatter."""
    rep = REPEATS.get(run)
    if rep is None or not (HERE / "data" / f"{rep}.csv").is_file():
        return []
    out = []
    fits = {}
    for r in (run, rep):
        t, cols, flap = measured(r)
        wm = first_harmonic(t, cols["WM_Position [m]"], flap.omega,
                            (flap.full[0], flap.full[1]))
        fits[r] = {}
        for probe, (x, col) in PROBES.items():
            h = first_harmonic(t, cols[col], flap.omega, steady_window(flap, x, 0.0))
            fits[r][probe] = (h, wm)
    for probe in PROBES:
        (ha, wa), (hb, wb) = fits[run][probe], fits[rep][probe]
        if ha is None or hb is None:
            continue
        da = hb.amplitude / ha.amplitude - 1.0
        dp = math.degrees(wrap((hb.phase - wb.phase) - (ha.phase - wa.phase)))
        out.append(f"| {rep} vs {run} | {probe} | {100 * da:+.1f} % | {dp:+.1f} deg |")
    return out


def plot(run: str, data: dict, rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), 1, figsize=(10, 2.6 * len(rows)), sharex=True)
    t_rec = data["t_rec"] - data["t_shift"]
    for ax, row in zip(np.atleast_1d(axes), rows, strict=True):
        x, col = PROBES[row["probe"]]
        m = (t_rec >= data["tc"][0]) & (t_rec <= data["tc"][-1])
        ax.plot(t_rec[m], 1e3 * data["cols"][col][m], "k-", lw=0.8,
                label=f"measured {row['probe']}, x = {x:.2f} m")
        ax.plot(data["tc"], 1e3 * data["eta"][:, data["gauges"].index(x)], "r-", lw=0.8,
                label=f"fnbem, x = {x:.2f} m")
        fit = row["comp"] or row["meas"]
        if fit is not None:
            ax.axvspan(*fit.window, color="0.85", zorder=0, label="steady window")
        ax.set_ylabel("eta (mm)")
        ax.legend(loc="upper left", fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel(f"t (s) of the run (record time - {data['t_shift']:g} s)")
    fig.suptitle(f"NTNU flume, calibration run {run}: T = {data['flap'].period:.3f} s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(rows: list[dict]) -> list[str]:
    lines = ["| run | probe | x (m) | window (s) | measured A (mm), phase (deg) | "
             "fnbem A (mm), phase (deg) | A error | phase error |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m, c = r["meas"], r["comp"]
        win = f"{r['window'][0]:.1f}-{r['window'][1]:.1f}"
        if m is None or c is None:
            lines.append(f"| {r['run']} | {r['probe']} | {r['x']:.2f} | {win} | "
                         "no whole period | | | |")
            continue
        lines.append(
            f"| {r['run']} | {r['probe']} | {r['x']:.2f} | {m.window[0]:.1f}-{m.window[1]:.1f} | "
            f"{1e3 * m.amplitude:.2f}, {math.degrees(m.phase):.1f} | "
            f"{1e3 * c.amplitude:.2f}, {math.degrees(c.phase):.1f} | "
            f"{100 * r['amp_err']:+.1f} % | {r['phase_err']:+.1f} deg |")
    return lines


def check(quick: bool, plots: Path):
    """The report's figures: first-harmonic amplitude and phase at the probes against the
    measured ones (within 5 % and 10 deg). ``quick``: run 1061 on the coarse mesh, WP1 only."""
    import tempfile

    from cosim.validate import Outcome

    runs = ("1061",) if quick else ("1061", "1101_1", "1102")
    overrides = dict(QUICK) if quick else {}
    figures, ok, png = {}, True, None
    with tempfile.TemporaryDirectory() as tmp:
        for run in runs:
            h5, case = simulate(run, Path(tmp), overrides)
            rows, data = compare(run, h5, case)
            for r in rows:
                if "amp_err" not in r or (quick and r["probe"] != "WP1"):
                    continue
                figures[f"{run} {r['probe']}: amplitude vs measured; phase"] = (
                    f"{100 * r['amp_err']:+.1f} %; {r['phase_err']:+.1f} deg")
                ok &= abs(r["amp_err"]) <= 0.05 and abs(r["phase_err"]) <= 10.0
            if png is None:
                png = plots / "flume-calibration.png"
                plot(run, data, [r for r in rows if r["comp"] is not None], png)
    return Outcome(figures, ok, png, note="quick: 1061 on the coarse mesh" if quick else "")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", required=True, type=Path, help="directory for the run "
                    "files, the table and the plots")
    ap.add_argument("--quick", action="store_true", help="coarse mesh, 14 s (WP1 only)")
    ap.add_argument("--runs", nargs="+", default=list(RUNS), help="calibration runs")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="change a key of the case files, as cosim run --set")
    ap.add_argument("--no-run", action="store_true", help="compare the run files already in "
                    "the directory (of the same case files and --set) without running")
    args = ap.parse_args(argv)
    args.output.mkdir(parents=True, exist_ok=True)
    overrides = dict(QUICK) if args.quick else {}
    overrides.update(parse_override(s) for s in args.set)
    rows = []
    scatter = []
    ks = []
    for run in args.runs:
        h5, case = simulate(run, args.output, overrides, execute=not args.no_run)
        r, data = compare(run, h5, case)
        plot(run, data, r, args.output / f"flume_{run}.png")
        rows += r
        scatter += repeat_scatter(run)
        line = wavenumbers(run, r, data["flap"].omega)
        ks += [line] if line else []
        print("\n".join(table(r)[2:]), flush=True)
    lines = [f"# fnbem in the NTNU flume driven by the measured stroke{' (--quick)' * args.quick}",
             "", *table(rows)]
    if overrides:
        lines += ["", "Overrides: " + ", ".join(f"{k} = {v}" for k, v in overrides.items())]
    if ks:
        lines += ["", "Wavenumber from the phase change WP1 -> WP6, over linear dispersion's:", "",
                  "| run | k linear (rad/m) | measured / linear | fnbem / linear |",
                  "|---|---|---|---|", *ks]
    if scatter:
        lines += ["", "Measured repetitions (phase relative to each run's stroke):", "",
                  "| runs | probe | A | phase |", "|---|---|---|---|", *scatter]
    text = "\n".join(lines) + "\n"
    (args.output / "flume_calibration.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
