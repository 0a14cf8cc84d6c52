"""Still water stays still (spurious motion would disturb the hybrid and a floating body).

Bound from the resolution: the velocity scale of a particle-size disturbance is sqrt(g dp)
(0.31 m/s at dp = 10 mm); a quiet solver keeps the fluid at a few per cent of it (a particle
then drifts well under dp/4 in 1 s). We ask, at every 0.05 s over 1 s, for
max |u| <= 0.05 sqrt(g dp) (15.7 mm/s at dp = 10 mm) and RMS <= 0.01 sqrt(g dp) (3.1 mm/s).

``test_corrected_gradient_keeps_still_water_quiet``: tank 0.3 x 0.3 m, dp = 10 mm, the default
(lownoise) formulation, whose gradient is 'corrected' (the p_j - p_i sum times the inverse
moment matrix, Khayyer & Gotoh 2011, plus the short-range repulsion). Measured:
max 10.0 mm/s, RMS 1.4 mm/s.

``test_plain_formulation_is_not_quiet`` shows that the test can fail: the same tank with
``formulation = "plain"`` (Koshizuka & Oka 1996: the uncorrected gradient, the density source)
reaches max 346 mm/s, RMS 99 mm/s within 1 s.
"""

import math

from cosim_validation import still_water

DP = 0.01
SCALE = math.sqrt(9.81 * DP)


def _speeds(settings):
    hist = still_water.run(dp=DP, width=0.3, depth=0.3, t_end=1.0, settings=settings)
    return max(h[1] for h in hist), max(h[2] for h in hist)


def test_corrected_gradient_keeps_still_water_quiet():
    umax, urms = _speeds({})
    assert umax <= 0.05 * SCALE, f"max |u| {1e3 * umax:.1f} mm/s"
    assert urms <= 0.01 * SCALE, f"rms |u| {1e3 * urms:.1f} mm/s"


def test_plain_formulation_is_not_quiet():
    umax, urms = _speeds({"formulation": "plain"})
    assert umax > 0.1 * SCALE and urms > 0.02 * SCALE
