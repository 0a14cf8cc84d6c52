"""Hybrid MPS–BEM in still water: the exchange must not pump energy into the matching row.

Coarse (dp = 20 mm), 1 m long channel cut from ``cases/wave_channel/demo_mps.toml`` (wavemaker and
damping off), 2 s coupled. The explicit phi -> u_z exchange of the seed paper has, per
wavelength lambda, the loop gain G = tanh(k d) tanh(k (h - d)) (k = 2 pi / lambda) for an ideal
upper region; G -> 1 for short waves, and the MPS region's response exceeds the ideal one by
2.5-5.6x at 4-8 dp, so components shorter than about 1 m at this dp are filtered out of the
exchange (the ``lowpass`` transfer; cases/wave_channel/README.md, "The hybrid"). With the
demo's exchange (restoring term c = 1 m/s^2 and the kinetic head in q, tapered filter 0.8 m /
0.4 m, the head averaged over the coupling step and carried down with the row's acceleration,
matching.near_row_density = 0): max |u_z| 0.027 m/s, row 0.48 dp, surface 0.86 dp at 2 s.
With a 10 dp sharp cutoff instead (the negative control) the exchange pumps: 0.054 / 0.115 /
0.172 / 0.264 m/s at 2 / 3 / 4 / 6 s, so the negative control runs to 4 s.

The figures are noise-driven and shift with any change of the MPS numerics, so the bounds
are: u_z below 0.12 m/s and less than half the 10 dp-cutoff run's (or that run stops); the
row within 5 dp of its line (the layer is 7.5 dp deep); the surface within 2 dp. The row keeps
wandering over longer runs (0.078 m at 6 s).
"""

import tomllib
from pathlib import Path

import numpy as np

from cosim.case import case_from_dict
from cosim.errors import SolverDiverged

DEMO = Path(__file__).resolve().parents[2] / "cases" / "wave_channel" / "demo_mps.toml"


def run_still(cutoff: float | None, t_end: float = 2.0):
    """Still water in the 1 m channel; ``cutoff`` None: the demo's filters as they are, else
    a sharp cutoff of that wavelength."""
    data = tomllib.loads(DEMO.read_text())
    up, lo = data["solvers"]["upper"], data["solvers"]["lower"]
    up["tank"]["length"] = lo["length"] = 1.0
    up["wavemaker"]["kind"] = "none"
    up["damping"] = {"x_start": 0.0, "x_end": 0.0}
    up["gauges"] = [0.5]
    for ex in data["exchange"]:
        for t in ex["transfers"]:
            if t["type"] == "lowpass" and cutoff is not None:
                t["cutoff"] = cutoff
                t.pop("stop", None)
    case = case_from_dict(data, "still water")
    cpl = case.build()
    cpl.initialize(0.0)
    mps = cpl.solvers["upper"]
    eta0 = mps.surface_elevation(0.5)
    dt = case.case.dt
    uz_max = dz_max = eta_max = 0.0
    for _ in range(int(round(t_end / dt))):
        cpl.advance(dt)
        uz_max = max(uz_max, float(np.abs(cpl.exchanges[1].last["u_z"]).max()))
        dz_max = max(dz_max, float(np.abs(mps.match_dz).max()))
        eta_max = max(eta_max, abs(mps.surface_elevation(0.5) - eta0))
    return uz_max, dz_max, eta_max, mps.settings.dp


def test_still_water_stays_at_the_mps_noise_level_with_the_demo_filter():
    uz, dz, eta, dp = run_still(cutoff=None)
    assert uz < 0.12, f"matching row velocity {uz:.3f} m/s"
    assert dz < 5.0 * dp, f"matching row moved {dz / dp:.2f} dp"
    assert eta < 2.0 * dp, f"surface at x = 0.5 m moved {eta / dp:.2f} dp"
    # negative control: the filter is what keeps it there
    try:
        uz_short, _, _, _ = run_still(cutoff=0.2, t_end=4.0)
    except SolverDiverged:
        return
    assert uz_short > 2.0 * uz, f"10 dp cutoff: {uz_short:.3f} m/s vs {uz:.3f} m/s"
