"""fnbem against linear theory: sloshing frequency with its convergence order, conservation,
interior potential, and the 'matching' bottom driven by the full-depth solution."""

import math

import numpy as np
import pytest

from cosim.config import build_settings
from cosim.waves import sloshing_frequency
from solvers.fnbem import FNBEMSolver, Settings
from solvers.fnbem.validate import convergence_order, sloshing


@pytest.mark.parametrize("mode", [1, 2])
def test_sloshing_period_converges_to_linear_theory(mode):
    """ka = 0.01 (the nonlinear period shift is ~(ka)^2 ~ 1e-4, below what is asserted).
    Measured at 20/40/80 free-surface elements: mode 1 -6.8e-4/-1.4e-4/-3.4e-5 (order 2.2),
    mode 2 -3.1e-3/-8.2e-4/-3.1e-4 (order 1.7)."""
    sizes = np.array([20, 40, 80])
    errs = np.array([sloshing(mode, int(n), periods=3)["period_error"] for n in sizes])
    assert abs(errs[-1]) < 1e-3
    assert convergence_order(1.0 / sizes, errs) > 1.5, errs


def test_standing_wave_conserves_volume_and_energy():
    """10 periods, ka = 0.01, 40 elements, T/60 steps. Volume: the flux error of linear
    elements (O(h^2)); energy: RK4 (O(dt^4)). Bounds 2e-5 a L and 1e-4 at this coarse
    resolution: measured 1.1e-5 a L and 1.6e-5."""
    r = sloshing(1, 40, ka=0.01, periods=10, steps_per_period=60)
    assert r["volume_drift"] < 2e-5
    assert r["energy_drift"] < 1e-4


def test_interior_potential_on_the_line_matches_linear_standing_wave():
    """phi(x, -d, t) = -(a g / w) cosh k(h-d) / cosh kh cos kx sin wt at t = T/4, ka = 0.01:
    measured 1.3e-3 (phi) and 2.8e-3 (u_z) of the amplitude at 40 elements, bound 5e-3
    (discretisation ~(k dx)^2 ~ 6e-3 at most, nonlinear part ~ka/10)."""
    L, h, d = 1.0, 0.5, 0.15
    k = math.pi / L
    a = 0.01 / k
    w = sloshing_frequency(1, L, h)
    T = 2 * math.pi / w
    xs = np.array([0.1, 0.3, 0.7, 0.9])
    s = build_settings(Settings, {
        "length": L, "depth": h, "mesh": {"free_surface": 40, "bottom": 20, "walls": 10},
        "initial": {"kind": "standing", "mode": 1, "amplitude": a},
        "output": {"line_x": list(xs), "line_depth": d}})
    sv = FNBEMSolver(s)
    sv.initialize(0.0)
    for _ in range(10):
        sv.advance(T / 40)
    se = sv.series()
    amp = a * 9.81 / w * math.cosh(k * (h - d)) / math.cosh(k * h)
    exact_phi = -amp * np.cos(k * xs) * math.sin(w * sv.time)
    exact_uz = -amp * k * math.tanh(k * (h - d)) * np.cos(k * xs) * math.sin(w * sv.time)
    assert np.max(np.abs(se["line_phi"] - exact_phi)) < 5e-3 * amp
    assert np.max(np.abs(se["line_u_z"] - exact_uz)) < 5e-3 * amp * k


@pytest.mark.parametrize("in_time", ["hold", "linear"])
def test_matching_bottom_reproduces_the_full_depth_tank(in_time):
    """Upper region z > -d with u_z on z = -d taken from a full-depth run at each step
    (one-way): its free surface follows the full-depth one. Differences come from the
    mid-step u_z being a predictor and from the two meshes; measured 3.8e-4 a over 1/2 period
    at T/80 steps, bound 2e-3 a (a sign or scaling error in the interface gives O(a))."""
    L, h, d, nf = 1.0, 0.5, 0.15, 40
    k = math.pi / L
    a = 0.01 / k
    T = 2 * math.pi / sloshing_frequency(1, L, h)
    init = {"kind": "standing", "mode": 1, "amplitude": a}
    full = FNBEMSolver(build_settings(Settings, {
        "length": L, "depth": h, "mesh": {"free_surface": nf, "bottom": 20, "walls": 12},
        "initial": init}))
    up = FNBEMSolver(build_settings(Settings, {
        "length": L, "depth": h, "bottom": "matching", "matching_depth": d,
        "matching_in_time": in_time,
        "mesh": {"free_surface": nf, "bottom": 40, "walls": 6}, "initial": init}))
    full.initialize(0.0)
    up.initialize(0.0)
    xb = up.get_interface("matching").points[:, 0]
    xin = np.clip(xb, 1e-3, L - 1e-3)
    dt = T / 80
    for _ in range(40):
        # 'hold': u_z over the step from a predictor, the average of now and after the
        # full-depth step; 'linear': the end-of-step value (interpolated inside the solver)
        uz0 = full.line_values(xin, d)[2]
        full.advance(dt)
        uz1 = full.line_values(xin, d)[2]
        itf = up.get_interface("matching")
        uz = 0.5 * (uz0 + uz1) if in_time == "hold" else uz1
        up.set_interface("matching", itf.replace(fields={"u_z": uz}))
        up.advance(dt)
    assert np.max(np.abs(up.z - full.z)) < 2e-3 * a
