"""Dam break: surge front of the MPS solver against Martin & Moyce (1952), a = 2.25 in.

Square column a x 2a (n^2 = 2) at the left end of a dry tank 6a long; front position
Z = x_front / a against T = t sqrt(2 g / a). Figures: the mean relative error
over T in [1, 3] against the experiment (and against Koshizuka & Oka's 1996 MPS simulation);
with three resolutions, their convergence. The front is the leading edge of the largest
cluster of fluid particles linked by pairs closer than 2.1 dp (no lone spray droplet), plus
dp/2; ``front_nearest`` is a second measure that agrees to within 0.6 %.

    OMP_NUM_THREADS=1 python -m cosim_validation.martin_moyce --across 20 30 40

It drives the solver itself rather than run a case file through ``cosim.run.Runner``: it reads
the front of the largest connected cluster after every output interval, which a run file does
not hold.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from cosim import SolverDiverged
from cosim.config import build_settings
from cosim.validate import Outcome
from cosim_validation import pyplot
from cosim_validation.dam_break import CASE_DATA, read_csv
from solvers.mps import MPSSolver, Settings

A = 2.25 * 0.0254
G = 9.81


def front_nearest(m: MPSSolver) -> float:
    """Second front measure: largest x of a fluid particle with at least 3 particles (any kind,
    walls included) in its Verlet list (3.4 dp), plus dp/2."""
    fl = np.nonzero(m.kind == 0)[0]
    ip, ix = m._nl
    x = m.pos[fl, 0]
    nb = np.diff(ip)[fl]
    ok = nb >= 3
    return float(x[ok].max() + 0.5 * m.settings.dp)


def front(m: MPSSolver) -> float:
    """Leading edge of the connected water body: largest x of the fluid particles of the
    largest cluster linked by fluid-fluid pairs closer than re_n (2.1 dp), plus dp/2 (the
    particle's cell). Detached droplets ahead of the surge do not count, as in Martin & Moyce's
    photographs, where the front is the edge of the continuous surge."""
    fl = np.nonzero(m.kind == 0)[0]
    ip, ix = m._nl
    rows = np.repeat(np.arange(m.pos.shape[0]), np.diff(ip))
    isf = m.kind == 0
    sel = isf[rows] & isf[ix]
    i, j = rows[sel], ix[sel]
    close = np.hypot(*(m.pos[j] - m.pos[i]).T) < m.re_n
    loc = -np.ones(m.pos.shape[0], np.int64)
    loc[fl] = np.arange(fl.size)
    g = sp.coo_matrix((np.ones(int(close.sum())), (loc[i[close]], loc[j[close]])),
                      shape=(fl.size, fl.size))
    _, lab = connected_components(g, directed=False)
    main = lab == np.bincount(lab).argmax()
    return float(m.pos[fl[main], 0].max() + 0.5 * m.settings.dp)


def observed_order(h: np.ndarray, diffs: tuple[float, float]) -> float:
    """Order p of ``|u_h0 - u_h1| / |u_h1 - u_h2| = (h0^p - h1^p) / (h1^p - h2^p)`` (three
    resolutions h0 > h1 > h2, any ratios), by bisection on p in [0.01, 10]; NaN if none."""
    target = diffs[0] / diffs[1]
    f = lambda p: (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - target  # noqa: E731
    lo, hi = 0.01, 10.0
    if f(lo) * f(hi) > 0:
        return float("nan")
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def run(across: int = 40, formulation: str = "lownoise", t_star_end: float = 3.2,
        verbose: bool = False, extra: dict | None = None) -> dict:
    """Run the dam break with ``across`` particles over the column width a; returns T, Z,
    the mean relative error over T in [1, 3] and the wall time."""
    dp = A / across
    s = build_settings(Settings, {
        "dp": dp, "formulation": formulation,
        "tank": {"length": 6 * A, "depth": 2 * A, "water_x1": A, "wall_height": 1.5 * A},
        **(extra or {})})
    m = MPSSolver(s)
    m.initialize(0.0)
    scale = math.sqrt(2 * G / A)
    t_end = t_star_end / scale
    out_dt = 0.05 / scale
    T, Z, Zn = [0.0], [front(m) / A], [front_nearest(m) / A]
    t0 = time.perf_counter()
    while m.time < t_end - 1e-12:
        m.advance(out_dt)
        T.append(m.time * scale)
        Z.append(front(m) / A)
        Zn.append(front_nearest(m) / A)
    wall = time.perf_counter() - t0
    T, Z, Zn = np.array(T), np.array(Z), np.array(Zn)
    exp = read_csv("martin_moyce_1952_a2.25in.csv")
    sel = (exp[:, 0] >= 1.0) & (exp[:, 0] <= 3.0)
    zs = np.interp(exp[sel, 0], T, Z)
    err = float(np.mean(np.abs(zs - exp[sel, 1]) / exp[sel, 1]))
    bias = float(np.mean((zs - exp[sel, 1]) / exp[sel, 1]))
    zn = np.interp(exp[sel, 0], T, Zn)
    # beside the plain error: the error after the best shift of the time origin (the gate
    # of the experiment opens in finite time: its front lags from the start, data README)
    shifts = np.linspace(0.0, 0.6, 61)
    errs = [np.mean(np.abs(np.interp(exp[sel, 0] - d, T, Z) - exp[sel, 1]) / exp[sel, 1])
            for d in shifts]
    k = int(np.argmin(errs))
    exp2 = read_csv("martin_moyce_1952_a1.125in.csv")
    sel2 = (exp2[:, 0] >= 1.0) & (exp2[:, 0] <= 3.0)
    err2 = float(np.mean(np.abs(np.interp(exp2[sel2, 0], T, Z) - exp2[sel2, 1]) / exp2[sel2, 1]))
    err_n = float(np.mean(np.abs(zn - exp[sel, 1]) / exp[sel, 1]))
    # beside the experiment: against the original MPS paper's own simulation, at the
    # experiment's times (KO1996's series ends at T = 2.94)
    ko = read_csv("koshizuka_oka_1996_mps_front.csv", CASE_DATA)
    sel_ko = sel & (exp[:, 0] <= ko[-1, 0])
    z_ko = np.interp(exp[sel_ko, 0], ko[:, 0], ko[:, 1])
    err_ko = float(np.mean((np.interp(exp[sel_ko, 0], T, Z) - z_ko) / z_ko))
    if verbose:
        for te, ze, zz, zq in zip(exp[sel, 0], exp[sel, 1], zs, zn, strict=True):
            print(f"  T = {te:5.3f}  Z exp {ze:5.3f}  MPS {zz:5.3f} (furthest particle {zq:5.3f})")
    return {"T": T, "Z": Z, "err": err, "bias": bias, "err_nearest": err_n, "wall": wall,
            "shift": float(shifts[k]), "err_ko_mps": err_ko, "err_shifted": float(errs[k]),
            "err_small": err2,
            "steps": m.step_count, "n_fluid": m.n_fluid0, "dp": dp, "Z_at_T": zs,
            "T_exp": exp[sel, 0]}


def check(quick: bool, plots: Path) -> Outcome:
    """Low-noise MPS at 10 / 15 / 20 particles across (and 40 in the full version) against the
    experiment and Koshizuka & Oka's MPS, with the bounds of
    tests/verification/test_mps_dam_break.py; the convergence from the first three."""
    across = (10, 15, 20) if quick else (10, 15, 20, 40)
    res = [run(n) for n in across]
    figures, ok = {}, True
    for n, r in zip(across, res, strict=True):
        figures[f"a/dp = {n}: mean error vs Martin & Moyce; signed vs Koshizuka & Oka"] = (
            f"{100 * r['err']:.1f} %; {100 * r['err_ko_mps']:+.1f} %")
        ok &= r["err"] <= 0.20 and r["bias"] > 0.0
        if n >= 15:
            ok &= abs(r["err_ko_mps"]) <= 0.05
    if len(res) >= 3:
        d0 = float(np.mean(np.abs(res[1]["Z_at_T"] - res[0]["Z_at_T"])))
        d1 = float(np.mean(np.abs(res[2]["Z_at_T"] - res[1]["Z_at_T"])))
        p = observed_order(np.array([r["dp"] for r in res[:3]]), (d0, d1))
        figures["mean difference of Z between successive resolutions; observed order"] = (
            f"{d0:.3f} -> {d1:.3f}; {p:.2f}")
        ok &= d1 < d0 and p > 0.5
    exp = read_csv("martin_moyce_1952_a2.25in.csv")
    ko = read_csv("koshizuka_oka_1996_mps_front.csv", CASE_DATA)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(exp[:, 0], exp[:, 1], "ko", ms=4, label="Martin & Moyce 1952")
    ax.plot(ko[:, 0], ko[:, 1], "k--", label="Koshizuka & Oka 1996 (MPS)")
    for n, r in zip(across, res, strict=True):
        ax.plot(r["T"], r["Z"], label=f"MPS, a/dp = {n}")
    ax.set_xlabel("T = t (2g/a)^0.5")
    ax.set_ylabel("Z = x_front / a")
    ax.legend()
    fig.tight_layout()
    png = plots / "mps-dambreak.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return Outcome(figures, ok, png, note="a = 2.25 in, lownoise, T up to 3.2")

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--across", type=int, nargs="+", default=[20, 30, 40])
    ap.add_argument("--formulation", default="lownoise", choices=["plain", "lownoise"])
    ap.add_argument("--set", default="{}", help="solver settings as JSON, e.g. "
                    "'{\"wall_slip\": true}'")
    a = ap.parse_args()
    exp = read_csv("martin_moyce_1952_a2.25in.csv")
    ko = read_csv("koshizuka_oka_1996_mps_front.csv", CASE_DATA)
    sel = (exp[:, 0] >= 1.0) & (exp[:, 0] <= 3.0)
    z_ko = np.interp(exp[sel, 0], ko[:, 0], ko[:, 1])
    print(f"Koshizuka & Oka's 1996 MPS simulation against the experiment: mean |rel. error| "
          f"over T in [1, 3] = {100 * np.mean(np.abs(z_ko / exp[sel, 1] - 1)):.1f} %")
    res = []
    for n in a.across:
        try:
            r = run(n, a.formulation, verbose=True, extra=json.loads(a.set))
        except SolverDiverged as exc:
            print(f"a/dp = {n:3d}: DIVERGED ({exc})", flush=True)
            continue
        res.append(r)
        print(f"a/dp = {n:3d} (dp = {1e3 * r['dp']:.3f} mm, {r['n_fluid']} fluid, {r['steps']} "
              f"steps, {r['wall']:.0f} s): mean |rel. error| over T in [1, 3] = "
              f"{100 * r['err']:.1f} % (signed mean {100 * r['bias']:+.1f} %; furthest-particle "
              f"front {100 * r['err_nearest']:.1f} %)\n"
              f"    vs the a = 1.125 in column: {100 * r['err_small']:.1f} %; vs 2.25 in after "
              f"the best time-origin shift dT = {r['shift']:.2f}: {100 * r['err_shifted']:.1f} %"
              f"\n    vs Koshizuka & Oka's 1996 MPS simulation (signed mean, T in [1, 2.94]): "
              f"{100 * r['err_ko_mps']:+.1f} %",
              flush=True)
    if len(res) >= 3:
        r0, r1, r2 = res[-3:]
        d0 = float(np.mean(np.abs(r1["Z_at_T"] - r0["Z_at_T"])))
        d1 = float(np.mean(np.abs(r2["Z_at_T"] - r1["Z_at_T"])))
        h = np.array([r0["dp"], r1["dp"], r2["dp"]]) / A
        p = observed_order(h, (d0, d1))
        print(f"mean |dZ| between successive resolutions on [1, 3]: {d0:.4f} -> {d1:.4f} "
              f"({'decreasing' if d1 < d0 else 'NOT decreasing'}); observed order of Z(T) "
              f"{p:.2f}")
        errs = [100 * r["err"] for r in (r0, r1, r2)]
        print("error vs experiment: " + " -> ".join(f"{e:.1f} %" for e in errs)
              + (" (decreasing)" if errs[0] > errs[1] > errs[2] else " (NOT monotone)"))


if __name__ == "__main__":
    main()
