"""A slab of water sliding over a flat bottom keeps its speed with ``wall_slip`` (lownoise).

Exact solution: a layer 0.06 m deep and 1.0 m long moving at U = 2 m/s over a frictionless
bottom (water's nu = 1e-6 m^2/s: a boundary layer sqrt(nu t) = 0.45 mm thick, a twentieth of
dp, after 0.2 s): its ends collapse under gravity and the rarefactions from them run in at
sqrt(g h) = 0.77 m/s, 0.15 m in 0.2 s; the middle 0.4 m of the slab (0.3 m from either end at
the start) is untouched and moves at U at every depth. dp = 10 mm (6 rows), the particles
jittered by up to 0.1 dp (seeded; a perfect lattice moving rigidly shows no drag, the dam
break's collapse disorders it), 0.2 s (0.4 m of travel, 40 wall particles passed, about 300
sub-steps).

Measured (bottom row / the three rows above / bottom-row n/n0 / its free-surface
flags, middle 0.4 m): with ``wall_slip`` 1.0009 / 0.9995 / 0.999 / 0 at 0.1 s, 1.0020 / 0.9985 /
0.999 / 0 at 0.2 s, 1.0019 / 0.9986 / 0.998 / 0 at 0.3 s; without it 0.944 / 0.996 / 0.986 / 5 %
at 0.1 s, 0.691 / 0.968 / 0.977 / 19 % at 0.2 s, 0.431 / 0.907 / 0.935 / 47 % at 0.3 s: the full
velocity divergence of a fluid-wall pair oscillates with the particle's offset along the wall
and the PPE rectifies it into a drag on the bottom row, which then shears and dilates the layer
(solvers/mps/README.md, "Options of the mixed source"; at dp = 10 mm the Buchner run-up's
bottom row is slowed to 1.8 m/s under 2.9 m/s, 52 % of it flagged free surface). We ask for
the bottom row within 1 % of U, n/n0 > 0.98 and no bottom-row flags (< 2 %) with the option,
and for the drag to show without it (below 0.9 U), so the test fails if the option stops
acting or if the wall-normal part were dropped too (the layer would then sink into the bottom).
"""

import numpy as np

from cosim.config import build_settings
from solvers.mps import FLUID, MPSSolver, Settings

U, DP, DEPTH, T_END = 2.0, 0.01, 0.06, 0.2


def _slab(slip: bool) -> tuple[float, float, float, float]:
    s = build_settings(Settings, {"dp": DP, "wall_slip": slip,
                                  "tank": {"length": 2.0, "depth": DEPTH, "water_x1": 1.0,
                                           "wall_height": 0.1}})
    m = MPSSolver(s)
    m.initialize(0.0)
    fl = m.kind == FLUID
    m.vel[fl, 0] = U
    rng = np.random.default_rng(1)
    m.pos[fl] += rng.uniform(-0.1, 0.1, size=(int(fl.sum()), 2)) * DP
    while m.time < T_END - 1e-12:
        m.advance(min(m.max_stable_dt(), T_END - m.time))
    x, z = m.pos[:, 0], m.pos[:, 1] + DEPTH
    core = fl & (np.abs(x - (0.5 + U * T_END)) < 0.2)
    bottom = core & (z < DP)
    above = core & (z >= DP) & (z < 4 * DP)
    assert bottom.sum() >= 30 and above.sum() >= 90
    return (float(m.vel[bottom, 0].mean() / U), float(m.vel[above, 0].mean() / U),
            float(m.ndens[bottom].mean() / m.n0), float(m.surface[bottom].mean()))


def test_wall_slip_keeps_the_bottom_row_at_the_slab_speed():
    u_bot, u_up, n_bot, flags = _slab(True)
    assert abs(u_bot - 1.0) < 0.01, u_bot
    assert abs(u_up - 1.0) < 0.01, u_up
    assert n_bot > 0.98, n_bot
    assert flags < 0.02, flags
    u_bot_full, _, _, _ = _slab(False)
    assert u_bot_full < 0.9, u_bot_full    # the drag the option removes
