"""Linear water-wave theory and wavemaker motion laws shared by every solver.

Conventions: x along the tank, z up, still water at z = 0, bottom at z = -h, g = 9.81 m/s^2
unless given. All quantities SI.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

G = 9.81
"""Gravitational acceleration used throughout, m/s^2 (as in the seed paper's Table 1)."""


def wavenumber(omega: float, h: float, g: float = G) -> float:
    """Solve the linear dispersion relation ``omega^2 = g k tanh(k h)`` for k (rad/m).

    ``h = inf`` gives the deep-water value ``omega^2 / g``.
    """
    if omega <= 0:
        raise ValueError(f"omega must be > 0, got {omega}")
    k_deep = omega * omega / g
    if math.isinf(h):
        return k_deep
    if h <= 0:
        raise ValueError(f"depth must be > 0, got {h}")
    f = lambda k: g * k * math.tanh(k * h) - omega * omega
    lo = k_deep
    hi = max(k_deep, omega / math.sqrt(g * h)) * 2.0 + 1e-12
    return brentq(f, lo * 0.5, hi, xtol=1e-15, rtol=1e-15, maxiter=200)


def wavelength(period: float, h: float, g: float = G) -> float:
    """Linear wavelength (m) for a wave period (s) in depth h (m)."""
    return 2.0 * math.pi / wavenumber(2.0 * math.pi / period, h, g)


def frequency(k: float, h: float, g: float = G) -> float:
    """Angular frequency (rad/s) of a linear wave of wavenumber k in depth h."""
    return math.sqrt(g * k * math.tanh(k * h))


def group_velocity(omega: float, h: float, g: float = G) -> float:
    """Linear group velocity (m/s), ``c_g = (omega / k) (1 + 2 k h / sinh 2 k h) / 2``, the
    speed at which a wave train's front (and its reflection) travels; ``h = inf``: deep water,
    ``g / (2 omega)``."""
    k = wavenumber(omega, h, g)
    if math.isinf(h) or 2.0 * k * h > 700.0:
        return 0.5 * omega / k
    return 0.5 * omega / k * (1.0 + 2.0 * k * h / math.sinh(2.0 * k * h))


def sloshing_frequency(n: int, length: float, h: float, g: float = G) -> float:
    """Natural angular frequency of sloshing mode n in a rectangular tank (rad/s),
    ``omega_n^2 = g k_n tanh(k_n h)``, ``k_n = n pi / L``."""
    return frequency(n * math.pi / length, h, g)


def biesel_piston(kh: float) -> float:
    """Piston wavemaker: wave height over stroke, ``H/S = 2 (cosh 2kh - 1)/(sinh 2kh + 2kh)``
    (Biesel 1951)."""
    return 2.0 * (math.cosh(2 * kh) - 1.0) / (math.sinh(2 * kh) + 2 * kh)


def biesel_flap(kh: float, hinge_depth_ratio: float = 1.0) -> float:
    """Flap wavemaker hinged at depth l = ``hinge_depth_ratio`` h below the still water (a fixed
    wall below the hinge): wave height over the stroke S at the still-water line (Biesel 1951;
    Dean & Dalrymple 1991, sec. 6.2)::

        H/S = 4 sinh kh (sinh kh - (cosh kh - cosh(kh - kl)) / kl) / (sinh 2kh + 2kh)

    from the paddle displacement ``S/2 (1 + z/l)`` on -l < z < 0; for l = h (hinged at the
    bottom) ``4 sinh kh (kh sinh kh - cosh kh + 1) / (kh (sinh 2kh + 2kh))``.
    """
    if not 0.0 < hinge_depth_ratio <= 1.0:
        raise ValueError(f"hinge_depth_ratio must lie in (0, 1], got {hinge_depth_ratio}")
    kl = hinge_depth_ratio * kh
    s, c = math.sinh(kh), math.cosh(kh)
    return 4.0 * s * (s - (c - math.cosh(kh - kl)) / kl) / (math.sinh(2 * kh) + 2 * kh)


def ramp(t: float | np.ndarray, duration: float) -> float | np.ndarray:
    """Smooth start-up factor: ``(1 - cos(pi t / duration)) / 2`` for 0 <= t < duration, then 1.

    Continuous with a continuous first derivative at both ends; 0 for t <= 0.
    """
    if duration <= 0:
        return np.where(np.asarray(t) > 0, 1.0, 0.0) if np.ndim(t) else float(t > 0)
    s = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)
    out = 0.5 * (1.0 - np.cos(np.pi * s))
    return float(out) if np.ndim(out) == 0 else out


def ramp_rate(t: float, duration: float) -> float:
    """Time derivative of :func:`ramp`, 1/s."""
    if duration <= 0 or t <= 0 or t >= duration:
        return 0.0
    return 0.5 * math.pi / duration * math.sin(math.pi * t / duration)


def oscillation(
    t: float, amplitude: float, period: float, ramp_duration: float, phase: float = 0.0
) -> tuple[float, float, float]:
    """Ramped sinusoidal motion ``s(t) = amplitude * ramp(t) * sin(omega t + phase)``.

    Returns (displacement m, velocity m/s, acceleration m/s^2), exact derivatives of s.
    Used for plunger (vertical), piston (horizontal) and flap (angle, rad) wavemakers.
    """
    w = 2.0 * math.pi / period
    r = ramp(t, ramp_duration)
    if 0 < t < ramp_duration:
        a = math.pi / ramp_duration
        dr = 0.5 * a * math.sin(a * t)
        ddr = 0.5 * a * a * math.cos(a * t)
    else:
        dr = ddr = 0.0
    sn, cs = math.sin(w * t + phase), math.cos(w * t + phase)
    s = amplitude * r * sn
    v = amplitude * (dr * sn + r * w * cs)
    acc = amplitude * (ddr * sn + 2.0 * dr * w * cs - r * w * w * sn)
    return s, v, acc


def zero_crossings(x: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Positions where eta(x) changes sign, by linear interpolation (x increasing)."""
    x = np.asarray(x, dtype=float)
    eta = np.asarray(eta, dtype=float)
    s = np.sign(eta)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    return x[idx] - eta[idx] * (x[idx + 1] - x[idx]) / (eta[idx + 1] - eta[idx])


def wavelength_from_profile(
    x: np.ndarray, eta: np.ndarray, x_min: float = -np.inf, x_max: float = np.inf
) -> float:
    """Mean wavelength from zero crossings of a profile within [x_min, x_max]:
    twice the mean distance between successive zero crossings (the seed paper's measure)."""
    zc = zero_crossings(x, eta)
    zc = zc[(zc >= x_min) & (zc <= x_max)]
    if zc.size < 3:
        raise ValueError(f"need at least 3 zero crossings to measure a wavelength, found {zc.size}")
    return 2.0 * float(np.mean(np.diff(zc)))
