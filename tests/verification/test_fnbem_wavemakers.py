"""fnbem wavemakers against linear theory: piston vs Biesel (1951) and dispersion; the plunger
box of the shared channel vs the linear wavelength 1.51 m."""

import numpy as np
import pytest

from solvers.fnbem.validate import piston, plunger


@pytest.mark.parametrize("kh", [1.0, 2.0])
def test_piston_height_and_wavelength(kh):
    """H/lambda = 0.004, 20 nodes per wavelength (coarse; full resolution runs kh = 0.5 too
    in validate.py). Measured: kh = 1: H/H_B = 1.000-1.001, lambda 1.0075; kh = 2: 0.998,
    1.0077. Bounds: 3 % on height, 1 % on wavelength (the 20-node dispersion error is
    ~0.8 %, so the wavelength bound is what the coarse mesh can promise)."""
    r = piston(kh, points_per_wavelength=20)
    assert np.all(np.abs(r["height_ratio"] - 1) < 0.03), r
    assert abs(r["wavelength_ratio"] - 1) < 0.01, r


def test_plunger_wavelength_in_the_shared_channel():
    """T = 1 s, h = 0.5 m, amplitude 30 mm, 100 free-surface elements (15 per wavelength):
    measured -0.24 % against 1.513 m; bound 2 %. The wave height (~6 cm, steepness
    0.04) and the volume (conserved to 2e-4 m^2 of 2.5 m^2) are checked loosely."""
    r = plunger(free_surface=100)
    assert abs(r["error"]) < 0.02, r
    assert 0.04 < r["height"] < 0.08
    assert r["volume_drift"] < 5e-4


@pytest.mark.parametrize("kind, shape", [("piston", "box"), ("plunger", "box"),
                                         ("plunger", "wedge"), ("flap", "box")])
def test_wavemaker_work_equals_energy_gain(kind, shape):
    """Energy balance of a closed tank: E(t) - E(0) = int P dt with the wavemaker power
    P = -int p V.n ds, p = -rho (phi_t + |u|^2/2 + g z) and phi_t from the second
    boundary-value problem (this checks the force and the phi_t problem of each body
    motion). Two periods, 60 elements: measured mismatch 0.23 % of the energy gained
    (piston, plunger box), 2.7 % (wedge, see below) and 0.48 % (flap: it converges with
    the face's elements, 3.1, 1.0, 0.48 % with 6, 12, 24 on it, so it gets 24); bound 1 %.
    At rest: the hydrostatic force rho g h^2/2 on the piston, buoyancy rho g draft W and
    rho g draft^2/2 on the plunger box."""
    from cosim.config import build_settings
    from solvers.fnbem import FNBEMSolver, Settings

    T = 1.0
    a = 0.04 if kind == "flap" else 0.01  # rad for the flap (hinged 0.3 m down)
    sv = FNBEMSolver(build_settings(Settings, {
        "length": 3.0, "depth": 0.5,
        "mesh": {"free_surface": 60, "bottom": 30, "walls": 40 if kind == "flap" else 10,
                 "wall_grading": 3.0, "body": 6},
        "wavemaker": {"kind": kind, "amplitude": a, "period": T, "ramp_periods": 1.0,
                      "hinge_z": -0.3, "shape": shape}}))
    sv.initialize(0.0)
    se = sv.series()
    rest = se["wavemaker_force"]
    if kind == "piston":
        assert rest == pytest.approx([-1000 * 9.81 * 0.5**2 / 2, 0.0], rel=1e-9, abs=1e-9)
    elif kind == "plunger" and shape == "box":
        assert rest == pytest.approx([-1000 * 9.81 * 0.08**2 / 2, 1000 * 9.81 * 0.08 * 0.25],
                                     rel=1e-9)
    e0, work, dt = se["energy"], 0.0, T / 40
    p_old = se["wavemaker_power"]
    mismatch, gain = 0.0, 0.0
    for _ in range(80):
        sv.advance(dt)
        se = sv.series()
        work += 0.5 * (p_old + se["wavemaker_power"]) * dt
        p_old = se["wavemaker_power"]
        gain = max(gain, abs(se["energy"] - e0))
        mismatch = max(mismatch, abs(se["energy"] - e0 - work))
    assert gain > 0.1
    # The wedge (face at 17.7 degrees to the surface) is a known weak point: 2.7 %, 2.4 %,
    # 2.4 % with 12, 24, 48 face elements -- it does not converge, because at the nearly flat
    # surface-face corner (162 degrees) grad phi from the two normal fluxes is ill-conditioned
    # and the corner flux has a ~1e-3 plateau (test_fnbem_kernels). Bound 3 % there.
    bound = 0.03 if shape == "wedge" else 0.01
    assert mismatch < bound * gain, (mismatch, gain)
