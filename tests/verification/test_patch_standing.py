"""The first coupled run of an MPS patch inside the fully nonlinear BEM tank
(cases/patch/standing.toml: mode 1 of L = 2 m, h = 0.5 m, a = 10 mm; the window
[0.6, 1.4] m x [-0.25 m, surface] in MPS at dp 20 mm), against the same tank all in fnbem
(cases/patch/alone.toml).

The coupled run is not stable over periods yet: the velocity error at the window's bottom
corners grows (cases/patch/README.md, "Limits"). What is checked here is what holds:

* the start: both sides hand each other the wave (phi on the window exactly the wave's; the
  patch's matching particles the wave's velocity, to the low-pass filter's and fnbem's error);
* the first 0.2 s (a tenth of a period, 50 coupling steps): the free surface left of the window
  and the patch's surface against the tank alone, and the water of fnbem plus the patch.

``python -m cosim_validation.patch_standing --periods 0.1`` prints the figures.
"""

import numpy as np

from cosim_validation.mps_patch import Wave
from cosim_validation.patch_standing import _build, report, run

A = 0.01


def test_the_coupled_start_hands_each_side_the_wave():
    _, cpl = _build("standing.toml", 1.0)
    wave = Wave(2.0, 0.5, A)
    to_tank, to_patch = cpl.exchanges
    win = cpl.solvers["tank"].get_interface("window")
    x, z = win.points.T
    C = np.cosh(wave.k * (z + 0.5)) / np.cosh(wave.k * 0.5)
    np.testing.assert_allclose(to_tank.last["phi"], 9.81 * A / wave.omega * C
                               * np.cos(wave.k * x), rtol=1e-12, atol=1e-15)
    pts = to_patch.last.points
    wet = pts[:, 1] < 0.0
    ux, uz = wave.velocity(pts[wet, 0] + 0.6, pts[wet, 1], 0.0)
    err = np.hypot(to_patch.last["u_x"][wet] - ux, to_patch.last["u_z"][wet] - uz)
    scale = np.abs(ux).max()
    assert err.max() < 0.06 * scale, f"{100 * err.max() / scale:.2f} % of the largest speed"


def test_the_first_tenth_of_a_period_follows_the_tank_alone():
    """Measured 0.78 % of a left of the window, 4.4 % in the patch, 1.8 % water (the patch's
    packing); without the head's g dp/2 (combine's constant) 8.4, 24 and 17.5 %. Bounds: the
    patch at half its own error on the exact solution over 3 periods (15.7 % of a, dp 20 mm),
    the water at the exactly driven patch's rise (0.33 % of its water) as a level over the
    tank, 3.2 % of a; left of the window twice the measured figure."""
    f = report(run(periods=0.1, verbose=False))
    assert f["left_rms"] < 1.5, f
    assert f["patch_rms"] < 8.0, f
    assert f["volume"] < 3.2, f
