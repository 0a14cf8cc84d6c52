"""Dam break: surge front against Martin & Moyce (1952), a = 2.25 in (coarse version of
cosim_validation/martin_moyce.py).

The front is resolved to +-dp/2 = 0.05 a at 10 particles across (1.5-3 % of Z), and MPS fronts
lead this experiment by about 12 % on average (the gate is lifted in finite time in the
experiment, so its front lags from the start; data README); so we ask for a mean relative error
over T in [1, 3] below 20 % and a front that leads (positive mean signed error).

Convergence (lownoise, the default): 10, 15, 20 particles across; the mean |Z_h - Z_h'| over
T in [1, 3] between successive resolutions must shrink and the observed order must be > 0.5.
Measured: 0.071 -> 0.031, order 1.41; errors 12.1, 14.7, 14.1 %.

Against the original MPS paper's own simulation (Koshizuka & Oka 1996, digitised in
cases/dam_break/data/koshizuka_oka_1996_mps_front.csv; it leads the experiment by 13.3 %):
measured: signed mean over T in [1, 2.94] -1.7, +1.4, +3.0 % at 10, 15, 20 across
(+2.1 % at 40). The digitised curve is good to about 1 % and our front moves by 1-3 % between
these resolutions, so at 15 and 20 across we ask for it within 5 % of theirs: a front that
is slowed (too much drag or viscosity) or too fast by the size of the experimental gap fails.
"""


import numpy as np

from cosim_validation import martin_moyce


def test_surge_front_coarse():
    r = martin_moyce.run(10, "plain")
    assert r["err"] <= 0.20
    assert r["bias"] > 0.0
    assert r["Z"][-1] > 3.0    # the front did travel: Z(T = 3.2) > 3 (experiment ~ 4)


def test_surge_front_converges_lownoise():
    res = [martin_moyce.run(n, "lownoise") for n in (10, 15, 20)]
    for r in res:
        assert r["err"] <= 0.20 and r["bias"] > 0.0
    for r in res[1:]:
        assert abs(r["err_ko_mps"]) <= 0.05, r["err_ko_mps"]
    d0 = float(np.mean(np.abs(res[1]["Z_at_T"] - res[0]["Z_at_T"])))
    d1 = float(np.mean(np.abs(res[2]["Z_at_T"] - res[1]["Z_at_T"])))
    assert d1 < d0
    h = np.array([r["dp"] for r in res])
    assert martin_moyce.observed_order(h, (d0, d1)) > 0.5


def test_observed_order_recovers_a_known_order():
    h = np.array([0.1, 1 / 15, 0.05])
    u = 1.0 + 0.7 * h**1.5
    p = martin_moyce.observed_order(h, (abs(u[1] - u[0]), abs(u[2] - u[1])))
    assert abs(p - 1.5) < 1e-6
