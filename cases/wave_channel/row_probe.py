"""The matching row next to the plunger, coupling step by coupling step (where
the row sits under the plunger at fine dp; cases/wave_channel/README.md, "The hybrid").

    python cases/wave_channel/row_probe.py run CASE.toml OUT.npz [--length 2 --damp 1.2 2.0]
        [--t-end 3.5] [--json '{"solvers": {"upper": {"matching": {"head_level": "line"}}}}']
    python cases/wave_channel/row_probe.py show OUT.npz [OUT2.npz ...]

``run`` drives the case through the framework's coupling (optionally a shorter tank: the cheap
reproducer is a 2 m tank with damping over [1.2, 2] m) and records after every coupling step,
for the matching particles with x < 0.75 m: the row's z, the head q and kinetic head ke the row
reports (the sub-step means), the u_z handed to the row, the lower BEM's u_x, u_z and phi at
its nodes, and the net flux sum u_z dx of the whole row on both sides. With ``--clip-stats``
it also records, per pressure solve, the negative part of the PPE pressure (before the
clipping of ``clip_negative``) of the fluid near the row under the plunger and at x in
[0.5, 1] m.

``show`` prints per 1 s window (shifted by 0.5 s): the row's period-mean displacement against
its mean over x > 0.5 m (mm, x bins), the period-mean u_z of the BEM and handed to the row
(mm/s), the net flux, the head's noise (standard deviation and skewness of q after a fit of
mean, trend and the first two harmonics, t > 2 s), and the period mean of zeta a, the
difference between the head at the row and on the fixed line z = -d (1e-3 m^2/s^2).
"""

from __future__ import annotations

import argparse
import json
import time
import tomllib

import numpy as np

BINS = (0.0, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.75)


def _merge(a: dict, b: dict) -> None:
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(a.get(k), dict):
            _merge(a[k], v)
        else:
            a[k] = v


def run(args) -> None:
    from cosim.case import case_from_dict
    from cosim.errors import SolverDiverged

    data = tomllib.loads(open(args.case).read())
    data["case"]["t_end"] = args.t_end
    up_tab = data["solvers"]["upper"]
    if args.length:
        up_tab["tank"]["length"] = args.length
        data["solvers"]["lower"]["length"] = args.length
        up_tab["gauges"] = [0.5, 1.0]
    if args.damp:
        up_tab["damping"]["x_start"], up_tab["damping"]["x_end"] = args.damp
    if args.json:
        _merge(data, json.loads(args.json))
    case = case_from_dict(data, args.case)
    cpl = case.build()
    cpl.initialize(0.0)
    up, lo = cpl.solvers["upper"], cpl.solvers["lower"]
    dp = up.settings.dp
    xr = up.pos[up.match_idx, 0]
    sel = np.nonzero(xr < 0.75)[0]
    xb = lo.get_interface("matching").points[:, 0]
    selb = np.nonzero(xb < 0.75)[0]
    keys = ("t", "z", "q", "ke", "uz", "phi", "uzb", "uxb", "zall", "flux_bem", "flux_row",
            "clip")
    rec = {k: [] for k in keys}
    acc = np.zeros(6)
    if args.clip_stats:
        solve = up.psolver.solve

        def spy(a, b, x0):
            pm, info = solve(a, b, x0)
            m = up.m
            pos = up.pos[:m]
            zr = np.interp(pos[:, 0], up.pos[up.match_idx, 0], up.pos[up.match_idx, 1])
            near = (up.kind[:m] == 0) & (pos[:, 1] < zr + 3.2 * dp)
            for j, (x0_, x1_) in enumerate(((0.0, 0.25), (0.5, 1.0))):
                s = near & (pos[:, 0] >= x0_) & (pos[:, 0] < x1_)
                neg = np.minimum(pm[s], 0.0)
                acc[3 * j:3 * j + 3] += (neg.sum(), s.sum(), (neg < 0).sum())
            return pm, info
        up.psolver.solve = spy
    dt = case.case.dt
    n = int(round(args.t_end / dt))
    status, t0 = "finished", time.perf_counter()
    try:
        for k in range(n):
            cpl.advance(dt)
            z = up.pos[up.match_idx, 1]
            bi = lo.get_interface("matching")
            uz = cpl.exchanges[1].last["u_z"]
            rec["t"].append((k + 1) * dt)
            rec["z"].append(z[sel])
            rec["zall"].append(z[::10])
            rec["q"].append(up.match_mean[1][sel])
            rec["ke"].append(up.match_mean[2][sel])
            rec["uz"].append(uz[sel])
            rec["uzb"].append(bi["u_z"][selb])
            rec["uxb"].append(bi["u_x"][selb])
            rec["phi"].append(cpl.exchanges[0].last["phi"][selb])
            rec["flux_bem"].append(np.trapezoid(bi["u_z"], xb))
            rec["flux_row"].append(uz.sum() * dp)
            rec["clip"].append(acc.copy())
            acc[:] = 0.0
            if (k + 1) % 500 == 0:
                print(f"t = {(k + 1) * dt:.3f} s, wall {time.perf_counter() - t0:.0f} s",
                      flush=True)
    except SolverDiverged as exc:
        status = f"diverged: {exc}"
    print(status, f"wall {time.perf_counter() - t0:.0f} s", flush=True)
    np.savez(args.out, x=xr[sel], xb=xb[selb], xall=xr[::10], depth=up.settings.tank.depth,
             status=status, **{k: np.array(v) for k, v in rec.items()})


def _bins(v: np.ndarray, x: np.ndarray) -> list[float]:
    return [float(v[(x >= a) & (x < b)].mean())
            for a, b in zip(BINS[:-1], BINS[1:], strict=True)]


def show(args) -> None:
    for path in args.runs:
        d = np.load(path)
        t, x, xb, depth = d["t"], d["x"], d["xb"], float(d["depth"])
        z, za, xa = d["z"] + depth, d["zall"] + depth, d["xall"]
        dt = t[1] - t[0]
        a = np.gradient(d["uz"], dt, axis=0)
        print(f"{path}: {str(d['status'])[:120]}, to t = {t[-1]:.3f} s; x bins (m) {BINS}")
        for t0 in np.arange(0.0, t[-1] - 1.0 + 1e-9, 0.5):
            s = (t > t0 + 1e-9) & (t <= t0 + 1.0 + 1e-9)
            zm = z[s].mean(0) - za[s][:, xa > 0.5].mean()
            osc = z[s] - z[s].mean(0)
            print(f"  t = {t0:.1f}-{t0 + 1:.1f} s: row " +
                  " ".join(f"{1e3 * v:+5.1f}" for v in _bins(zm, x)) + " mm")
            print("      u_z BEM " + " ".join(f"{1e3 * v:+5.1f}" for v in
                                             _bins(d["uzb"][s].mean(0), xb)) +
                  " | to the row " + " ".join(f"{1e3 * v:+5.1f}" for v in
                                              _bins(d["uz"][s].mean(0), x)) + " mm/s")
            print("      <zeta a> " + " ".join(f"{1e3 * v:+5.1f}" for v in
                                              _bins((osc * a[s]).mean(0), x)) +
                  f" 1e-3 m^2/s^2; net flux BEM {d['flux_bem'][s].mean():+.1e}, row "
                  f"{d['flux_row'][s].mean():+.1e} m^2/s")
            c = d["clip"][s].sum(0)
            if c[1] > 0 and c[4] > 0:
                print(f"      negative PPE pressure near the row: under the plunger "
                      f"{100 * c[2] / c[1]:.1f} % of samples, mean {c[0] / c[1]:+.1f} Pa; "
                      f"x in [0.5, 1] m {100 * c[5] / c[4]:.1f} %, {c[3] / c[4]:+.1f} Pa")
        s = t > 2.0
        ts = t[s]
        w = 2 * np.pi
        B = np.column_stack([np.ones_like(ts), ts, np.cos(w * ts), np.sin(w * ts),
                             np.cos(2 * w * ts), np.sin(2 * w * ts)])
        y = d["q"][s]
        r = y - B @ np.linalg.lstsq(B, y, rcond=None)[0]
        sd = r.std(0)
        sk = (r ** 3).mean(0) / sd ** 3
        print("  head q noise, t > 2 s: std " + " ".join(f"{v:.3f}" for v in _bins(sd, x)) +
              " m^2/s^2; skewness " + " ".join(f"{v:+.2f}" for v in _bins(sk, x)))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("case")
    r.add_argument("out")
    r.add_argument("--length", type=float)
    r.add_argument("--damp", type=float, nargs=2)
    r.add_argument("--t-end", type=float, default=3.5)
    r.add_argument("--json", default="", help="JSON merged into the case table (deep)")
    r.add_argument("--clip-stats", action="store_true")
    sh = sub.add_parser("show")
    sh.add_argument("runs", nargs="+")
    args = ap.parse_args(argv)
    run(args) if args.cmd == "run" else show(args)


if __name__ == "__main__":
    main()
