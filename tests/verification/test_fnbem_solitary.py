"""fnbem with a solitary wave: its crest travels at c = sqrt(g (h + H)) and keeps its height.

h = 1 m, H = 0.1 m (H/h = 0.1), a 42 m tank with the crest at x0 = 16 m, 168 free-surface
elements (dx = h / 4, about 15 per wave half-width 1 / kappa = 3.65 m), dt = 0.05 s, for
10 h / c = 3.05 s: the wave travels 10 m and stays more than 15 m (where eta < 1e-3 H) from
either wall.

Boussinesq's first-order start is not an exact solitary wave of the full equations: it sheds
a small dispersive tail, and the crest drops to 0.968 H at t = 0.6 s, then settles at 0.980 H
(0.9778 H at 5 h / c, 0.9805 H at 10 h / c). The crest speed, a straight-line fit of the
crest's x over the second half of the run, is 1.0003 c (1.0003 c at dt = 0.025 s; 0.9980 c at
twice the elements and half the step). The exact speed of a solitary wave of that height
(Fenton 1972, c^2 / (g h) = 1 + e - e^2 / 20 - ..., e = 0.098) is 0.9989 c; first-order
c = sqrt(g (h + H)) is the reference asserted. Energy changes by 4.3e-5.
`python -m solvers.fnbem.validate` (item 5) prints these figures.
"""

import numpy as np
import pytest

from solvers.fnbem.initial import solitary
from solvers.fnbem.validate import SOLITARY_TANK
from solvers.fnbem.validate import solitary as run


def assert_solitary(r: dict) -> None:
    """Bounds from the first-order start's measured figures (module docstring): speed within
    0.5 % of c, the crest settled between 0.97 H and 0.99 H and changing by less than 0.6 %
    of H over the second half, energy kept to 1e-4."""
    assert abs(r["speed"] - 1.0) < 5e-3, r
    assert 0.97 < r["height_end"] < 0.99, r
    assert abs(r["height_end"] - r["height_mid"]) < 6e-3, r
    assert r["energy_drift"] < 1e-4, r


def test_solitary_wave_travels_at_its_speed_and_keeps_its_height():
    assert_solitary(run())


def test_the_check_fails_for_the_hump_started_at_rest(tmp_path):
    """The same eta with phi = 0 (from a file) splits into two waves of about H / 2 running
    apart: the measurement above must reject it (crest 0.49 H)."""
    g = SOLITARY_TANK
    x = np.linspace(0.0, g["length"], 421)
    eta, _ = solitary(x, g["height"], g["x0"], g["depth"], g["gravity"])
    path = tmp_path / "hump.csv"
    np.savetxt(path, np.column_stack((x, eta, np.zeros_like(x))), delimiter=",")
    r = run({"kind": "file", "file": str(path)})
    assert r["height_end"] < 0.6, r
    with pytest.raises(AssertionError):
        assert_solitary(r)
