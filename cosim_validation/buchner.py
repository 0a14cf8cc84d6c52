"""Dam break on a vertical wall: pressure at Buchner's (2002) sensor P1 against the experiment.

Column H = 0.6 m high, W = 1.2 m wide at the left of a tank 3.22 m long; P1 on the right wall
0.16 m above the floor. Pressure p* = p/(rho g H) against t* = t sqrt(g/H). Figures: time of
the first impact peak, mean pressure over t* in [3.5, 5] (plateau), impulse over [2.4, 5.5],
for each formulation asked for.

The probe is the mean pressure of the fluid and wall particles within 2.1 dp of the sensor point
on the wall (a transducer integrates over its face), averaged in time over each output interval
of 0.01 in t* (2.5 ms; ``--instantaneous``: the value at the output time);
the series is smoothed by a running mean over 0.05 in t* before the peak is taken.
The first impact peak is the largest p* in t* in [2, 3.5]. As a diagnostic the script also
prints the figures of the right wall's wall particles within 2.1 dp of P1 alone.

Beside the experiment: the same figures of De Courcy et al.'s (2024) 2D
incompressible delta-SPH at H/dp = 400 at P1's height and at 0.06 m (with the MPS against
them), and of Lobovsky et al.'s (2014) experiment at P1's height at half scale
(``data/``), and the RMS difference from De Courcy et al.'s series over t* in [2.4, 5.5] with
the part of it faster than 0.1 in t* (noise). ``--heights`` adds probes at other heights on
the wall.

    OMP_NUM_THREADS=1 python -m cosim_validation.buchner --dp 0.01 --formulation lownoise plain
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from cosim import SolverDiverged
from cosim.validate import Outcome
from cosim_validation import pyplot
from cosim_validation.dam_break import (
    DECOURCY,
    ZP,
    G,
    H,
    L,
    buchner_solver,
    decourcy_wall_series,
    lobovsky_wall_series,
    next_substep,
    read_csv,
)
from solvers.mps import MPSSolver


def figures(ts: np.ndarray, ps: np.ndarray) -> dict:
    """First-peak time, plateau mean over [3.5, 5] and impulse over [2.4, 5.5] of p*(t*)."""
    dt = np.median(np.diff(ts))
    k = max(1, int(round(0.05 / dt)))
    sm = np.convolve(ps, np.ones(k) / k, mode="same")
    win = (ts >= 2.0) & (ts <= 3.5)
    t_peak = float(ts[win][np.argmax(sm[win])])
    pl = (ts >= 3.5) & (ts <= 5.0)
    imp = (ts >= 2.4) & (ts <= 5.5)
    return {"t_peak": t_peak, "p_peak": float(sm[win].max()), "plateau": float(ps[pl].mean()),
            "impulse": float(np.trapezoid(ps[imp], ts[imp]))}


def rms_against(ts: np.ndarray, ps: np.ndarray, ref: tuple[np.ndarray, np.ndarray],
                window: tuple[float, float] = (2.4, 5.5)) -> tuple[float, float]:
    """RMS difference of p*(t*) from a reference series over ``window`` and, of that, the
    part faster than 0.1 in t* (the RMS of p* minus its 0.1 running mean: noise)."""
    sel = (ts >= window[0]) & (ts <= window[1])
    diff = ps[sel] - np.interp(ts[sel], *ref)
    k = max(1, int(round(0.1 / np.median(np.diff(ts)))))
    slow = np.convolve(ps, np.ones(k) / k, mode="same")
    return float(np.sqrt(np.mean(diff**2))), float(np.sqrt(np.mean((ps - slow)[sel] ** 2)))


def run(dp: float = 0.01, formulation: str = "lownoise", t_star_end: float = 5.6,
        extra: dict | None = None, average: bool = True,
        heights: tuple[float, ...] = ()) -> dict:
    """Run the Buchner dam break; p* at P1 every 0.01 in t*. ``average``: each output is the
    time mean of the probe over the sub-steps since the last output (2.5 ms; a transducer
    integrates in time as over its face), else the value at the output time. ``heights``
    (m above the floor): further probes on the right wall, the same way; their series are
    in ``r["at"][z]``."""
    m = buchner_solver(dp, extra, formulation)
    s = m.settings
    scale = math.sqrt(G / H)
    out_dt = 0.01 / scale
    ts, ps, pw = [], [], []
    pz = {z: [] for z in heights}
    t0 = time.perf_counter()
    while m.time < t_star_end / scale - 1e-12:
        if average:
            t_out, acc, accw = m.time + out_dt, 0.0, 0.0
            accz = dict.fromkeys(heights, 0.0)
            while m.time < t_out - 1e-12:
                h = next_substep(m, t_out)   # equal sub-steps: no sliver at the end
                m.advance(h)
                acc += h * np.nan_to_num(m.probe_pressure(L, -H + ZP))
                accw += h * wall_pressure(m)
                for z in heights:
                    accz[z] += h * np.nan_to_num(m.probe_pressure(L, -H + z))
            p, q = acc / out_dt, accw / out_dt
            for z in heights:
                pz[z].append(accz[z] / out_dt / (s.rho * G * H))
        else:
            m.advance(out_dt)
            p, q = m.probe_pressure(L, -H + ZP), wall_pressure(m)
            for z in heights:
                pz[z].append(np.nan_to_num(m.probe_pressure(L, -H + z)) / (s.rho * G * H))
        ts.append(m.time * scale)
        ps.append(p / (s.rho * G * H))
        pw.append(q / (s.rho * G * H))
    r = figures(np.array(ts), np.nan_to_num(np.array(ps)))
    r["wall_probe"] = figures(np.array(ts), np.array(pw))
    r.update(wall=time.perf_counter() - t0, steps=m.step_count, n_fluid=m.n_fluid0,
             ts=np.array(ts), ps=np.array(ps), pw=np.array(pw),
             at={z: np.array(v) for z, v in pz.items()})
    return r


def wall_pressure(m: MPSSolver) -> float:
    """Diagnostic probe: mean pressure of the right wall's wall-layer particles within
    2.1 dp of P1 (the pressure the wall itself carries; the fluid particles next to a thin
    run-up sheet are often free-surface particles, p = 0, which the P1 probe
    averages in)."""
    sel = (m.kind == 1) & (m.pos[:, 0] > L) & (np.abs(m.pos[:, 1] - (-H + ZP)) < m.re_n)
    return float(m.p[sel].mean()) if np.any(sel) else 0.0


SETTINGS = {"wall_slip": True, "shifting": 0.01}   # the settings docs/validation.md quotes


def check(quick: bool, plots: Path) -> Outcome:
    """Low-noise MPS with ``SETTINGS`` at dp 20, 10 and 5 mm (quick: 20 mm; 5 mm takes about
    15 min) against De Courcy et al. at P1 and 0.06 m, with the bounds of
    tests/verification/test_mps_buchner.py (5 % from 10 mm down)."""
    dps = (0.02,) if quick else (0.02, 0.01, 0.005)
    low = min(DECOURCY)
    refs = {ZP: figures(*decourcy_wall_series()), low: figures(*decourcy_wall_series(low))}
    out, ok, runs = {}, True, []
    for dp in dps:
        r = run(dp, "lownoise", extra=SETTINGS, heights=(low,))
        runs.append((dp, r))
        bound = 0.10 if dp > 0.015 else 0.05
        for z, f in ((ZP, r), (low, figures(r["ts"], r["at"][low]))):
            ref = refs[z]
            dpl, dim = f["plateau"] / ref["plateau"] - 1, f["impulse"] / ref["impulse"] - 1
            out[f"dp {1e3 * dp:g} mm, {z} m: plateau; impulse (vs De Courcy et al.)"] = (
                f"{f['plateau']:.3f} ({100 * dpl:+.1f} %); {f['impulse']:.3f} "
                f"({100 * dim:+.1f} %)")
            ok &= abs(dpl) <= bound and abs(dim) <= bound
    exp = read_csv("buchner_2002_dambreak_P1.csv")
    e = figures(exp[:, 0], exp[:, 1])
    out["Buchner (2002) at P1: plateau; impulse"] = f"{e['plateau']:.3f}; {e['impulse']:.3f}"
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharex=True)
    axes[0].plot(exp[:, 0], exp[:, 1], "ko", ms=2, label="Buchner 2002")
    axes[0].plot(*decourcy_wall_series(), "r-", lw=2, label="De Courcy et al. 2024")
    axes[1].plot(*decourcy_wall_series(low), "r-", lw=2, label="De Courcy et al. 2024")
    from cosim_validation.buchner_plot import running_mean

    for k, (dp, r) in enumerate(runs):
        for ax, p in ((axes[0], np.nan_to_num(r["ps"])), (axes[1], r["at"][low])):
            ax.plot(r["ts"], p, lw=0.5, color=f"C{k}", alpha=0.3)
            ax.plot(r["ts"], running_mean(r["ts"], p), lw=1.5, color=f"C{k}",
                    label=f"MPS dp {1e3 * dp:g} mm (0.05 running mean; thin: raw)")
    for ax, title in zip(axes, (f"P1, {ZP} m", f"{low} m"), strict=True):
        ax.set_xlim(2.0, 5.6)
        ax.set_xlabel("t (g/H)^0.5")
        ax.set_title(title)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("p / (rho g H)")
    fig.tight_layout()
    png = plots / "mps-buchner.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return Outcome(out, ok, png, note="H = 0.6 m, lownoise, wall_slip, shifting 0.01")

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--formulation", nargs="+", default=["lownoise", "plain"])
    ap.add_argument("--set", default="{}", help="solver settings as JSON (both formulations)")
    ap.add_argument("--instantaneous", action="store_true",
                    help="probe value at the output times instead of the mean over each interval")
    ap.add_argument("--save", default="", help="write t*, p* of each run to SAVE_<formulation>.npz")
    ap.add_argument("--heights", type=float, nargs="*", default=[],
                    help="further probes on the right wall (m above the floor), compared with "
                    "the same experiment (diagnostic: where on the wall the record fits)")
    a = ap.parse_args()
    exp = read_csv("buchner_2002_dambreak_P1.csv")
    e = figures(exp[:, 0], exp[:, 1])
    c = figures(*decourcy_wall_series())
    lob = figures(*lobovsky_wall_series())
    low = min(DECOURCY)
    c_low = figures(*decourcy_wall_series(low))
    print(f"experiment: first peak t* = {e['t_peak']:.3f} (p* {e['p_peak']:.3f}), plateau "
          f"{e['plateau']:.3f}, impulse {e['impulse']:.3f}")
    print(f"De Courcy et al. 2024 (incompressible delta-SPH, H/dp = 400, same height): "
          f"first peak t* = {c['t_peak']:.3f} (p* {c['p_peak']:.3f}), "
          f"plateau {c['plateau']:.3f}, impulse {c['impulse']:.3f}; at {low} m: first peak "
          f"t* = {c_low['t_peak']:.3f} (p* {c_low['p_peak']:.3f}), plateau "
          f"{c_low['plateau']:.3f}, impulse {c_low['impulse']:.3f}")
    print(f"Lobovsky et al. 2014 (measured, half scale, 0.267 H): "
          f"first peak t* = {lob['t_peak']:.3f} (p* {lob['p_peak']:.3f}), plateau "
          f"{lob['plateau']:.3f}, impulse {lob['impulse']:.3f}")

    def against(r: dict, ref: dict, target: bool) -> str:
        tag = (lambda x: f", target {x} %") if target else (lambda x: "")
        return (f"first peak t* = {r['t_peak']:.3f} ({100 * (r['t_peak'] / ref['t_peak'] - 1):+.1f}"
                f" %{tag(10)}), p* {r['p_peak']:.3f}; plateau {r['plateau']:.3f} "
                f"({100 * (r['plateau'] / ref['plateau'] - 1):+.1f} %{tag(15)}); impulse "
                f"{r['impulse']:.3f} ({100 * (r['impulse'] / ref['impulse'] - 1):+.1f} %"
                f"{tag(15)})")

    for f in a.formulation:
        try:
            r = run(a.dp, f, extra=json.loads(a.set), average=not a.instantaneous,
                    heights=tuple(sorted({*a.heights, low})))
        except SolverDiverged as exc:
            print(f"{f:9s} dp = {a.dp} m: DIVERGED ({exc})", flush=True)
            continue
        if a.save:
            np.savez(f"{a.save}_{f}.npz", ts=r["ts"], ps=r["ps"], pw=r["pw"],
                     **{f"p_at_{z:g}": v for z, v in r["at"].items()})
        print(f"{f:9s} dp = {a.dp} m ({r['n_fluid']} fluid, {r['steps']} steps, "
              f"{r['wall']:.0f} s): {against(r, e, True)}", flush=True)
        print(f"{'':9s} against De Courcy et al.: {against(r, c, False)}", flush=True)
        print(f"{'':9s} at {low} m against De Courcy et al.: "
              f"{against(figures(r['ts'], r['at'][low]), c_low, False)}", flush=True)
        rms = rms_against(r["ts"], np.nan_to_num(r["ps"]), decourcy_wall_series())
        rms_low = rms_against(r["ts"], r["at"][low], decourcy_wall_series(low))
        print(f"{'':9s} RMS difference from De Courcy et al. over t* in [2.4, 5.5] (of which "
              f"faster than 0.1 in t*): P1 {rms[0]:.3f} ({rms[1]:.3f}), {low} m "
              f"{rms_low[0]:.3f} ({rms_low[1]:.3f})", flush=True)
        print(f"{'':9s} wall particles only (diagnostic): {against(r['wall_probe'], e, False)}",
              flush=True)
        for z in a.heights:
            v = r["at"][z]
            print(f"{'':9s} probe {z:.3f} m above the floor (diagnostic): "
                  f"{against(figures(r['ts'], v), e, False)}", flush=True)


if __name__ == "__main__":
    main()
