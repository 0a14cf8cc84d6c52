"""fnbem with a solitary wave: its crest travels at c = sqrt(g (h + H)) and keeps its height.

h = 1 m, H = 0.1 m (H/h = 0.1), a 42 m tank with the crest at x0 = 16 m, 168 free-surface
elements (dx = h / 4, about 15 per wave half-width 1 / kappa = 3.65 m), dt = 0.05 s, for
10 h / c = 3.05 s: the wave travels 10 m and stays more than 15 m (where eta < 1e-3 H) from
either wall.

Boussinesq's first-order start is not an exact solitary wave of the full equations: it sheds
a small dispersive tail, and the crest drops to 0.968 H at t = 0.6 s, then settles at
0.980 H (0.9776 H at 5 h / c, 0.9805 H at 10 h / c). The crest speed, a straight-line fit of the crest's
x over the second half of the run, is 1.0003 c (1.0003 c at dt = 0.025 s; 0.9980 c at twice
the elements and half the step). The exact speed of a solitary wave of that height (Fenton
1972, c^2 / (g h) = 1 + e - e^2 / 20 - ..., e = 0.098) is 0.9989 c; first-order
c = sqrt(g (h + H)) is the reference asserted. Energy changes by 4.3e-5.
"""

import math

import numpy as np
import pytest

from cosim.config import build_settings
from solvers.fnbem import FNBEMSolver, Settings
from solvers.fnbem.initial import solitary

DEPTH, HEIGHT, X0, LENGTH = 1.0, 0.1, 16.0, 42.0
GRAVITY = 9.81
C = math.sqrt(GRAVITY * (DEPTH + HEIGHT))


def crest(x: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """x and height of the crest: the vertex of the parabola through the highest node and its
    two neighbours."""
    j = int(np.argmax(z))
    xs, zs = x[j - 1:j + 2], z[j - 1:j + 2]
    a, b, c = np.polyfit(xs, zs, 2)
    return -b / (2 * a), c - b * b / (4 * a)


def tank(initial: dict) -> FNBEMSolver:
    table = {"length": LENGTH, "depth": DEPTH, "gravity": GRAVITY,
             "mesh": {"free_surface": 168, "bottom": 84, "walls": 4},
             "initial": initial, "output": {"wavemaker_force": False}}
    sv = FNBEMSolver(build_settings(Settings, table), "tank")
    sv.initialize(0.0)
    return sv


def run(sv: FNBEMSolver, dt: float = 0.05) -> dict:
    """Crest speed over the second half of 10 h / c, the crest height at its end and at its
    middle, and the energy drift."""
    end = 10 * DEPTH / C
    n = round(end / dt)
    t, xc, hc = [], [], []
    for k in range(n + 1):
        x, h = crest(sv.x, sv.z)
        t.append(sv.time)
        xc.append(x)
        hc.append(h)
        if k < n:
            sv.advance(dt)
    t, xc, hc = np.array(t), np.array(xc), np.array(hc)
    late = t >= end / 2
    e0 = sv.refs["energy0"]
    return {"speed": np.polyfit(t[late], xc[late], 1)[0], "height_end": hc[-1],
            "height_mid": hc[late][0], "energy_drift": abs(sv.series()["energy"] - e0) / e0}


def assert_solitary(r: dict) -> None:
    """Bounds from the first-order start's measured figures (module docstring): speed within
    0.5 % of c, the crest settled between 0.97 H and 0.99 H and changing by less than 0.6 %
    of H over the second half, energy kept to 1e-4."""
    assert abs(r["speed"] / C - 1.0) < 5e-3, r
    assert 0.97 * HEIGHT < r["height_end"] < 0.99 * HEIGHT, r
    assert abs(r["height_end"] - r["height_mid"]) < 6e-3 * HEIGHT, r
    assert r["energy_drift"] < 1e-4, r


def test_solitary_wave_travels_at_its_speed_and_keeps_its_height():
    assert_solitary(run(tank({"kind": "solitary", "height": HEIGHT, "x0": X0})))


def test_the_check_fails_for_the_hump_started_at_rest(tmp_path):
    """The same eta with phi = 0 (from a file) splits into two waves of about H / 2 running
    apart: the measurement above must reject it (crest 0.49 H)."""
    x = np.linspace(0.0, LENGTH, 421)
    eta, _ = solitary(x, HEIGHT, X0, DEPTH, GRAVITY)
    path = tmp_path / "hump.csv"
    np.savetxt(path, np.column_stack((x, eta, np.zeros_like(x))), delimiter=",")
    r = run(tank({"kind": "file", "file": str(path)}))
    assert r["height_end"] < 0.6 * HEIGHT, r
    with pytest.raises(AssertionError):
        assert_solitary(r)
