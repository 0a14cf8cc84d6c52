"""Water hammer: the weakly compressible PPE (``sound_speed``) bounds an impact by rho c_s U.

Exact solution (1D acoustics): fluid moving at U onto a rigid wall is stopped by a compression
wave running back at c_s, behind which p = rho c_s U, until a relief wave from a free surface
arrives. Set-up: a block 0.2 m long, 0.1 m deep, dp = 10 mm, no gravity, moving at U = 0.5 m/s
onto the right wall of the tank; c_s = 10 m/s (rho c_s U = 5 kPa); probe on the wall at
mid-depth, peak over the first 4.5 ms (the relief wave from the free surface 5 cm above reaches
it after 5 ms, the one from the block's rear end after 40 ms).

Measured: peak 1.034, 1.033, 1.030 rho c_s U at dt = 2e-4, 1e-4, 5e-5 s (c_s dt =
0.2, 0.1, 0.05 dp; the pressure rises over about 4 ms, spread by the implicit step and the
kernel). We ask for [0.9, 1.15] rho c_s U (the 2D block and the wall row's own pressure in the
probe allow a few per cent above the 1D value) and a peak that does not grow as dt is halved
(within 10 %). Without the sound speed (the incompressible PPE) the wall pressure of the first
sub-step grows as the step shrinks: 122, 203, 265 kPa (24, 41, 53 rho c_s U) at dt = 2e-4,
1e-4, 5e-5 s — the Buchner impact spikes (solvers/mps/README.md); we ask for > 10 rho c_s U
and a growth by > 1.3 from 2e-4 to 1e-4 s. The test fails if the p^n term is dropped (the
pressure is then rho c_s^2 dt div u each step: 0.2 rho c_s U) or if the density term keeps its
full weight (it then adds gamma rho c_s^2 rel to the carried pressure every sub-step: 1.6
rho c_s U at dt = 2e-4 s).
"""

import numpy as np

from cosim.config import build_settings
from solvers.mps import FLUID, MPSSolver, Settings

RHO, U, C = 1000.0, 0.5, 10.0


def _wall_pressure(sound_speed: float, dt: float, t_end: float) -> np.ndarray:
    s = build_settings(Settings, {
        "dp": 0.01, "g": 0.0, "nu": 0.0, "sound_speed": sound_speed,
        "tank": {"length": 0.3, "depth": 0.1, "water_x0": 0.1, "wall_height": 0.05}})
    m = MPSSolver(s)
    m.initialize(0.0)
    m.vel[m.kind == FLUID, 0] = U
    out = []
    for _ in range(int(round(t_end / dt))):
        m.advance(dt)
        out.append(m.probe_pressure(0.3, -0.05))
    return np.array(out)


def test_impact_pressure_is_the_water_hammer_pressure():
    peaks = [_wall_pressure(C, dt, 4.5e-3).max() / (RHO * C * U) for dt in (2e-4, 1e-4)]
    for pk in peaks:
        assert 0.9 <= pk <= 1.15, f"peak {pk:.3f} rho c U"
    assert abs(peaks[1] / peaks[0] - 1.0) < 0.10


def test_incompressible_impact_grows_with_the_inverse_time_step():
    p1 = _wall_pressure(0.0, 2e-4, 2e-4)[0]
    p2 = _wall_pressure(0.0, 1e-4, 1e-4)[0]
    assert p1 > 10 * RHO * C * U
    assert p2 > 1.3 * p1
