"""Still water in the 1.6 m x 0.3 m tank at dp = 20 mm over several seconds, at three sub-steps.

Threshold: RMS fluid speed <= 2e-3 sqrt(g H) (3.4 mm/s for H = 0.3 m) at every output (every
0.5 s), and no growth: the mean RMS speed over t = 3-4 s no larger than over t = 1-2 s.

``test_quiet_settings_hold_still_water_at_every_substep``: the opt-in density time scale with
the stronger short-range repulsion (``density_time = 0.221``, ``repulsion_floor = 16``) at
``dt_max`` x 0.5, 1, 2 over 4 s. Over longer times these settings too grow a tank-scale shear
flow (from about 7 s, saturating near 10 mm/s; docs/validation.md, MPS still water), so the
window is short.

``test_default_grows_at_half_substep`` shows that the threshold can fail: the default settings
at ``dt_max`` = 0.5 ms exceed it three times over within 2 s (the density term's spring of frequency
sqrt(gamma_mixed)/dt through the non-conservative gradient).
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "cases" / "hydrostatic"))
import still_water_long  # noqa: E402

DP = 0.02
DEPTH = 0.3
LIMIT = 2e-3 * math.sqrt(9.81 * DEPTH)   # m/s
QUIET = {"density_time": 0.221, "repulsion_floor": 16.0}


def _run(settings: dict, t_end: float) -> dict:
    return still_water_long.run(dp=DP, width=1.6, depth=DEPTH, t_end=t_end, every=0.5,
                                settings=settings)


@pytest.mark.parametrize("factor", [0.5, 1.0, 2.0])
def test_quiet_settings_hold_still_water_at_every_substep(factor):
    r = _run({**QUIET, "dt_max": factor * 1e-3}, t_end=4.0)
    t, u = r["t"], r["u_rms"]
    first = u[(t >= 1.0 - 1e-9) & (t <= 2.0 + 1e-9)].mean()
    last = u[t >= 3.0 - 1e-9].mean()
    assert u.max() <= LIMIT, f"RMS speed {1e3 * u.max():.2f} mm/s at t = {t[np.argmax(u)]} s"
    assert last <= first, f"mean RMS speed {1e3 * first:.2f} -> {1e3 * last:.2f} mm/s"


def test_default_grows_at_half_substep():
    r = _run({"dt_max": 5e-4}, t_end=2.0)
    assert r["u_rms"].max() > 3 * LIMIT, f"RMS speed {1e3 * r['u_rms'].max():.2f} mm/s"
