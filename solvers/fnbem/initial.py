"""The free surface of the fnbem tank at the start: elevation eta(x) and surface potential phi(x).

``[initial] kind``:

- ``still``: eta = 0, phi = 0.
- ``standing``: the linear standing wave eta = a cos(n pi x / L), phi = 0 (a sloshing mode at
  the instant of zero velocity), or with ``phase = "flat"`` a quarter period earlier: eta = 0,
  phi = (g a / omega) cos(k x) on the surface (and C(z) cos(k x) times that on a window).
- ``solitary``: the first-order solitary wave of Boussinesq (1872), travelling in +x, on water
  of depth h::

      eta(x) = H sech^2(kappa (x - x0)),   kappa = sqrt(3 H / (4 h^3)),   c = sqrt(g (h + H))

  with the depth-uniform horizontal velocity that carries the wave's volume flux,
  u = c eta / (h + eta). The surface potential is phi = int u dx, which has a closed form
  (substitute tanh(kappa (x - x0)))::

      phi(x) = sqrt(g H) / kappa * artanh(sqrt(H / (h + H)) tanh(kappa (x - x0)))

  (odd about the crest; phi is defined up to a constant, which the tank does not feel).
  eta falls below ``SOLITARY_TAIL`` H at a distance acosh(TAIL^-1/2) / kappa from the crest.
- ``file``: x, eta, phi from a CSV file (the format of :func:`cosim.signals.read_csv`: comma-
  separated numbers, ``#`` comments, an optional header line), x increasing, interpolated onto
  the free-surface nodes by not-a-knot cubic splines of eta(x) and phi(x). A node at an x of
  the file takes its row's values (to rounding).

References: J. Boussinesq (1872), Theorie des ondes et des remous qui se propagent le long d'un
canal rectangulaire horizontal, J. Math. Pures Appl. (2) 17, 55-108.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cosim import SettingsError
from cosim.signals import read_csv

SOLITARY_TAIL = 1e-3
"""The solitary wave must have decayed below this fraction of its height at both ends of the
free surface (the walls see a wave that is not there)."""


def solitary(x: np.ndarray, height: float, x0: float, depth: float,
             gravity: float) -> tuple[np.ndarray, np.ndarray]:
    """Boussinesq's first-order solitary wave (module docstring) at the points x.

    Parameters
    ----------
    x : (n,) positions along the tank, m.
    height : H, m; x0 : crest position, m; depth : still-water depth h, m; gravity : g, m/s^2.

    Returns
    -------
    eta, phi : (n,) elevation (m) and surface potential (m^2/s).
    """
    kappa = math.sqrt(3.0 * height / (4.0 * depth ** 3))
    arg = kappa * (np.asarray(x, dtype=float) - x0)
    eta = height / np.cosh(arg) ** 2
    a = math.sqrt(height / (depth + height))
    phi = math.sqrt(gravity * height) / kappa * np.arctanh(a * np.tanh(arg))
    return eta, phi


def solitary_extent(height: float, depth: float) -> float:
    """Distance from the crest at which eta = SOLITARY_TAIL * H, m."""
    kappa = math.sqrt(3.0 * height / (4.0 * depth ** 3))
    return math.acosh(SOLITARY_TAIL ** -0.5) / kappa


def read_surface(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, eta, phi of an initial-surface CSV file; SettingsError with key ``file`` for a file
    that is missing or unreadable, not three columns of finite numbers, fewer than 4 rows, or x
    that does not increase."""
    _, data, lines = read_csv(path, needs="an initial surface needs x, eta and phi")
    if data.shape[1] != 3:
        raise SettingsError(f"{path} has {data.shape[1]} columns; an initial surface needs "
                            "three: x, eta, phi", key="file")
    if data.shape[0] < 4:
        raise SettingsError(f"{path} has {data.shape[0]} rows of data; an initial surface "
                            "needs at least 4", key="file")
    x = data[:, 0]
    bad = np.nonzero(np.diff(x) <= 0)[0]
    if bad.size:
        i = int(bad[0])
        raise SettingsError(f"{path}, line {lines[i + 1]}: x does not increase (x = "
                            f"{x[i + 1]:g} m after {x[i]:g} m)", key="file")
    return x, data[:, 1].copy(), data[:, 2].copy()


def from_file(path: Path, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """eta and phi of the file at the free-surface nodes x (increasing), by cubic splines;
    SettingsError with key ``file`` when the file's x does not cover [x[0], x[-1]]."""
    from scipy.interpolate import CubicSpline

    fx, eta, phi = read_surface(path)
    lo, hi = float(x[0]), float(x[-1])
    tol = 1e-9 * max(1.0, abs(hi))
    if fx[0] > lo + tol or fx[-1] < hi - tol:
        raise SettingsError(f"{path} gives x in [{fx[0]:g}, {fx[-1]:g}] m; it must cover the "
                            f"free surface [{lo:g}, {hi:g}] m", key="file")
    xc = np.clip(x, fx[0], fx[-1])
    return CubicSpline(fx, eta)(xc), CubicSpline(fx, phi)(xc)
