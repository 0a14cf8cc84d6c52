"""Heave and roll free decay of the floating box (issue 8, acceptance 2).

Heave: a box made lighter (M = rho B D / (1 + heave)) released at the draft D, i.e.
``--heave`` x its equilibrium draft deeper (sway and roll free); roll: released at ``--roll`` deg
(sway and heave free). Natural period from the mean spacing of the zero crossings of the
response about its mean over the last part of the record, damping ratio from the logarithmic
decrement of successive extrema (``zeta = delta / sqrt(4 pi^2 + delta^2)``). The heave period
is compared with the estimate ``T = 2 pi sqrt((M + m_a) / (rho g B))`` for two added masses of
the 2D rectangle: the infinite-frequency one of its Lewis form (Lewis 1929; Landweber & de
Macagno 1957: ``m_a = rho pi/2 M_s^2 ((1 + a1)^2 + 3 a3^2)``) and the one measured for B/T = 3
near this frequency (see README.md).

Run from the worktree root::

    OMP_NUM_THREADS=1 python cases/floating_box/free_decay.py --dp 0.02 0.01 --t-end 4
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from common import HERE, RHO, G, box_dims, run, save, table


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


def period_and_damping(t: np.ndarray, y: np.ndarray, t_from: float = 0.0):
    """(period s, damping ratio, number of half cycles used) of a decaying oscillation."""
    sel = t >= t_from
    t, y = t[sel], y[sel]
    y = y - y[len(y) // 2:].mean()     # about the settled mean
    s = np.sign(y)
    k = np.nonzero(s[1:] * s[:-1] < 0)[0]
    tz = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    if len(tz) < 3:
        return float("nan"), float("nan"), 0
    tz = tz[:7]                         # the first three cycles (decay to the noise after)
    period = 2 * float(np.mean(np.diff(tz)))
    ext = [np.abs(y[(t >= a) & (t < b)]).max() for a, b in zip(tz[:-1], tz[1:], strict=False)]
    ext = np.array(ext[:4])
    if len(ext) < 2:
        return period, float("nan"), len(tz) - 1
    delta = 2 * float(np.mean(np.log(ext[:-1] / ext[1:])))   # per full cycle
    return period, delta / math.sqrt(4 * math.pi ** 2 + delta * delta), len(tz) - 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, nargs="+", default=[0.02, 0.01])
    ap.add_argument("--t-end", type=float, default=4.0)
    ap.add_argument("--heave", type=float, default=0.2, help="initial extra draft / D")
    ap.add_argument("--roll", type=float, default=5.0, help="initial roll, deg")
    ap.add_argument("--modes", nargs="+", default=["heave", "roll"])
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
                tab = table(dp=dp, body={"angle": math.radians(a.roll)})
                key, y0 = "body_roll", None
            res = run(tab, a.t_end, every=0.01)
            y = res[key] if y0 is None else res[key] - y0
            per, zeta, nh = period_and_damping(res["t"], y)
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
                extra = (f"; added mass from the period {ma:.1f} kg/m = "
                         f"{ma / (RHO * bw * d):.2f} rho B D")
            print(f"{mode:5s} dp = {dp:.3f} m: period {per:.3f} s, damping ratio {zeta:.3f} "
                  f"({nh} half cycles); max fluid inside {int(res['body_fluid_inside'].max())}; "
                  f"{res['steps']} steps, {res['wall']:.0f} s{extra}", flush=True)
            save(HERE / f"decay_{mode}_dp{dp:g}.npz", res)
        if len(a.dp) >= 2:
            p = [found[(mode, dp)] for dp in a.dp]
            dev = abs(p[-1] - p[0]) / p[-1]
            print(f"{mode}: periods {', '.join(f'{x:.3f}' for x in p)} s; difference "
                  f"{100 * dev:.1f} % (target 5 %: {'PASS' if dev < 0.05 else 'FAIL'})")
    ma_inf, sig = lewis_heave_added_mass(bw, d, 1.0)
    t_inf = 2 * math.pi * math.sqrt((mass + ma_inf) / k_heave)
    print(f"strip estimate: infinite-frequency Lewis heave added mass (B/T = {bw / d:.1f}, "
          f"sigma {sig:.3f}) {ma_inf:.1f} kg/m = {ma_inf / (RHO * bw * d):.2f} rho B D -> heave "
          f"period {t_inf:.3f} s (a lower bound: 2D heave added mass grows as the frequency falls)")


def _gm(tab: dict) -> float:
    bw, d, fb = box_dims(tab)
    kg = (fb + d) / 2                  # homogeneous box: G at half height above the keel
    return d / 2 + bw * bw / (12 * d) - kg


if __name__ == "__main__":
    main()
