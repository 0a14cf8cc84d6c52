"""A layer turned up a wall: MPS wall pressure against the exact steady corner flow.

Coarse version of cases/dam_break/corner_flow.py (the Buchner impact in isolation, g = 0): a
layer h deep at U turns up the right wall; the time-mean pressure of the wall particles over
t in [0.35, 0.85] s is compared with steady potential flow, p / (rho U^2/2) = 1 - q^2 at
z = (4h/pi)(artanh q + arctan q) (1.000, 0.847, 0.461, 0.148 at z = 0, h, 2h, 3h), whose
integral, the wall force, is rho U^2 h.

Measured 2026-12-20 (`wall_slip`, 10 across; two averaging windows): RMS error over z in
[0, 4h] 0.055 / 0.070, force 1.055 / 1.093 rho U^2 h, p 1.02 / 0.98, 0.84 / 0.88, 0.46 / 0.46
at 0, h, 2h. At 10 across the wall particles carry the pressure half a spacing (0.05 h)
behind the wall, and the corner's peak is spread over re_n = 0.21 h, so we ask for an RMS
error <= 0.10, the force within 15 % and p within 0.2 / 0.1 / 0.1 at 0, h, 2h. A pressure
off by a factor (e.g. rho) or a wall that carries none fails every one of these.

Convergence (`wall_slip` and `shifting` 0.01): RMS error 0.063 -> 0.042 from 10 to 20 across
(order 0.58; with cg_rtol 0.9e-6 0.070 -> 0.042, 0.75; 40 across 0.034). We ask that it falls
with an observed order >= 0.3 and that the jet's core stays whole (< 5 % flagged free surface;
measured 0.9 %). Without shifting, the jet at 20 across tears (46 % of its core flagged, force
1.58; solvers/mps/README.md).
"""

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "cases" / "dam_break"))
import corner_flow  # noqa: E402


def test_wall_pressure_of_a_turning_layer_is_the_potential_flow_one():
    r = corner_flow.run(10, {"wall_slip": True})
    assert r["rms"] <= 0.10, r["rms"]
    assert abs(r["force"] - 1.0) <= 0.15, r["force"]
    for got, want, tol in zip(r["p_at"][:3], r["exact_at"][:3], (0.2, 0.1, 0.1), strict=True):
        assert abs(got - want) <= tol, (r["p_at"], r["exact_at"])


def test_corner_flow_converges_with_shifting():
    s = {"wall_slip": True, "shifting": 0.01}
    r1, r2 = corner_flow.run(10, s), corner_flow.run(20, s)
    assert r2["rms"] < r1["rms"]
    order = math.log(r1["rms"] / r2["rms"]) / math.log(r1["dp"] / r2["dp"])
    assert order >= 0.3, order
    assert r2["jet_flagged"] < 0.05, r2["jet_flagged"]
    assert np.isfinite(r2["p"]).all()
