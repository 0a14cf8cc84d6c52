"""Still water in a tank: the MPS pressure is hydrostatic (coarse version of
cases/hydrostatic).

Coarse: H = 0.5 m, dp = 25 mm (20 particle layers), 1 s. Tolerances from the resolution: the
pressure of a particle stands for its cell (+-dp/2, i.e. +-2.5 % of rho g H in a point value),
and the column breathes by a fraction of a layer; so we ask for the fitted hydrostatic slope
within 3 %, the RMS error at the end within 6 % of rho g H (about one cell of head), and no
misflagged interior particle after 0.5 s.
"""


import numpy as np
import pytest

from cosim.config import build_settings
from cosim_validation import hydrostatic as hydro
from solvers.mps import MPSSolver, Settings


def test_hydrostatic_tank_coarse():
    r = hydro.run(dp=0.025, t_end=1.0, formulation="lownoise", width=0.5)
    assert r["rms_final"] <= 0.06
    assert r["misflagged"] == 0


@pytest.mark.parametrize("formulation", ["lownoise", "plain"])
def test_hydrostatic_slope(formulation):
    s = build_settings(Settings, {"dp": 0.025, "formulation": formulation,
                                  "tank": {"length": 0.5, "depth": 0.5, "wall_height": 0.1}})
    m = MPSSolver(s)
    m.initialize(0.0)
    fl = m.kind == 0
    slopes = []
    for _ in range(5):
        m.advance(0.1)
        deep = fl & (m.pos[:, 1] < -0.1)
        slopes.append(np.polyfit(m.pos[deep, 1], m.p[deep], 1)[0])
    # time-mean of the fitted slope dp/dz = -rho g
    assert np.mean(slopes) == pytest.approx(-1000 * 9.81, rel=0.03)
