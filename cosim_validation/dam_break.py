"""Shared helpers of the dam-break validations: the reference CSV files, the Buchner set-up,
equal sub-steps, and the exact corner flow.

The dam-break scripts step the MPS solver themselves (``next_substep``) rather
than run a case through :class:`cosim.run.Runner`: they read probes, fronts or the wall
pressure after every sub-step or output interval, which the run file does not hold."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cosim_validation import CASES

# The reference series, measured and computed, each file with its provenance in its header
# (data/README.md lists them).
CASE_DATA = CASES / "dam_break" / "data"


def read_csv(name: str, folder: Path = CASE_DATA) -> np.ndarray:
    """Numeric columns of a validation CSV (comment lines '#' and the header skipped)."""
    rows = []
    for line in (folder / name).read_text().splitlines():
        if not line or line.startswith("#") or not line[0].isdigit() and line[0] != "-":
            continue
        rows.append([float(v) for v in line.split(",")])
    return np.array(rows)


# The Buchner (2002) dam break: water column H x W against the left wall of a tank L long,
# pressure sensor P1 on the right wall ZP above the floor; the walls stand WALL above the
# still water (the run-up jet on the right wall rises ~3 m).
H, W, L, ZP = 0.6, 1.2, 3.22, 0.16
WALL = 3.0
G = 9.81


def buchner_solver(dp: float, extra: dict | None = None, formulation: str | None = None):
    """An initialised MPS solver of the Buchner set-up. No ``probes`` setting: the scripts read
    ``probe_pressure`` themselves at every sub-step, and a solver probe would compute the
    same pressure again inside each advance for a series nobody reads."""
    from cosim.config import build_settings
    from solvers.mps import MPSSolver, Settings

    table = {"dp": dp, "tank": {"length": L, "depth": H, "water_x1": W, "wall_height": WALL}}
    if formulation is not None:
        table["formulation"] = formulation
    m = MPSSolver(build_settings(Settings, {**table, **(extra or {})}))
    m.initialize(0.0)
    return m


def next_substep(m, t: float) -> float:
    """The next sub-step towards time t: what is left, cut into equal sub-steps each at most
    the stable one (as ``advance()`` cuts its step). ``min(stable, left)`` would end on a
    sliver sub-step, whose pressure goes with 1/dt^2 and kicks the fluid."""
    left = t - m.time
    return left / math.ceil(left / m.max_stable_dt() - 1e-9)


def corner_wall_pressure(z, h: float):
    """Steady potential flow of a layer h deep at speed U along a floor, turned up a vertical
    wall (no gravity): the wall pressure p / (rho U^2 / 2) at height z above the floor.

    It is half of a jet 2h wide hitting a wall normally (the floor is the jet's symmetry line).
    By the hodograph (zeta = dw/dz on the quarter disc, mapped to the strip of w), the speed
    q U on the wall at height z is given by ``z = (4 h / pi) (artanh q + arctan q)``, and
    p = (1 - q^2) rho U^2 / 2. Check: the wall force, the integral of p over z, is rho U^2 h,
    the layer's momentum flux."""
    s = np.linspace(0.0, 40.0, 400001)                       # s = artanh q
    zs = 4.0 * h / math.pi * (s + np.arctan(np.tanh(s)))
    return np.interp(np.asarray(z, dtype=float), zs, 1.0 / np.cosh(s) ** 2)


# De Courcy et al.'s (2024) computed wall pressure (incompressible delta-SPH, H/dp = 400) on
# the right wall of this set-up, by height above the floor (m, for H = 0.6 m): 0.16 m is P1.
DECOURCY = {0.16: "decourcy_2024_wall_0.267H.csv", 0.06: "decourcy_2024_wall_0.1H.csv"}


def decourcy_wall_series(height: float = ZP, step: float = 0.01,
                         half_width: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """De Courcy et al.'s (2024) p*(t*) on the right wall ``height`` above the floor (a key of
    ``DECOURCY``), on a uniform grid in t* from 2.

    The digitised points (``data/decourcy_2024_wall_*.csv``) trace two edges of the plotted
    line about 0.03 apart; each grid value is the mean of the points within ``half_width`` of
    it in t*. Before the first point the wall is dry (p* = 0)."""
    d = read_csv(DECOURCY[height], CASE_DATA)
    t, p = d[:, 0], d[:, 1]
    grid = np.arange(2.0, t.max() - half_width + 1e-9, step)
    out = np.zeros_like(grid)
    for k, x in enumerate(grid):
        near = np.abs(t - x) <= half_width
        if np.any(near):
            out[k] = p[near].mean()
        elif x > t.min():
            raise ValueError(f"gap in the digitised series {DECOURCY[height]} at t* = {x:.2f}")
    return grid, out


def lobovsky_wall_series(step: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Lobovsky et al.'s (2014) measured p*(t*) on the right wall at 0.267 H (P1's height, at
    half Buchner's scale), linearly interpolated onto a uniform grid in t* from 2."""
    d = read_csv("lobovsky_2014_wall_0.267H.csv", CASE_DATA)
    grid = np.arange(2.0, d[-1, 0] + 1e-9, step)
    return grid, np.interp(grid, d[:, 0], d[:, 1])
