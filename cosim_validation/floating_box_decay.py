"""Heave and roll free decay of the floating box at one or more resolutions.

Heave: a box made lighter (M = rho B D / (1 + heave)) released at the draft D, i.e.
``--heave`` x its equilibrium draft deeper (sway and roll free); roll: started upright with the
roll rate ``--roll-rate`` (sway and heave free; a box rotated off the fluid lattice would start
with gaps and overlaps). Natural period and damping ratio from a least-squares fit of a damped
linear oscillator to the start of the record (the heave of this shallow box is damped too
strongly, zeta ~ 0.5, for zero crossings or a logarithmic decrement). The heave period
is compared with the estimate ``T = 2 pi sqrt((M + m_a) / (rho g B))`` for two added masses of
the 2D rectangle: the infinite-frequency added mass of its Lewis form (Lewis 1929; Landweber & de
Macagno 1957: ``m_a = rho pi/2 M_s^2 ((1 + a1)^2 + 3 a3^2)``), and the added mass the
measured period implies (see README.md).

Run from the repository root::

    OMP_NUM_THREADS=1 python -m cosim_validation.floating_box_decay --dp 0.02 0.01 --t-end 4
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from cosim.validate import Outcome
from cosim_validation.floating_box import RHO, G, box_dims, run, table


def lewis_coefficients(half_beam_over_draft: float, sigma: float) -> tuple[float, float]:
    """Lewis-form coefficients (a1, a3) of a section with H0 = B/(2T) and area coefficient
    sigma (area / (B T)); for a rectangle sigma = 1 is outside the Lewis family, which reaches
    sigma <= 3 pi/32 (2 - ...) -- use the largest admissible sigma (the fullest Lewis form)."""
    h = half_beam_over_draft
    c1 = (3 + 4 * sigma / math.pi) + (1 - 4 * sigma / math.pi) * ((h - 1) / (h + 1)) ** 2
    a3 = (-c1 + 3 + math.sqrt(9 - 2 * c1)) / c1
    a1 = (h - 1) / (h + 1) * (a3 + 1)
    return a1, a3


def lewis_heave_added_mass(beam: float, draft: float, sigma: float) -> tuple[float, float]:
    """Infinite-frequency heave added mass (kg/m) of the Lewis form and the sigma used."""
    h = beam / (2 * draft)
    # the fullest admissible Lewis form for this H0 (a real a3 needs c1 <= 4.5)
    while True:
        c1 = (3 + 4 * sigma / math.pi) + (1 - 4 * sigma / math.pi) * ((h - 1) / (h + 1)) ** 2
        if c1 <= 4.5 or sigma < 0.5:
            break
        sigma -= 0.005
    a1, a3 = lewis_coefficients(h, sigma)
    ms = (beam / 2) / (1 + a1 + a3)
    return RHO * math.pi / 2 * ms * ms * ((1 + a1) ** 2 + 3 * a3 * a3), sigma


def _model(t, y_eq, amp, zeta, wd, phi):
    wn = wd / np.sqrt(max(1.0 - zeta * zeta, 1e-6))
    return y_eq + amp * np.exp(-zeta * wn * t) * np.cos(wd * t + phi)


def period_and_damping(t: np.ndarray, y: np.ndarray, window: float, guess: float):
    """Least-squares fit of a damped oscillator ``y_eq + A exp(-zeta wn t) cos(wd t + phi)``
    to the record over [0, window] (before the tank's own still-water noise and the waves
    reflected by the end walls come back). Returns (natural period 2 pi / wn in s, damping
    ratio zeta, settled value y_eq, RMS misfit)."""
    from scipy.optimize import curve_fit

    sel = t <= window + 1e-9
    ts, ys = t[sel], y[sel]
    best = None
    for z0 in (0.05, 0.2, 0.5):
        p0 = [ys[-1], ys[0] - ys[-1], z0, 2 * math.pi / guess, 0.0]
        try:
            p, _ = curve_fit(_model, ts, ys, p0=p0, maxfev=20000,
                             bounds=([-np.inf, -np.inf, 0.0, 0.2 * p0[3], -math.pi],
                                     [np.inf, np.inf, 0.95, 5 * p0[3], math.pi]))
        except RuntimeError:
            continue
        rms = float(np.sqrt(np.mean((_model(ts, *p) - ys) ** 2)))
        if best is None or rms < best[1]:
            best = (p, rms)
    if best is None:
        return float("nan"), float("nan"), float("nan"), float("nan")
    (y_eq, _, zeta, wd, _), rms = best
    wn = wd / math.sqrt(1 - zeta * zeta)
    return 2 * math.pi / wn, float(zeta), float(y_eq), rms


def extrema_period(t: np.ndarray, y: np.ndarray, t_max: float = 2.0) -> tuple[float, float]:
    """Damped period from the first extrema of the record: (time from the first to the third
    extremum, i.e. first maximum to second maximum; twice the time from the first to the second
    extremum). NaN when there are fewer extrema."""
    sel = (t > 0.02) & (t <= t_max)
    tt, yy = t[sel], y[sel]
    d = np.diff(yy)
    k = np.nonzero(d[:-1] * d[1:] < 0)[0] + 1
    # keep extrema of a real swing (half range above 10 % of the first excursion)
    keep = []
    for i in k:
        if not keep or abs(yy[i] - yy[keep[-1]]) > 0.1 * abs(yy[k[0]] - y[0]):
            keep.append(i)
    te = tt[keep]
    p1 = float(te[2] - te[0]) if len(te) >= 3 else float("nan")
    p2 = float(2 * (te[1] - te[0])) if len(te) >= 2 else float("nan")
    return p1, p2


def decay(mode: str, dp: float, t_end: float, heave: float = 0.2,
          roll_rate: float = 2.4) -> tuple[float, float]:
    """Natural period (s) and damping ratio of one free decay (fit windows as in main)."""
    base = table()
    bw, d, _ = box_dims(base)
    if mode == "heave":
        tab = table(dp=dp, body={"mass": RHO * bw * d / (1 + heave)})
    else:
        tab = table(dp=dp, body={"velocity": [0.0, 0.0, roll_rate]})
    res = run(tab, t_end, every=0.01)
    per, zeta, _, _ = period_and_damping(res["t"], res[f"body_{mode}"],
                                         0.9 if mode == "heave" else 1.0,
                                         0.8 if mode == "heave" else 0.9)
    return per, zeta


def check(quick: bool, plots: Path) -> Outcome:
    """Heave and roll at dp 10 and 5 mm (no quick version: the 5 mm runs take long)."""
    out, ok = {}, True
    for mode in ("heave", "roll"):
        (p1, z1), (p2, z2) = decay(mode, 0.01, 2.5), decay(mode, 0.005, 1.6)
        dev = abs(p2 - p1) / p2
        out[f"{mode}: natural period, damping ratio at dp 10 / 5 mm; apart"] = (
            f"{p1:.3f} s, {z1:.3f} / {p2:.3f} s, {z2:.3f}; {100 * dev:.1f} %")
        ok &= dev < 0.05
    return Outcome(out, ok, note="case_tank.toml; fits over the first 0.9 s (heave), 1.0 s "
                   "(roll)")

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, nargs="+", default=[0.02, 0.01])
    ap.add_argument("--t-end", type=float, default=4.0)
    ap.add_argument("--heave", type=float, default=0.2, help="initial extra draft / D")
    ap.add_argument("--roll-rate", type=float, default=2.4,
                    help="initial roll rate, rad/s (from upright; ~10 deg of roll)")
    ap.add_argument("--modes", nargs="+", default=["heave", "roll"])
    ap.add_argument("--heave-window", type=float, default=0.9, help="fit window, s")
    ap.add_argument("--roll-window", type=float, default=1.0, help="fit window, s")
    a = ap.parse_args()
    base = table()
    bw, d, fb = box_dims(base)
    mass = base["body"]["mass"]
    k_heave = RHO * G * bw
    print(f"box B = {bw} m, D = {d} m, freeboard {fb} m, mass {mass} kg/m; heave stiffness "
          f"rho g B = {k_heave:.1f} N/m^2; dry heave period "
          f"{2 * math.pi * math.sqrt(mass / k_heave):.3f} s")
    found = {}
    for mode in a.modes:
        for dp in a.dp:
            if mode == "heave":
                # a lighter box at the lattice-aligned draft D: 20 % deeper than its
                # equilibrium D / 1.2 (a box moved off the lattice starts over a gap)
                tab = table(dp=dp, body={"mass": RHO * bw * d / (1 + a.heave)})
                key, y0 = "body_heave", None
            else:
                tab = table(dp=dp, body={"velocity": [0.0, 0.0, a.roll_rate]})
                key, y0 = "body_roll", None
            res = run(tab, a.t_end, every=0.01)
            y = res[key] if y0 is None else res[key] - y0
            window = a.heave_window if mode == "heave" else a.roll_window
            per, zeta, y_eq, rms = period_and_damping(res["t"], y, window,
                                                      0.8 if mode == "heave" else 0.9)
            pe, ph = extrema_period(res["t"], y)
            found[("ext", mode, dp)] = pe
            print(f"      damped period from the extrema: first to third {pe:.3f} s, twice "
                  f"first to second {ph:.3f} s; the fit's damped period "
                  f"{per / math.sqrt(1 - zeta * zeta):.3f} s")
            if mode == "roll":
                print(f"      largest roll {math.degrees(np.abs(y).max()):.2f} deg")
            found[(mode, dp)] = per
            extra = ""
            if mode == "roll":
                gm = _gm(base)
                c = RHO * G * bw * d * gm
                extra = (f"; dry roll period 2 pi sqrt(I/(rho g V GM)) = "
                         f"{2 * math.pi * math.sqrt(res['inertia'] / c):.3f} s (GM = "
                         f"{gm:.4f} m)")
            else:
                m_h = RHO * bw * d / (1 + a.heave)
                ma = k_heave * (per / (2 * math.pi)) ** 2 - m_h
                # impulsive added mass from the start: h = a0 t^2 / 2 over t <= 0.04 s, the
                # net hydrostatic force F0 = rho g B D - M g accelerates M + m_a
                early = (res["t"] > 0) & (res["t"] <= 0.04 + 1e-9)
                tt, hh = res["t"][early], res["body_heave"][early]
                a0 = 2 * float(np.sum(hh * tt * tt) / np.sum(tt ** 4))
                f0 = RHO * G * bw * d - m_h * G
                ma0 = f0 / a0 - m_h
                found[("ma0", dp)] = ma0
                extra = (f"; added mass from the period {ma:.1f} kg/m = "
                         f"{ma / (RHO * bw * d):.2f} rho B D; from the initial acceleration "
                         f"{a0:.3f} m/s^2: {ma0:.1f} kg/m = {ma0 / (RHO * bw * d):.2f} rho B D")
            unit = (1e3, "mm") if mode == "heave" else (180 / math.pi, "deg")
            print(f"{mode:5s} dp = {dp:.3f} m: natural period {per:.3f} s, damping ratio "
                  f"{zeta:.3f} (fit over t <= {window} s: settled at {unit[0] * y_eq:.2f} "
                  f"{unit[1]}, RMS misfit {unit[0] * rms:.2f} {unit[1]}); max fluid inside "
                  f"{int(res['body_fluid_inside'].max())}; "
                  f"{res['steps']} steps, {res['wall']:.0f} s{extra}", flush=True)
        if len(a.dp) >= 2 and mode == "heave":
            q = [found[("ma0", dp)] for dp in a.dp]
            print(f"heave: initial added mass {', '.join(f'{x:.1f}' for x in q)} kg/m; "
                  f"difference {100 * abs(q[-1] - q[0]) / q[-1]:.1f} %")
        if len(a.dp) >= 2:
            q = [found[("ext", mode, dp)] for dp in a.dp]
            print(f"{mode}: damped periods from the extrema {', '.join(f'{x:.3f}' for x in q)} "
                  f"s; difference {100 * abs(q[-1] - q[0]) / q[-1]:.1f} %")
            p = [found[(mode, dp)] for dp in a.dp]
            dev = abs(p[-1] - p[0]) / p[-1]
            print(f"{mode}: periods {', '.join(f'{x:.3f}' for x in p)} s; difference "
                  f"{100 * dev:.1f} % (target 5 %: {'PASS' if dev < 0.05 else 'FAIL'})")
    ma_inf, sig = lewis_heave_added_mass(bw, d, 1.0)
    t_inf = 2 * math.pi * math.sqrt((mass + ma_inf) / k_heave)
    if ("ma0", a.dp[-1]) in found:
        ma0 = found[("ma0", a.dp[-1])]
        m_h = RHO * bw * d / (1 + a.heave)
        print(f"heave period with the initial added mass of dp = {a.dp[-1]}: "
              f"2 pi sqrt((M + m_a) / (rho g B)) = "
              f"{2 * math.pi * math.sqrt((m_h + ma0) / k_heave):.3f} s")
    print(f"strip estimate: infinite-frequency Lewis heave added mass (B/T = {bw / d:.1f}, "
          f"sigma {sig:.3f}) {ma_inf:.1f} kg/m = {ma_inf / (RHO * bw * d):.2f} rho B D -> heave "
          f"period {t_inf:.3f} s for M = {mass} kg/m, "
          f"{2 * math.pi * math.sqrt((RHO * bw * d / (1 + a.heave) + ma_inf) / k_heave):.3f} s "
          f"for the lighter heave-decay box")


def _gm(tab: dict) -> float:
    bw, d, fb = box_dims(tab)
    kg = (fb + d) / 2                  # homogeneous box: G at half height above the keel
    return d / 2 + bw * bw / (12 * d) - kg


if __name__ == "__main__":
    main()
