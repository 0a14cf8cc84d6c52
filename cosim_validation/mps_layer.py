"""The MPS side of the hybrid alone: the upper layer driven by the EXACT linear u_z on z = -d.

A linear standing wave in a closed tank of length L (wavelength L: mode cos(k x), k = 2 pi / L),
water depth h, matching line z = -d:

    phi = (g a / omega) cosh(k (z + h)) / cosh(k h) cos(k x) cos(omega t),
    eta = a cos(k x) sin(omega t),            omega^2 = g k tanh(k h).

The MPS layer of demo_mps.toml's settings (depth d above its matching row, the tank shortened to
L, no wavemaker, no damping) starts from the exact state at t = 0 (flat surface, hydrostatic
pressure, the exact velocity at every fluid particle) and its matching row is moved with the
exact u_z(x, -d, t) (its value at the start of each coupling step dt, as the hybrid's
explicit exchange hands it over), no BEM in the loop. Recorded per
coupling step: the surface elevation per particle column, and the head at the row as the
exchange computes it (``get_interface``: q = P/rho + g z and the kinetic head ke). Each is
projected on cos(k x) and fitted by ``A sin(omega t) + B cos(omega t) + C`` over [t_fit, t_end];
printed: the amplitude ratio to the exact value and the phase (deg; + = leads the exact one).

    python -m cosim_validation.mps_layer --length 1.5 [--t-end 3] [--dp 0.02]

With the measured responses of eta and q the coupled problem's wavelength follows from the
two-layer dispersion relation (``--model``: the ideal upper layer's head/velocity map scaled by
the measured complex ratio, closed with the lower region's tanh(k (h - d)) / k).

It drives the solver itself rather than run a case file through ``cosim.run.Runner``: it sets
the row's exact velocity before every coupling step and reads per-layer projections after
it (no BEM in the loop), which neither a case file nor a run file holds.
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from cosim.config import build_settings
from cosim.validate import Outcome
from cosim_validation import CASES
from solvers.mps import FLUID, GHOST

DEMO = CASES / "wave_channel" / "demo_mps.toml"


def exact(k: float, h: float, a: float, g: float = 9.81):
    om = np.sqrt(g * k * np.tanh(k * h))
    C = lambda z: np.cosh(k * (z + h)) / np.cosh(k * h)   # noqa: E731
    S = lambda z: np.sinh(k * (z + h)) / np.cosh(k * h)   # noqa: E731
    return om, C, S


def build(length: float, dp: float | None = None, overrides: dict | None = None,
          case: Path = DEMO):
    from solvers.mps import MPSSolver

    data = tomllib.loads(case.read_text())
    up = dict(data["solvers"]["upper"])
    up.pop("type")
    if dp is not None:
        up["dp"] = dp
    up["tank"] = dict(up["tank"], length=length)
    up["wavemaker"] = {"kind": "none"}
    up["damping"] = {"x_start": 0.0, "x_end": 0.0}
    up["gauges"] = []
    for key, val in (overrides or {}).items():
        up[key] = val
    s = build_settings(MPSSolver.Settings, up, "upper")
    return MPSSolver(s, "upper"), data["case"]["dt"], data["solvers"]["lower"]["depth"]


def column_elevation(mps, xc: np.ndarray) -> np.ndarray:
    """Highest fluid particle per column of width dp around xc, + dp/2 (as surface_elevation)."""
    dp = mps.settings.dp
    fl = mps.kind == FLUID
    x, z = mps.pos[fl, 0], mps.pos[fl, 1]
    col = np.clip(np.floor(x / dp).astype(int), 0, xc.size - 1)
    top = np.full(xc.size, -np.inf)
    np.maximum.at(top, col, z)
    return top + 0.5 * dp - mps.settings.tank.water_level


def run(length: float, t_end: float = 3.0, a: float = 0.015, dp: float | None = None,
        overrides: dict | None = None, verbose: bool = True,
        full_depth: bool = False, dt: float | None = None):
    """Drive the layer; returns a dict of time series (mode amplitudes) and the exact ones."""
    mps, dt_case, h = build(length, dp, overrides)
    dt = dt_case if dt is None else dt
    d = mps.settings.tank.depth
    if full_depth:   # the same fluid over the full depth h on a fixed bottom (no row)
        ov = dict(overrides or {})
        ov["tank"] = dict(mps.settings.tank.__dict__, depth=h, bottom="wall")
        ov.pop("matching", None)
        mps, _, h = build(length, dp, ov)
    s = mps.settings
    g = s.g
    k = 2 * np.pi / length
    om, C, S = exact(k, h, a, g)
    mps.initialize(0.0)
    L = mps.length
    fl = mps.kind == FLUID
    x, z = mps.pos[fl, 0], mps.pos[fl, 1]
    mps.vel[fl, 0] = -(g * a * k / om) * C(z) * np.sin(k * x)
    mps.vel[fl, 1] = (g * a * k / om) * S(z) * np.cos(k * x)
    xr = mps.pos[mps.match_idx, 0] if not full_depth else np.array([0.0, 1.0])
    n_col = int(round(L / s.dp))
    xc = (np.arange(n_col) + 0.5) * s.dp
    w_col = 2.0 / n_col * np.cos(k * xc)          # projection on cos(k x)
    w_row = 2.0 / xr.size * np.cos(k * xr)
    uz_row = (g * a * k / om) * S(-d) * np.cos(k * xr)
    ux_row = -(g * a * k / om) * C(-d) * np.sin(k * xr)
    if not full_depth:   # the row moves with the exact velocity from t = 0
        mps.match_uz_prev = uz_row.copy()
        mps.match_uz_last = uz_row * np.cos(om * dt)   # as if driven before t = 0
    steps = int(round(t_end / dt))
    out = {k_: np.zeros(steps) for k_ in ("t", "eta", "q", "ke", "zrow")}
    # per initial particle layer (label: lattice row above the matching row, 1 = lowest): the
    # projections of the measured and the exact head P/rho + g z on cos(k x), per step
    nf = int(np.count_nonzero(fl))
    layer = np.rint((mps.pos[:nf, 1] + d) / s.dp).astype(int)
    layer[layer < 1] = 0
    n_lay = int(layer.max())
    out["q_layer"] = np.zeros((steps, n_lay))
    out["q_layer_exact"] = np.zeros((steps, n_lay))
    for key in ("uz_layer", "uz_layer_exact", "ux_layer", "ux_layer_exact"):
        out[key] = np.zeros((steps, n_lay))
    # mean n/n0 - 1 of the three lowest initial fluid layers (matching.near_row_density)
    low = np.nonzero((layer >= 1) & (layer <= 3))[0]
    out["rel_near"] = np.zeros(steps)
    tic = time.perf_counter()
    for n in range(steps):
        tm = n * dt   # as in the hybrid: the u_z of the step's start (matching.row_velocity)
        mps.match_uz = uz_row * np.cos(om * tm)
        mps.match_ux = ux_row * np.cos(om * tm)
        mps.advance(dt)
        if full_depth:
            from cosim import Interface
            pts = np.column_stack([xc, np.full(xc.size, -d)])
            itf = Interface(pts, np.zeros_like(pts), {"p": np.zeros(xc.size),
                                                       "z": np.full(xc.size, -d),
                                                       "ke": np.zeros(xc.size)}, mps.time)
            w_row = 2.0 / xc.size * np.cos(k * xc)
        else:
            itf = mps.get_interface("matching")
        q = itf["p"] / s.rho + g * itf["z"]
        out["t"][n] = mps.time
        out["eta"][n] = w_col @ column_elevation(mps, xc)
        out["q"][n] = w_row @ q
        out["ke"][n] = w_row @ itf["ke"]
        out["zrow"][n] = w_row @ (itf["z"] + d)
        out["rel_near"][n] = float(np.mean(mps.ndens[low]) / mps.n0 - 1.0)
        if not full_depth:   # the row's estimator applied to the exact head at the particles
            from solvers.mps.matching import fluid_head
            flm = mps.kind == FLUID
            pf = mps.pos[flm]
            qx = g * a * C(pf[:, 1]) * np.cos(k * pf[:, 0]) * np.sin(om * mps.time)
            prow = mps.pos[mps.match_idx]
            slope = (g * a * k) * S(-d) * np.cos(k * prow[:, 0]) * np.sin(om * mps.time)
            out.setdefault("q_est", np.zeros(steps))[n] = w_row @ fluid_head(
                prow, pf, s.rho * (qx - g * pf[:, 1]), s.rho, g, s.matching.radius * s.dp,
                np.zeros(prow.shape[0]), slope=slope)
        xf, zf = mps.pos[:nf, 0], mps.pos[:nf, 1]
        qf = mps.p[:nf] / s.rho + g * zf
        qe = g * a * C(zf) * np.cos(k * xf) * np.sin(om * mps.time)
        wf = np.cos(k * xf)
        for j in range(n_lay):
            sel = layer == j + 1
            nn = sel.sum()
            out["q_layer"][n, j] = 2.0 / nn * (wf[sel] @ qf[sel])
            out["q_layer_exact"][n, j] = 2.0 / nn * (wf[sel] @ qe[sel])
            uze = (g * a * k / om) * S(zf[sel]) * wf[sel] * np.cos(om * mps.time)
            out["uz_layer"][n, j] = 2.0 / nn * (wf[sel] @ mps.vel[:nf][sel, 1])
            out["uz_layer_exact"][n, j] = 2.0 / nn * (wf[sel] @ uze)
            ws = np.sin(k * xf[sel])
            uxe = -(g * a * k / om) * C(zf[sel]) * ws * np.cos(om * mps.time)
            out["ux_layer"][n, j] = 2.0 / nn * (ws @ mps.vel[:nf][sel, 0])
            out["ux_layer_exact"][n, j] = 2.0 / nn * (ws @ uxe)
        if verbose and (n + 1) % 250 == 0:
            print(f"  t = {mps.time:.2f} s  eta_k = {1e3 * out['eta'][n]:+.2f} mm "
                  f"(exact {1e3 * a * np.sin(om * mps.time):+.2f})  q_k = {out['q'][n]:+.4f} "
                  f"(exact {g * a * C(-d) * np.sin(om * mps.time):+.4f}) m^2/s^2  "
                  f"[{time.perf_counter() - tic:.0f} s]", flush=True)
    out.update(omega=om, k=k, a=a, h=h, d=d, g=g, dp=s.dp, wall=time.perf_counter() - tic,
               q_exact=g * a * C(-d), zrow_exact=(g * a * k / om**2) * S(-d))
    return out


def kinematic_density(length: float, dp: float | None = None, overrides: dict | None = None,
                      a: float = 0.015, lagrangian: bool = False, layers: int = 5) -> np.ndarray:
    """Number density of the layer's initial lattice displaced by the exact linear standing
    wave at its largest displacement (sin(omega t) = 1; no dynamics, no PPE): the fluid by
    the exact displacement field, the matching row and its dummies as the solver moves them
    (rigid columns, vertically by the row's exact displacement) or, ``lagrangian``, each by
    the exact field at its own place. Returns (n/n0 - 1) per layer (0 = the row, 1.. = fluid
    layers above it) projected on cos(k x), divided by the vertical strain at the row
    eps = d zeta/dz (-d) = a k C(-d) / tanh(k h) (the kinematic deviation the PPE's density
    term sees; cases/wave_channel/README.md, "The hybrid")."""
    mps, _, h = build(length, dp, overrides)
    mps.initialize(0.0)
    s = mps.settings
    g, d, k = s.g, s.tank.depth, 2 * np.pi / length
    om, C, S = exact(k, h, a, g)
    amp = g * a * k / om**2
    pos0 = mps.pos.copy()
    pos = pos0.copy()
    fl = mps.kind == FLUID
    pos[fl, 0] -= amp * C(pos0[fl, 1]) * np.sin(k * pos0[fl, 0])
    pos[fl, 1] += amp * S(pos0[fl, 1]) * np.cos(k * pos0[fl, 0])
    mem = mps.match_members
    z_eval = pos0[mem, 1] if lagrangian else np.full(mem.size, -d)
    if lagrangian:
        pos[mem, 0] -= amp * C(z_eval) * np.sin(k * pos0[mem, 0])
    pos[mem, 1] += amp * S(z_eval) * np.cos(k * pos0[mem, 0])
    rel = number_density(pos, mps.kind != GHOST, mps.re_n) / mps.n0 - 1.0
    lay = np.rint((pos0[:, 1] + d) / s.dp).astype(int)
    inner = (pos0[:, 0] > 2 * s.dp) & (pos0[:, 0] < length - 2 * s.dp)
    row = np.zeros(pos.shape[0], dtype=bool)
    row[mps.match_idx] = True
    out = np.zeros(layers)
    for j in range(layers):
        sel = inner & ((lay == j) & fl if j else row)
        out[j] = 2.0 / sel.sum() * (np.cos(k * pos0[sel, 0]) @ rel[sel])
    return out / (a * k * C(-d) / np.tanh(k * h))


def number_density(pos: np.ndarray, active: np.ndarray, re: float) -> np.ndarray:
    """Number density ``n_i = sum_j (re / r_ij - 1)`` over the active particles j within re of
    particle i (Koshizuka & Oka 1996, eq. 4; the solver's kernel 0), for every particle i
    (0 where i is not active)."""
    from scipy.spatial import cKDTree

    idx = np.flatnonzero(active)
    pairs = cKDTree(pos[idx]).query_pairs(re, output_type="ndarray")
    r = np.hypot(*(pos[idx[pairs[:, 0]]] - pos[idx[pairs[:, 1]]]).T)
    w = np.where(r > 0, re / np.maximum(r, 1e-300) - 1.0, 0.0)
    out = np.zeros(pos.shape[0])
    np.add.at(out, idx[pairs[:, 0]], w)
    np.add.at(out, idx[pairs[:, 1]], w)
    return out


def harmonic_fit(t: np.ndarray, y: np.ndarray, om: float, t0: float,
                 om_free: float | None = None) -> np.ndarray:
    """Least-squares coefficients of ``A sin(om t) + B cos(om t) + C`` (and, with ``om_free``,
    a free oscillation at that frequency fitted alongside) to y over t >= t0; y may hold
    several series as columns. Returns the rows A, B, C, ..."""
    s = t >= t0
    cols = [np.sin(om * t[s]), np.cos(om * t[s]), np.ones(s.sum())]
    if om_free is not None:
        cols += [np.sin(om_free * t[s]), np.cos(om_free * t[s])]
    c, *_ = np.linalg.lstsq(np.column_stack(cols), y[s], rcond=None)
    return c


def _fit(t: np.ndarray, y: np.ndarray, om: float, t0: float, om_free: float | None = None):
    """(amplitude of sin(om t) + phase-shifted part, phase deg vs sin(om t)) of y over t >= t0;
    with ``om_free`` a free oscillation at that frequency is fitted alongside and left out."""
    c = harmonic_fit(t, y, om, t0, om_free)
    return float(np.hypot(c[0], c[1])), float(np.degrees(np.arctan2(c[1], c[0])))


def fit_frequency(r: dict, t0: float = 0.25, key: str = "eta") -> float:
    """Frequency w of the least-squares fit A sin(w t) + B cos(w t) + C to r[key] over
    t >= t0, started from the exact omega."""
    from scipy.optimize import curve_fit

    s = r["t"] >= t0
    y = r[key][s]
    p, _ = curve_fit(lambda t, A, B, w, C: A * np.sin(w * t) + B * np.cos(w * t) + C,
                     r["t"][s], y, p0=[np.abs(y).max(), 0.0, r["omega"], 0.0])
    return float(p[2])


def report(r: dict, t0: float = 0.25) -> dict:
    om, a = r["omega"], r["a"]
    # the layer's own free mode (sloshing over the row at rest), which the MPS's errors excite
    om_l = float(np.sqrt(r["g"] * r["k"] * np.tanh(r["k"] * r["d"])))
    fit = lambda t, y, om, t0: _fit(t, y, om, t0, om_l)   # noqa: E731
    res = {}
    for name, ref in (("eta", a), ("q", r["q_exact"]), ("zrow", r["zrow_exact"])):
        amp, ph = fit(r["t"], r[name], om, t0)
        res[name] = (amp / ref, ph)
    if "q_est" in r:
        amp, ph = fit(r["t"], r["q_est"], om, t0)
        res["q_est"] = (amp / r["q_exact"], ph)
    amp, ph = fit(r["t"], r["q"] + r["ke"], om, t0)
    res["q+ke"] = (amp / r["q_exact"], ph)
    for j in range(r["q_layer"].shape[1]):
        amp, ph = fit(r["t"], r["q_layer"][:, j], om, t0)
        ampe, phe = fit(r["t"], r["q_layer_exact"][:, j], om, t0)
        res[f"q layer {j + 1}"] = (amp / ampe, ph - phe)
    for j in range(r["q_layer"].shape[1]):
        for v in ("uz", "ux"):
            amp, ph = fit(r["t"], r[f"{v}_layer"][:, j], om, t0)
            ampe, phe = fit(r["t"], r[f"{v}_layer_exact"][:, j], om, t0)
            res[f"{v} layer {j + 1}"] = (amp / ampe, ph - phe)
    return res


# ------------------------------------------------------------------ the linear two-layer model
def layer_head(k: float, om: float, d: float, g: float = 9.81) -> complex:
    """Ideal upper layer of depth d: head q = -phi_t on z = -d per unit row velocity W
    (phi_z(-d) = W e^{i om t}), for the time factor e^{i om t}."""
    ch, sh = np.cosh(k * d), np.sinh(k * d)
    B = 1.0 / k
    A = B * (g * k * ch - om**2 * sh) / (om**2 * ch - g * k * sh)
    return -1j * om * A


def coupled_k(om: float, h: float, d: float, ratio: complex, k0: float,
              g: float = 9.81) -> complex:
    """Wavenumber of the coupled wave when the upper layer's head map is ``ratio`` times the
    ideal one: the lower region's u_z = k tanh(k (h - d)) phi with phi = -int q dt = -q/(i om),
    i.e. 1 + k tanh(k (h - d)) ratio layer_head(k) / (i om) = 0 (Newton in complex k)."""
    from scipy.optimize import newton

    def f(kk):
        ch, sh = np.cosh(kk * d), np.sinh(kk * d)
        A = (g * kk * ch - om**2 * sh) / (kk * (om**2 * ch - g * kk * sh))
        q = -1j * om * A
        return 1.0 + kk * np.tanh(kk * (h - d)) * ratio * q / (1j * om)

    return complex(newton(f, complex(k0), tol=1e-12, maxiter=200))


def check(quick: bool, plots: Path) -> Outcome:
    """The 1.5 m standing wave over 6 s (quick: 2 s, with the looser bounds of the 2 s test
    in tests/verification/test_hybrid_mps_layer.py: the fit over 2 s moves by +-5 %)."""
    t_end = 2.0 if quick else 6.0
    res = report(run(1.5, t_end, a=0.015, verbose=False), 0.25)
    (eta, eta_ph), (head, head_ph) = res["eta"], res["q+ke"]
    out = {"surface amplitude / exact; phase": f"{eta:.3f}; {eta_ph:+.1f} deg",
           "head at the row / exact; phase": f"{head:.3f}; {head_ph:+.1f} deg"}
    if quick:
        ok = abs(eta - 1) < 0.10 and abs(eta_ph) < 12 and 0.85 < head < 1.3
    else:
        ok = 0.97 < head < 1.08 and abs(head_ph) < 10
    return Outcome(out, ok, note=f"demo_mps.toml's layer, dp 20 mm, {t_end:g} s")

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--length", type=float, nargs="+", default=[1.5], help="tank length = "
                    "wavelength, m")
    ap.add_argument("--t-end", type=float, default=3.0)
    ap.add_argument("--amplitude", type=float, default=0.015)
    ap.add_argument("--dp", type=float, default=None)
    ap.add_argument("--t-fit", type=float, default=0.25)
    ap.add_argument("--dt", type=float, default=None, help="coupling step (default: the "
                    "case's); the row's u_z is held over it, as in the hybrid")
    ap.add_argument("--full-depth", action="store_true", help="the same wave in MPS over "
                    "the full depth h on a fixed bottom (no row): the MPS's own head profile")
    ap.add_argument("--set", nargs="*", default=[], help="MPS settings overrides key=value")
    ap.add_argument("--kinematic", action="store_true", help="only the number density of "
                    "the lattice displaced by the exact wave, per layer (no run)")
    ap.add_argument("--fit-frequency", action="store_true", help="also fit the frequency "
                    "of the surface's mode (A sin(w t) + B cos(w t) + C over t >= t-fit, w "
                    "free): with --full-depth the MPS's own free-wave frequency")
    args = ap.parse_args(argv)
    ov = {}
    for kv in args.set:
        key, val = kv.split("=", 1)
        ov[key] = tomllib.loads(f"v = {val}")["v"]
    if args.kinematic:
        for L in args.length:
            for lag in (False, True):
                rel = kinematic_density(L, args.dp, ov, args.amplitude, lagrangian=lag)
                how = "with the fluid" if lag else "as rigid columns"
                print(f"L = {L} m, row and dummies {how}: (n/n0 - 1) / eps per layer "
                      "(0 = row): " + " ".join(f"{v:+.3f}" for v in rel))
        return 0
    for L in args.length:
        r = run(L, args.t_end, args.amplitude, args.dp, ov,
                full_depth=args.full_depth, dt=args.dt)
        half = r["t"] >= 0.5 * r["t"][-1]
        print(f"  mean n/n0 - 1 of the three lowest fluid layers over the second half: "
              f"{100 * np.mean(r['rel_near'][half]):+.2f} %")
        if args.amplitude == 0:
            continue
        res = report(r, args.t_fit)
        if args.fit_frequency:
            w = fit_frequency(r, args.t_fit)
            print(f"  surface mode frequency {w:.4f}/s against the exact {r['omega']:.4f}/s "
                  f"({100 * (w / r['omega'] - 1):+.2f} %)")
        print(f"L = wavelength {L} m, k = {r['k']:.4f}/m, omega = {r['omega']:.4f}/s, "
              f"dp = {r['dp']}, a = {r['a']} m, fit over t >= {args.t_fit} s, "
              f"wall {r['wall']:.0f} s")
        for name, (amp, ph) in res.items():
            print(f"  {name:5s}: amplitude ratio {amp:.3f}, phase {ph:+.1f} deg")
        qr, qp = res["q+ke"]
        ratio = qr * np.exp(1j * np.radians(qp))
        kc = coupled_k(r["omega"], r["h"], r["d"], ratio if qr > 0.01 else 1.0, r["k"], r["g"])
        k_id = coupled_k(r["omega"], r["h"], r["d"], 1.0, r["k"], r["g"])
        print(f"  two-layer model with the measured head ratio: k = {kc.real:.4f}"
              f"{kc.imag:+.4f}i /m (ideal {k_id.real:.4f}), wavelength "
              f"{2 * np.pi / kc.real:.3f} m ({100 * (k_id.real / kc.real - 1):+.1f} %), "
              f"phase drift {np.degrees(kc.real - k_id.real):+.1f} deg/m, "
              f"amplitude e-folding {1 / kc.imag if kc.imag else np.inf:.2f} m", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
