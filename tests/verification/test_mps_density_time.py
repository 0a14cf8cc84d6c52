"""The density term of the mixed PPE source and the sub-step (``density_time``).

With the default weight, the density term ``gamma_mixed (n* - n0)/(n0 dt^2)`` corrects a
fixed fraction gamma of the density error per sub-step and gives the particles a velocity of
order ``gamma (n*-n0)/n0 dp/dt``, which the next sub-step's divergence term takes back only
in part: a spring of frequency sqrt(gamma)/dt. The shorter the sub-step, the stiffer the
spring, and the 1.6 m still-water tank of solvers/mps/README.md grows the sooner (RMS
396 mm/s at 4 s with dt_max 0.5 ms, 6.5 mm/s with 1 ms). ``density_time`` fixes the spring's
frequency at 1/tau, tau = density_time sqrt(dp/g), whatever the sub-step.

The test: a 0.3 x 0.3 m tank at dp = 20 mm whose fluid is displaced by
0.05 dp sin(2 pi x / 8 dp) (density errors of about 4 %), run for 20 ms at dt_max = 1 ms and
0.25 ms; the largest RMS speed over that time. Measured: default 35.6 / 84.9 mm/s
(x 2.4 for the four-times shorter sub-step), density_time 0.221: 10.4 / 5.6 mm/s (x 0.54).
"""

import numpy as np

from cosim.config import build_settings
from solvers.mps import MPSSolver, Settings

DP = 0.02


def _perturbed_tank(settings: dict):
    """A 0.3 m tank at rest with the fluid shifted sideways by 0.05 dp sin(2 pi x / 8 dp)
    (a ~4 % density error); returns the solver and its fluid mask."""
    tab = {"dp": DP, "tank": {"length": 0.3, "depth": 0.3, "wall_height": 0.1}}
    tab.update(settings)
    m = MPSSolver(build_settings(Settings, tab))
    m.initialize(0.0)
    fl = m.kind == 0
    x = m.pos[fl, 0].copy()
    m.pos[fl, 0] = x + 0.05 * DP * np.sin(2 * np.pi * x / (8 * DP))
    m._refresh_neighbours(force=True)
    return m, fl


def _peak_rms(settings: dict, dt_max: float, t_end: float = 0.02) -> float:
    m, fl = _perturbed_tank({**settings, "dt_max": dt_max})
    peak = 0.0
    while m.time < t_end - 1e-9:
        m.advance(0.005)
        u2 = (m.vel[fl] ** 2).sum(1)
        peak = max(peak, float(np.sqrt(u2.mean())))
    return peak


def test_density_time_response_does_not_grow_with_shorter_substeps():
    s = {"density_time": 0.221}
    coarse, fine = _peak_rms(s, 1e-3), _peak_rms(s, 2.5e-4)
    assert fine <= coarse, f"{1e3 * coarse:.1f} -> {1e3 * fine:.1f} mm/s"


def test_per_substep_density_term_grows_with_shorter_substeps():
    coarse, fine = _peak_rms({}, 1e-3), _peak_rms({}, 2.5e-4)
    assert fine >= 1.8 * coarse, f"{1e3 * coarse:.1f} -> {1e3 * fine:.1f} mm/s"

