"""Figures of the hybrid wave channel from run files written by ``cosim run``: wavelength by
zero crossings against linear dispersion and, when a fully nonlinear BEM run file of the same
channel is given, the free-surface RMS difference and first-crest position against it.

    python -m cosim_validation.wave_channel RUN.h5 [--reference FNBEM.h5] [--plots DIR]

With a reference, also the drift of phi on the matching line: the slope of its
spatial mean over t = 2-8 s (a linear fit) and its spatial standard deviation at t = 8 s, at
the reference's line points (``output.line_x`` on z = -``line_depth``), for the hybrid (the phi
its exchange hands the lower region) and for the fully nonlinear BEM.

The particle free surface of an MPS snapshot is the highest fluid particle per column plus
dp/2 (as ``MPSSolver.surface_elevation``); the FNBEM surface is its free-surface nodes. Both
are sampled on x in [x_min, x_max] (default 0.5-3.4 m: past the plunger, before the
damping zone).
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import h5py
import numpy as np

from cosim.io.hdf5 import open_run_file
from cosim.validate import Outcome
from cosim.waves import wavelength, wavelength_from_profile
from cosim_validation import CASES, pyplot, run_file

TIMES = (4.0, 4.5, 5.0, 7.5, 10.0)


def _snapshot(f: h5py.File, solver: str, t: float) -> dict[str, np.ndarray] | None:
    g = f[f"{solver}/snapshots"]
    times = g["time"][:]
    j = np.nonzero(np.isclose(times, t, atol=1e-6))[0]
    if not j.size:
        return None
    a, b = g["offset"][j[0]], g["offset"][j[0] + 1]
    return {k: g[k][a:b] for k in g if k not in ("time", "offset")}


def mps_profile(snap: dict, dp: float, xs: np.ndarray, level: float = 0.0) -> np.ndarray:
    pts = snap["points"]
    fl = snap["kind"] == 0
    x, z = pts[fl, 0], pts[fl, 1]
    out = np.full(xs.size, np.nan)
    for i, xc in enumerate(xs):
        sel = np.abs(x - xc) <= dp
        if np.any(sel):
            out[i] = z[sel].max() + 0.5 * dp - level
    return out


def fnbem_profile(snap: dict, xs: np.ndarray) -> np.ndarray:
    fs = snap["free_surface"] > 0.5
    x, z = snap["points"][fs, 0], snap["points"][fs, 1]
    o = np.argsort(x)
    return np.interp(xs, x[o], z[o])


def surface(path: Path, t: float, xs: np.ndarray) -> np.ndarray | None:
    with open_run_file(path, "r") as f:
        case = tomllib.loads(f["meta/case_toml"][()].decode())
        for name, tab in case["solvers"].items():
            if tab["type"] == "mps":
                snap = _snapshot(f, name, t)
                return None if snap is None else mps_profile(snap, tab["dp"], xs)
            if tab["type"] == "fnbem":
                snap = _snapshot(f, name, t)
                return None if snap is None else fnbem_profile(snap, xs)
    raise ValueError(f"{path}: no mps or fnbem solver")


def period_and_depth(path: Path) -> tuple[float, float]:
    with open_run_file(path, "r") as f:
        case = tomllib.loads(f["meta/case_toml"][()].decode())
    T, h = None, 0.0
    for tab in case["solvers"].values():
        wm = tab.get("wavemaker", {})
        if wm.get("period"):
            T = wm["period"]
        h = max(h, tab.get("depth", 0.0), tab.get("tank", {}).get("depth", 0.0))
    return float(T), float(h)


def running_mean(eta: np.ndarray, n: int) -> np.ndarray:
    """Centred running mean over n samples, ignoring NaN (columns without fluid)."""
    ok = np.isfinite(eta)
    kern = np.ones(n)
    num = np.convolve(np.where(ok, eta, 0.0), kern, mode="same")
    den = np.convolve(ok.astype(float), kern, mode="same")
    return np.where(den > 0, num / np.maximum(den, 1), np.nan)


def crests(xs: np.ndarray, eta: np.ndarray, min_height: float) -> np.ndarray:
    """Crest positions along x: the highest point of each stretch where the profile is above
    its mean level, kept where that point is at least ``min_height`` above it. One crest per
    wave even on a particle surface with dp-scale steps (smooth it first)."""
    ok = np.isfinite(eta)
    x, e = xs[ok], eta[ok] - np.nanmean(eta)
    up = e > 0.0
    out, i = [], 0
    while i < e.size:
        if not up[i]:
            i += 1
            continue
        j = i
        while j < e.size and up[j]:
            j += 1
        k = i + int(np.argmax(e[i:j]))
        if e[k] >= min_height:
            out.append(x[k])
        i = j
    return np.array(out)


def crest_offsets(xs: np.ndarray, eta: np.ndarray, ref: np.ndarray, height: float,
                  smooth_n: int) -> tuple[float, float, float]:
    """The leading crest of the reference (the crest farthest from the wavemaker that is at
    least a quarter of the reference height above the mean level), the distance to the run's
    nearest crest, and the largest such distance over all the reference's crests (m)."""
    e1 = running_mean(eta, smooth_n) if smooth_n > 1 else eta
    c1, c0 = crests(xs, e1, 0.25 * height), crests(xs, ref, 0.25 * height)
    if not c0.size or not c1.size:
        return np.nan, np.nan, np.nan
    d = np.array([np.min(np.abs(c1 - c)) for c in c0])
    return float(c0[-1]), float(d[-1]), float(d.max())


def phase_slope_wavelength(path: Path, period: float, xs: np.ndarray, t0: float,
                           t1: float, every: float = 0.1) -> tuple[float, float]:
    """Wavelength from the slope of the phase of the surface's first harmonic along x: at each
    x a least-squares fit of a + b t + c cos(w t) + d sin(w t) to eta(t) over [t0, t1], the
    phase unwrapped along x and fitted by a line; returns (2 pi / |slope|, the phase residual
    RMS in degrees). Unlike zero crossings it is not fooled by a steep, skewed wave or by the
    particle surface's steps."""
    ts = np.round(np.arange(t0, t1 + 1e-9, every), 6)
    rows = [surface(path, float(t), xs) for t in ts]
    keep = [i for i, r in enumerate(rows) if r is not None]
    if len(keep) < 8:
        raise ValueError(f"{path}: fewer than 8 snapshots in [{t0}, {t1}] s")
    ts, E = ts[keep], np.array([rows[i] for i in keep])
    w = 2.0 * np.pi / period
    M = np.column_stack((np.cos(w * ts), np.sin(w * ts), np.ones_like(ts), ts - ts.mean()))
    phase = np.full(xs.size, np.nan)
    for j in range(xs.size):
        ok = np.isfinite(E[:, j])
        if ok.sum() >= 8:
            c = np.linalg.lstsq(M[ok], E[ok, j], rcond=None)[0]
            phase[j] = np.arctan2(c[1], c[0])
    ok = np.isfinite(phase)
    ph = np.unwrap(phase[ok])
    k, b = np.polyfit(xs[ok], ph, 1)
    return 2.0 * np.pi / abs(k), float(np.degrees(np.std(ph - (k * xs[ok] + b))))


def phi_drift(run: Path, reference: Path, t0: float = 2.0, t1: float = 8.0,
              t_var: float = 8.0) -> dict | None:
    """Drift of phi on the matching line: the hybrid's (``coupling/<upper>->
    <lower>/phi``, interpolated at the reference's line points) and the fully nonlinear BEM's
    (``line_phi``). Returns, for each, the slope of the spatial mean over [t0, t1] (m^2/s per
    s) and the spatial standard deviation at t_var (m^2/s), with the line's x and depths;
    None if either file has no such record."""
    with open_run_file(reference, "r") as g:
        ref_case = tomllib.loads(g["meta/case_toml"][()].decode())
        name = next(iter(ref_case["solvers"]))
        out = ref_case["solvers"][name].get("output", {})
        if f"{name}/series/line_phi" not in g or not out.get("line_x"):
            return None
        tr, pr = g[f"{name}/series/time"][:], g[f"{name}/series/line_phi"][:]
    xl = np.asarray(out["line_x"], float)
    with open_run_file(run, "r") as f:
        keys = [k for k in f.get("coupling", {}) if "phi" in f[f"coupling/{k}"]]
        if not keys:
            return None
        g = f[f"coupling/{keys[0]}"]
        th, ph, pts = g["time"][:], g["phi"][:], g["points"][:]
    hyb = np.array([np.interp(xl, pts[j, :, 0], ph[j]) for j in range(th.size)])

    def figures(t, phi):
        m = phi.mean(axis=1)
        w = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        slope = float(np.polyfit(t[w], m[w], 1)[0]) if w.sum() >= 2 else float("nan")
        j = int(np.argmin(np.abs(t - t_var)))
        return slope, float(phi[j].std()), float(t[j])

    return {"x": xl, "ref_depth": float(out.get("line_depth", float("nan"))),
            "run_depth": float(-pts[0, :, 1].mean()), "run": figures(th, hyb),
            "ref": figures(tr, pr)}


def compare(run: Path, reference: Path, smooth: float = 0.0,
            times: tuple[float, ...] = TIMES) -> dict:
    """Wavelength by zero crossings (profiles at t = 7.5-10 s that the run has, over x in
    [0.5, 3.4] m, smoothed over ``smooth`` m) and against linear dispersion, and the RMS
    difference from the reference at ``times`` as a fraction of the reference's height."""
    T, h = period_and_depth(run)
    xs = np.arange(0.5, 3.4, 0.01)
    lams = []
    for t in (7.5, 8.0, 8.5, 9.0, 9.5, 10.0):
        eta = surface(run, t, xs)
        if eta is None:
            continue
        if smooth > 0:
            eta = running_mean(eta, max(1, int(round(smooth / 0.01))))
        try:
            lams.append(wavelength_from_profile(xs, eta - np.nanmean(eta)))
        except ValueError:
            pass
    rms, profiles = {}, {}
    for t in times:
        e1, e0 = surface(run, t, xs), surface(reference, t, xs)
        if e1 is None or e0 is None:
            continue
        ok = np.isfinite(e1)
        rms[t] = float(np.sqrt(np.mean((e1[ok] - e0[ok]) ** 2)) / (np.nanmax(e0) - np.nanmin(e0)))
        profiles[t] = (e1, e0)
    return {"wavelength": float(np.mean(lams)) if lams else float("nan"),
            "linear": wavelength(T, h), "rms": rms, "xs": xs, "profiles": profiles}


def _channel(name: str, t_end: float | None = None) -> dict:
    data = tomllib.loads((CASES / name).read_text())
    if t_end is not None:
        data["case"]["t_end"] = t_end
    return data


def check(quick: bool, plots: Path) -> Outcome:
    """The particle-free hybrid (``fnbem_bem_b.toml``) against the fully nonlinear BEM over
    the full depth, 5 s (quick) or 10 s; the full version also runs case (b) at dp 5 mm
    (``case_b.toml``, about 15 min on 2 threads)."""
    import tempfile

    t_end = 5.0 if quick else 10.0
    out, ok = {}, True
    with tempfile.TemporaryDirectory() as tmp:
        ref = run_file(_channel("fnbem_channel/case.toml", t_end), Path(tmp) / "fnb.h5")
        runs = [("particle-free hybrid (b)", "wave_channel/fnbem_bem_b.toml", 0.0, 0.01)]
        if not quick:
            runs.append(("case (b), dp 5 mm", "wave_channel/case_b.toml", 0.05, 0.10))
        shown = None
        for label, name, smooth, bound in runs:
            path = run_file(_channel(name, t_end), Path(tmp) / f"{Path(name).stem}.h5")
            c = compare(path, ref, smooth)
            out[f"{label}: RMS difference at t = " + " / ".join(f"{t:g}" for t in c["rms"])
                + " s"] = " / ".join(f"{100 * v:.1f}" for v in c["rms"].values()) + " %"
            ok &= bool(c["rms"]) and max(c["rms"].values()) < bound
            if np.isfinite(c["wavelength"]):
                err = c["wavelength"] / c["linear"] - 1
                out[f"{label}: wavelength (zero crossings) against linear"] = (
                    f"{c['wavelength']:.3f} m ({100 * err:+.1f} %)")
                if "dp 5 mm" in label:
                    ok &= abs(err) < 0.02
            shown = shown or (label, c)
    label, c = shown
    t_plot = max(c["profiles"])
    e1, e0 = c["profiles"][t_plot]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 2.6))
    ax.plot(c["xs"], 1e3 * e0, "k-", lw=1.2, label="fully nonlinear BEM, full depth")
    ax.plot(c["xs"], 1e3 * e1, "r--", lw=1, label=label)
    ax.set_xlabel("x (m)")
    ax.set_ylabel(f"eta at t = {t_plot:g} s (mm)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = plots / "wave-channel.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return Outcome(out, ok, png, note=f"plunger T = 1 s, h = 0.5 m, {t_end:g} s")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--reference", type=Path, help="fully nonlinear BEM run file")
    ap.add_argument("--depth", type=float, help="water depth for linear theory "
                    "(default: the deepest solver's)")
    ap.add_argument("--x-min", type=float, default=0.5)
    ap.add_argument("--x-max", type=float, default=3.4)
    ap.add_argument("--plots", type=Path, help="directory for a profile plot")
    ap.add_argument("--phase-slope", nargs=2, type=float, metavar=("T0", "T1"),
                    help="also the wavelength from the phase slope of the first harmonic "
                    "over t in [T0, T1] s (robust for steep or noisy surfaces)")
    ap.add_argument("--smooth", type=float, default=0.0,
                    help="running mean of the profile over this window (m) before the zero "
                    "crossings: removes the particle surface's dp-scale steps, which add "
                    "crossings that are not the wave's (0: off)")
    args = ap.parse_args(argv)
    T, h = period_and_depth(args.run)
    h = args.depth or h
    lam_lin = wavelength(T, h)
    xs = np.arange(args.x_min, args.x_max, 0.01)
    print(f"{args.run}: T = {T} s, h = {h} m, linear wavelength {lam_lin:.3f} m")
    lams, rows = [], []
    for t in (7.5, 8.0, 8.5, 9.0, 9.5, 10.0):
        eta = surface(args.run, t, xs)
        if eta is None:
            continue
        if args.smooth > 0:
            eta = running_mean(eta, max(1, int(round(args.smooth / 0.01))))
        try:
            lams.append(wavelength_from_profile(xs, eta - np.nanmean(eta)))
        except ValueError:
            pass
    if lams:
        lam = float(np.mean(lams))
        sm = f", profile smoothed over {args.smooth:g} m" if args.smooth > 0 else ""
        print(f"  wavelength (zero crossings about the mean level, x in [{args.x_min}, "
              f"{args.x_max}] m, {len(lams)} profiles t = 7.5-10 s{sm}): {lam:.3f} m, "
              f"{100 * (lam / lam_lin - 1):+.1f} % against linear theory")
    else:
        print("  wavelength: no profile with 3 zero crossings at t = 7.5-10 s")
    if args.phase_slope:
        t0, t1 = args.phase_slope
        try:
            lam_p, res = phase_slope_wavelength(args.run, T,
                                                np.arange(args.x_min, args.x_max, 0.02), t0, t1)
        except ValueError as e:     # e.g. a run that stopped before t0
            print(f"  wavelength (phase slope): not measured: {e}")
            lam_p = None
    if args.phase_slope and lam_p is not None:
        print(f"  wavelength (phase slope of the {1 / T:g}-Hz harmonic, x in [{args.x_min}, "
              f"{args.x_max}] m, t = {t0:g}-{t1:g} s): {lam_p:.3f} m, "
              f"{100 * (lam_p / lam_lin - 1):+.1f} % against linear theory (phase residual "
              f"{res:.1f} deg RMS)")
    if args.reference:
        for t in TIMES:
            e1, e0 = surface(args.run, t, xs), surface(args.reference, t, xs)
            if e1 is None or e0 is None:
                continue
            H = float(np.nanmax(e0) - np.nanmin(e0))
            ok = np.isfinite(e1)
            rms = float(np.sqrt(np.mean((e1[ok] - e0[ok]) ** 2)))
            c1, c0 = xs[np.nanargmax(e1)], xs[np.nanargmax(e0)]
            lead, d_lead, d_max = crest_offsets(xs, e1, e0, H,
                                                max(1, int(round(args.smooth / 0.01))))
            rows.append((t, e1, e0))
            print(f"  t = {t:4.1f} s: RMS difference {1e3 * rms:.1f} mm = {100 * rms / H:.1f} % "
                  f"of the reference height {1e3 * H:.1f} mm; leading crest at x = {lead:.2f} m "
                  f"off by {100 * d_lead / lam_lin:.1f} % of a wavelength (every crest within "
                  f"{100 * d_max / lam_lin:.1f} %); highest crest at x = {c1:.2f} m vs "
                  f"{c0:.2f} m ({100 * abs(c1 - c0) / lam_lin:.0f} %)")
    if args.reference:
        d = phi_drift(args.run, args.reference)
        if d is None:
            print("  phi drift: no phi on a matching line in the run, or no line_phi in the "
                  "reference")
        else:
            (s1, v1, tv), (s0, v0, _) = d["run"], d["ref"]
            print(f"  phi drift on the matching line ({d['x'].size} points, x = {d['x'][0]:g}-"
                  f"{d['x'][-1]:g} m; run on z = -{d['run_depth']:.4g} m, reference on z = "
                  f"-{d['ref_depth']:.4g} m): slope of the spatial mean over t = 2-8 s "
                  f"{s1:+.4f} m^2/s per s (reference {s0:+.4f}); spatial standard deviation "
                  f"at t = {tv:g} s {v1:.4f} m^2/s (reference {v0:.4f})")
    if args.plots and rows:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        args.plots.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(len(rows), 1, figsize=(8, 2 * len(rows)), sharex=True,
                               squeeze=False)
        for a, (t, e1, e0) in zip(ax[:, 0], rows, strict=True):
            a.plot(xs, 1e3 * e0, "k-", lw=1, label="fully nonlinear BEM")
            a.plot(xs, 1e3 * e1, "r-", lw=0.8, label=args.run.stem)
            a.set_ylabel(f"t={t:g} s\neta (mm)")
        ax[0, 0].legend(fontsize=7)
        ax[-1, 0].set_xlabel("x (m)")
        out = args.plots / f"{args.run.stem}_vs_reference.png"
        fig.savefig(out, dpi=100)
        print(f"  plot: {out}")


if __name__ == "__main__":
    main()
