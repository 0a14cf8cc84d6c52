"""Validation of the fully nonlinear BEM tank against linear theory; prints the figures of
docs/validation.md ("Fully nonlinear BEM").

    python -m solvers.fnbem.validate            # full resolution (a few minutes)
    python -m solvers.fnbem.validate --quick    # coarse (what the tests run)

1. Sloshing modes 1 and 2 (ka = 0.01) in a rectangular tank: period against
   omega^2 = g k tanh(k h), with the convergence in node count and its fitted order.
2. Standing wave ka = 0.01 over 10 periods: volume and energy drift; ka = 0.1 reported.
3. Piston wavemaker, small stroke: wave height against Biesel (1951) and wavelength against
   linear dispersion at kh = 0.5, 1, 2.
4. Plunger box of the shared channel (T = 1 s, h = 0.5 m, amplitude 30 mm): wavelength from
   zero crossings before reflections against 1.51 m.
5. Solitary wave H/h = 0.1 from Boussinesq's first-order start over 10 h / c: crest speed
   against c = sqrt(g (h + H)), crest height against H, energy drift.

The functions are also what tests/verification/test_fnbem_*.py call at coarse resolution.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.optimize import minimize_scalar

from cosim.config import build_settings
from cosim.waves import (
    biesel_flap,
    biesel_piston,
    frequency,
    sloshing_frequency,
    wavelength,
    zero_crossings,
)

from .settings import Settings
from .solver import FNBEMSolver


def harmonic_fit(t: np.ndarray, y: np.ndarray, omega: float, harmonics: int = 2) -> np.ndarray:
    """Least-squares coefficients of ``c0 + sum_m a_m cos(m w t) + b_m sin(m w t)``."""
    cols = [np.ones_like(t)]
    for m in range(1, harmonics + 1):
        cols += [np.cos(m * omega * t), np.sin(m * omega * t)]
    M = np.column_stack(cols)
    return np.linalg.lstsq(M, y, rcond=None)[0]


def fit_frequency(t: np.ndarray, y: np.ndarray, omega_guess: float) -> float:
    """Angular frequency of a (weakly nonlinear) oscillation: the omega minimising the residual
    of a two-harmonic least-squares fit, searched within +-5 % of the guess."""

    def resid(w):
        c = harmonic_fit(t, y, w)
        cols = [np.ones_like(t)]
        for m in (1, 2):
            cols += [np.cos(m * w * t), np.sin(m * w * t)]
        return float(np.sum((np.column_stack(cols) @ c - y) ** 2))

    r = minimize_scalar(resid, bounds=(0.95 * omega_guess, 1.05 * omega_guess),
                        method="bounded", options={"xatol": 1e-10 * omega_guess})
    return float(r.x)


# --- 1, 2: sloshing ------------------------------------------------------------------------
def sloshing(mode: int = 1, free_surface: int = 40, ka: float = 0.01, periods: float = 3.0,
             steps_per_period: int = 40, length: float = 1.0, depth: float = 0.5) -> dict:
    """Standing wave eta = a cos(k x), phi = 0 at t = 0 in a closed tank.

    Returns the relative period error against linear theory, the largest volume change over
    a L and the largest relative energy change over the run."""
    k = mode * math.pi / length
    a = ka / k
    omega = sloshing_frequency(mode, length, depth)
    T = 2 * math.pi / omega
    s = build_settings(Settings, {
        "length": length, "depth": depth,
        "mesh": {"free_surface": free_surface, "bottom": max(free_surface // 2, 4),
                 "walls": max(free_surface // 4, 4)},
        "initial": {"kind": "standing", "mode": mode, "amplitude": a}})
    sv = FNBEMSolver(s, "sloshing")
    sv.initialize(0.0)
    dt = T / steps_per_period
    nsteps = int(round(periods * steps_per_period))
    se = sv.series()
    v0, e0 = se["volume"], se["energy"]
    ts, eta, dv, de = [0.0], [sv.z[0]], [0.0], [0.0]
    t0 = time.perf_counter()
    for _ in range(nsteps):
        sv.advance(dt)
        se = sv.series()
        ts.append(sv.time)
        eta.append(sv.z[0])
        dv.append(se["volume"] - v0)
        de.append(se["energy"] - e0)
    wall = time.perf_counter() - t0
    ts, eta = np.array(ts), np.array(eta)
    w_num = fit_frequency(ts, eta, omega)
    return {"mode": mode, "free_surface": free_surface, "N": sv.snapshot()["points"].shape[0],
            "ka": ka, "period_error": omega / w_num - 1.0,
            "volume_drift": float(np.max(np.abs(dv)) / (a * length)),
            "energy_drift": float(np.max(np.abs(de)) / e0), "wall": wall}


def convergence_order(h: np.ndarray, err: np.ndarray) -> float:
    """Least-squares slope of log |err| against log h."""
    return float(np.polyfit(np.log(h), np.log(np.abs(err)), 1)[0])


# --- 3: piston -----------------------------------------------------------------------------
def piston(kh: float, points_per_wavelength: int = 30, steps_per_period: int = 30,
           depth: float = 0.5, steepness: float = 0.004, tank_wavelengths: float = 4.0,
           periods: float = 11.0, kind: str = "piston") -> dict:
    """Piston (or bottom-hinged flap, ``kind = "flap"``) wavemaker with a small stroke;
    gauges at 1, 1.5 and 2 wavelengths.

    Wave height: twice the first-harmonic amplitude of eta at the gauges over the last three
    periods, against Biesel's H/S. Wavelength: from the phase of that harmonic between the
    gauges 1 wavelength apart, against linear dispersion. A beach over the last 1.5
    wavelengths absorbs the waves (strength = omega)."""
    k = kh / depth
    lam = 2 * math.pi / k
    omega = frequency(k, depth)
    T = 2 * math.pi / omega
    length = tank_wavelengths * lam
    H_lin = steepness * lam
    if kind == "flap":  # stroke S at the still-water level, angle amplitude atan(S / 2h)
        amplitude = math.atan(0.5 * H_lin / biesel_flap(kh) / depth)
    else:
        amplitude = 0.5 * H_lin / biesel_piston(kh)
    nf = int(round(tank_wavelengths * points_per_wavelength))
    gauges = [lam, 1.5 * lam, 2.0 * lam]
    s = build_settings(Settings, {
        "length": length, "depth": depth,
        "mesh": {"free_surface": nf, "bottom": nf, "walls": 12, "wall_grading": 4.0},
        "wavemaker": {"kind": kind, "amplitude": amplitude, "period": T,
                      "ramp_periods": 2.0, "hinge_z": -depth},
        "beach": {"x_start": length - 1.5 * lam, "x_end": length, "strength": omega},
        "output": {"gauges": gauges, "wavemaker_force": False}})
    sv = FNBEMSolver(s, "piston")
    sv.initialize(0.0)
    dt = T / steps_per_period
    ts, eta = [], []
    t0 = time.perf_counter()
    for _ in range(int(round(periods * steps_per_period))):
        sv.advance(dt)
        ts.append(sv.time)
        eta.append(sv.series()["eta"])
    wall = time.perf_counter() - t0
    ts, eta = np.array(ts), np.array(eta)
    m = ts > ts[-1] - 3 * T - 1e-9
    amp = []
    for j in range(3):
        c = harmonic_fit(ts[m], eta[m, j], omega)
        amp.append(c[1] + 1j * c[2])
    amp = np.array(amp)
    H = 2 * np.abs(amp)
    # eta ~ A cos(k x - w t): the fitted phase angle(c1 + i c2) grows like k x
    # the outer gauges are one linear wavelength apart: phase 2 pi + (small, in (-pi, pi])
    k_num = (2 * math.pi + np.angle(amp[2] / amp[0])) / (gauges[2] - gauges[0])
    return {"kh": kh, "N": sv.snapshot()["points"].shape[0],
            "height_ratio": H / H_lin, "wavelength_ratio": k / k_num, "wall": wall}


# --- 4: plunger ----------------------------------------------------------------------------
def plunger(free_surface: int = 150, steps_per_period: int = 40, period: float = 1.0,
            depth: float = 0.5, amplitude: float = 0.03, window=(1.0, 3.4),
            times=(5.0, 7.0), walls: int = 15, body: int = 8) -> dict:
    """The plunger box of the shared channel (tank 5 m, box x in [0, 0.25] m, draft 0.08 m,
    beach over [3.5, 5] m). The wavelength is the distance between every other zero crossing
    (one full wave, so crest/trough asymmetry cancels) for waves lying wholly inside
    ``window``, averaged over snapshots every period/20 within ``times`` (one or more whole
    periods, before the reflection from the far end could come back)."""
    s = build_settings(Settings, {
        "length": 5.0, "depth": depth,
        "mesh": {"free_surface": free_surface, "bottom": free_surface // 2, "walls": walls,
                 "wall_grading": 4.0, "body": body},
        "wavemaker": {"kind": "plunger", "amplitude": amplitude, "period": period,
                      "ramp_periods": 2.0, "width": 0.25, "draft": 0.08},
        "beach": {"x_start": 3.5, "x_end": 5.0, "strength": 3.0},
        "output": {"gauges": [1.0, 2.0, 3.0]}})
    sv = FNBEMSolver(s, "plunger")
    sv.initialize(0.0)
    dt = period / steps_per_period
    every = max(1, steps_per_period // 20)
    full, heights, dv = [], [], []
    v0 = sv.series()["volume"]
    t0 = time.perf_counter()
    step = 0
    while sv.time < times[1] - 1e-9:
        sv.advance(dt)
        step += 1
        if sv.time >= times[0] - 1e-9 and step % every == 0:
            zc = zero_crossings(sv.x, sv.z)
            zc = zc[(zc >= window[0]) & (zc <= window[1])]
            full.extend(zc[2:] - zc[:-2])
            inside = (sv.x >= window[0]) & (sv.x <= window[1])
            heights.append(np.ptp(sv.z[inside]))
            dv.append(sv.series()["volume"] - v0)
    wall = time.perf_counter() - t0
    lam_lin = wavelength(period, depth)
    lam = float(np.mean(full))
    return {"N": sv.snapshot()["points"].shape[0], "wavelength": lam, "linear": lam_lin,
            "error": lam / lam_lin - 1.0, "samples": len(full), "height": float(np.mean(heights)),
            "volume_drift": float(np.max(np.abs(dv))), "wall": wall}


def crest(x: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """x and height of the crest: the vertex of the parabola through the highest node and its
    two neighbours."""
    j = int(np.argmax(z))
    a, b, c = np.polyfit(x[j - 1:j + 2], z[j - 1:j + 2], 2)
    return -b / (2 * a), c - b * b / (4 * a)


SOLITARY_TANK = {"length": 42.0, "depth": 1.0, "gravity": 9.81, "height": 0.1, "x0": 16.0}
"""The solitary wave's tank: h = 1 m, H/h = 0.1, crest 16 m from the left wall (it decays
below 1e-3 H 15.1 m from the crest) and, after 10 h of travel, 16 m from the right one."""


def solitary(initial: dict | None = None, free_surface: int = 168, dt: float = 0.05,
             duration: float = 10.0) -> dict:
    """A solitary wave in :data:`SOLITARY_TANK` over ``duration`` h / c, c = sqrt(g (h + H)),
    from ``initial`` (default: ``kind = "solitary"``). Returns the crest speed over the second
    half as a fraction of c (straight-line fit of the crest's x), the crest height at the end,
    at the middle and its lowest, as fractions of H, and the relative energy change."""
    g = SOLITARY_TANK
    h, H = g["depth"], g["height"]
    c = math.sqrt(g["gravity"] * (h + H))
    initial = initial or {"kind": "solitary", "height": H, "x0": g["x0"]}
    table = {"length": g["length"], "depth": h, "gravity": g["gravity"],
             "mesh": {"free_surface": free_surface, "bottom": free_surface // 2, "walls": 4},
             "initial": initial, "output": {"wavemaker_force": False}}
    sv = FNBEMSolver(build_settings(Settings, table), "solitary")
    t0 = time.perf_counter()
    sv.initialize(0.0)
    end = duration * h / c
    n = round(end / dt)
    ts, xc, hc = [], [], []
    for k in range(n + 1):
        x, z = crest(sv.x, sv.z)
        ts.append(sv.time)
        xc.append(x)
        hc.append(z)
        if k < n:
            sv.advance(dt)
    ts, xc, hc = np.array(ts), np.array(xc), np.array(hc)
    late = ts >= end / 2
    e0 = sv.refs["energy0"]
    return {"speed": float(np.polyfit(ts[late], xc[late], 1)[0]) / c,
            "height_end": float(hc[-1]) / H, "height_mid": float(hc[late][0]) / H,
            "height_min": float(np.min(hc)) / H,
            "energy_drift": abs(sv.series()["energy"] - e0) / e0,
            "N": int(sv._current().bnd.nodes.shape[0]), "wall": time.perf_counter() - t0}


# --- main ----------------------------------------------------------------------------------
def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="coarse resolution")
    args = p.parse_args(argv)
    quick = args.quick

    print("1. Sloshing, ka = 0.01, period error against omega^2 = g k tanh(kh) (L = 1, h = 0.5)")
    sizes = (20, 40, 80) if quick else (20, 40, 80, 160)
    for mode in (1, 2):
        errs = []
        for nf in sizes:
            r = sloshing(mode, nf, periods=3)
            errs.append(r["period_error"])
            print(f"   mode {mode}  free-surface elements {nf:4d} (N = {r['N']:4d}): "
                  f"T_num/T_lin - 1 = {r['period_error']:+.2e}   ({r['wall']:.1f} s)")
        print(f"   mode {mode}  fitted order of |error| in node spacing: "
              f"{convergence_order(1.0 / np.array(sizes), np.array(errs)):.2f}")
    print("2. Standing wave over 10 periods (mode 1, 80 free-surface elements, T/50 steps)")
    for ka in (0.01, 0.1):
        r = sloshing(1, 40 if quick else 80, ka=ka, periods=10, steps_per_period=50)
        print(f"   ka = {ka}: max |dV| / (a L) = {r['volume_drift']:.2e}, max |dE|/E = "
              f"{r['energy_drift']:.2e}   ({r['wall']:.1f} s)")
    print("3. Piston wavemaker, H/lambda = 0.004, gauges at 1, 1.5, 2 wavelengths")
    for kh in (0.5, 1.0, 2.0):
        r = piston(kh, points_per_wavelength=20 if quick else 30)
        hr = ", ".join(f"{v:.4f}" for v in r["height_ratio"])
        print(f"   kh = {kh}: H/H_Biesel = {hr}; lambda/lambda_linear = "
              f"{r['wavelength_ratio']:.4f}   (N = {r['N']}, {r['wall']:.1f} s)")
    print("   (beside the table) flap hinged at the bottom, against Biesel's flap H/S")
    for kh in (1.0, 2.0):
        r = piston(kh, points_per_wavelength=20 if quick else 30, kind="flap")
        hr = ", ".join(f"{v:.4f}" for v in r["height_ratio"])
        print(f"   kh = {kh}: H/H_Biesel = {hr}; lambda/lambda_linear = "
              f"{r['wavelength_ratio']:.4f}   (N = {r['N']}, {r['wall']:.1f} s)")
    print("4. Plunger, T = 1.0 s, h = 0.5 m, amplitude 30 mm, shared 5 m channel")
    r = plunger(free_surface=100 if quick else 150)
    print(f"   wavelength {r['wavelength']:.4f} m vs linear {r['linear']:.4f} m: "
          f"{100 * r['error']:+.2f} % ({r['samples']} full waves in x = 1.0-3.4 m, t = 5-7 s); "
          f"wave height {r['height']:.4f} m; max |dV| {r['volume_drift']:.1e} m^2 "
          f"(N = {r['N']}, {r['wall']:.1f} s)")
    print("5. Solitary wave H/h = 0.1, Boussinesq's first-order start, 10 h / c, h = 1 m")
    for nf, dt in ((168, 0.05), (336, 0.025)):
        r = solitary(free_surface=nf, dt=dt)
        print(f"   {nf} free-surface elements, dt = {dt} s: speed {r['speed']:.4f} c, crest "
              f"{r['height_end']:.4f} H (middle {r['height_mid']:.4f} H, lowest "
              f"{r['height_min']:.4f} H), |dE|/E = {r['energy_drift']:.1e} (N = {r['N']}, "
              f"{r['wall']:.1f} s)")


if __name__ == "__main__":
    main()
