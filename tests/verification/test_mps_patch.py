"""The MPS particle patch (matching sides and bottom) driven by an exact linear standing wave.

Mode 1 of a tank L = 1 m, h = 0.5 m (T = 1.182 s), a = 10 mm (ka = 0.031); the patch is the
window [0.2, 0.8] m x [-0.25 m, surface] at dp = 20 mm (29 fluid columns, 12 rows), started
at the wave's flat phase with the exact velocity, its matching particles moved with the
exact velocity at their rest positions, 3 periods (``cosim_validation/mps_patch.py``).
Measured (``python -m cosim_validation.mps_patch --amplitude 0.01``):

* free surface against the exact eta, RMS over the columns and the run: 15.7 % of a
  (amplitude ratio 0.77, phase -1 deg; the columns next to the sides 27-29 %, the middle
  6-10 %). The same wave in the MPS over the whole tank at this dp, on the same columns:
  37 % (ratio 0.66, +27 deg); the patch without its sides' horizontal velocity (negative
  control, ``--no-side-flow``): 68 % (ratio 0.39, +84 deg). At dp = 10 mm the patch gives
  14.2 % (ratio 0.97, -2 deg). Bound: 25 % and a ratio in [0.65, 1.1], phase within 12 deg.
* head q = P/rho + g z reported at the wet matching points against the exact -phi_t at
  them, fitted at omega per point and projected on the exact profile: ratio 1.09, -8 deg
  (right side 1.09, left 1.13); control 0.38, +63 deg. Bounds as the row's test
  (test_hybrid_mps_layer.py): [0.85, 1.3] and 20 deg, the sides' ratios alike.
* the water in the patch (sum over the columns of dp (surface + d - dp/2)) within 0.33 %
  of its start; the exact flux through the sides is zero at every instant (mode 1 is odd
  about the window's middle). Bound 0.5 %.

At a = 5 mm (the MPS's surface noise, ~1 mm at this dp, is then twice as large a part of a)
the same run gives 19.6 % of a, ratio 0.83 / +8 deg, head 1.21 / +1 deg, water 0.17 %.

Still water (``--still``), the patch against the same tank with wall sides, 10 s at
dt_max = 2 ms: the RMS fluid speed stays at 1-2.5 mm/s in both (at the default 1 ms both
grow alike, to 45 and 51 mm/s by 10 s: the default's still-water limit,
solvers/mps/README.md). About 10 s of CPU for the wave and 13 s for each still run.
"""

import numpy as np
import pytest

from cosim_validation import mps_patch


@pytest.fixture(scope="module")
def wave():
    r = mps_patch.run(0.02, a=0.01, periods=3.0, verbose=False)
    return mps_patch.report(r)



@pytest.mark.xdist_group("mps_patch_wave")
def test_patch_surface_follows_the_exact_wave(wave):
    assert wave["eta_rms"] < 25.0, f"surface RMS error {wave['eta_rms']:.1f} % of a"
    amp, ph = wave["eta_ratio"]
    assert 0.65 < amp < 1.1 and abs(ph) < 12.0, f"surface {amp:.3f}, {ph:+.1f} deg"


@pytest.mark.xdist_group("mps_patch_wave")
def test_patch_head_is_the_exact_one_within_the_rows_bounds(wave):
    amp, ph = wave["q"]
    assert 0.85 < amp < 1.3 and abs(ph) < 20.0, f"head {amp:.3f}, {ph:+.1f} deg"
    for side in ("q_left", "q_right"):
        assert 0.85 < wave[side][0] < 1.3, f"{side}: {wave[side][0]:.3f}"


@pytest.mark.xdist_group("mps_patch_wave")
def test_patch_keeps_its_water(wave):
    assert wave["volume"] < 0.5, f"water changed by up to {wave['volume']:.2f} %"


def _still_speed(sides: str) -> np.ndarray:
    r = mps_patch.still(0.02, 10.0, sides, verbose=False, overrides={"dt_max": 0.002})
    return r["t"], r["rms_speed"]


@pytest.mark.slow
@pytest.mark.xdist_group("mps_patch_still")
def test_still_patch_does_not_grow_motion_beyond_the_wall_tank():
    """RMS fluid speed over 10 s at dt_max = 2 ms: the patch's largest after 5 s below 1.5
    times its largest over the first 2 s and below 1.5 times the largest after 5 s of the
    same tank with wall sides (measured: 2.07 mm/s after 5 s, 2.52 at the start-up, 0.17 s;
    wall sides 2.18 and 2.48)."""
    t, v = _still_speed("matching")
    tw, vw = _still_speed("wall")
    late, early = v[t > 5.0].max(), v[t <= 2.0].max()
    assert late < 1.5 * early, f"{1e3 * late:.2f} mm/s after 5 s, {1e3 * early:.2f} before 2 s"
    assert late < 1.5 * vw[tw > 5.0].max(), f"{1e3 * late:.2f} against {1e3 * vw.max():.2f}"
    assert v.max() < 5e-3
