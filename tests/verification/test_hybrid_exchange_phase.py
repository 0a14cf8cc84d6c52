"""Phase and sign of the MPS hybrid's exchange, end to end, on a linear standing wave.

The exchange chain of ``cases/wave_channel/demo_mps.toml`` (the transfers exactly as declared
there, and the case's lower BEM region) is fed the exact matching-row data of a linear standing
wave in the 5 m channel of depth h = 0.5 m,

    phi = (g a / omega) cosh(k (z + h)) / cosh(k h) cos(k x) sin(omega t),
    omega^2 = g k tanh(k h),  k = 7 pi / L  (wavelength 1.43 m, near case (b)'s 1.51 m),

i.e. the pressure p = -rho g z - rho phi_t on z = -d (the kinetic head ke is second order:
zero here; the row held on z = -d, where the case's restoring term only adds the uniform drift
c d t to phi), every coupling step dt of the case over one period. Checked against the exact
values: the potential handed to the BEM (phi = -int (P/rho + g z) dt) and the velocity handed
back to the matching particles (u_z = phi_z on z = -d). A wrong sign of the time integral, of
the static correction, of the BEM's normal or a lag of the exchange fails it (a sign error is
a 200 % error, a lag of one step ~ omega dt = 2.5 %).

Tolerance: the trapezoid integral of a cosine has relative error (omega dt)^2 / 12 = 5e-5; the
BEM's linear elements ~ (k dx)^2 / 10 = 4e-5 relative at dx = 20 mm (test_bem_lower_region);
the low-pass passes this wavelength whole (1.43 m > cutoff), but its cosine projection of the
particles' cell-centred samples and the linear interpolation between the particles and the
nodes (offset by half a spacing) cost ~ (k dx)^2 / 8 = 5e-5; the end columns, where the
continuity corner rule of the BEM makes u_z deviate by a few %, are left out. So 1 % of the
amplitude, measured max 0.1-0.2 %.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from cosim import Interface
from cosim.config import build_settings
from cosim.transfer import make_transfer
from solvers.bem import BEMSolver

DEMO = Path(__file__).resolve().parents[2] / "cases" / "wave_channel" / "demo_mps.toml"
G, A = 9.81, 0.02


def _chain():
    case = tomllib.loads(DEMO.read_text())
    lower = dict(case["solvers"]["lower"])
    lower.pop("type")
    up2lo, lo2up = case["exchange"]
    assert up2lo["source"] == "upper.matching" and lo2up["source"] == "lower.matching"
    ops_up = [make_transfer(t, f"t{i}") for i, t in enumerate(up2lo["transfers"])]
    ops_lo = [make_transfer(t, f"t{i}") for i, t in enumerate(lo2up["transfers"])]
    bem = BEMSolver(build_settings(BEMSolver.Settings, lower), "lower")
    return case, bem, ops_up, ops_lo


def test_standing_wave_through_the_demo_exchange():
    case, bem, ops_up, ops_lo = _chain()
    dp = case["solvers"]["upper"]["dp"]
    L, h, d = bem.settings.length, bem.settings.depth, bem.settings.matching_depth
    dt = case["case"]["dt"]
    # the case's restoring term c (z + d) enters as (g + c) z: on the line z = -d a uniform
    # drift c d t of phi, which the BEM ignores (a constant phi has no flux)
    combine = next(t for t in case["exchange"][0]["transfers"] if t["type"] == "combine")
    c = combine["terms"]["z"] - G
    bem.initialize(0.0)
    k = 7 * np.pi / L
    om = np.sqrt(G * k * np.tanh(k * h))
    # the matching particles: cell-centred on z = -d like the MPS row
    xp = (np.arange(int(round(L / dp))) + 0.5) * dp
    pts = np.column_stack([xp, np.full(xp.size, -d)])
    nrm = np.tile([0.0, -1.0], (xp.size, 1))
    depth_fac = np.cosh(k * (h - d)) / np.cosh(k * h)
    uz_fac = np.sinh(k * (h - d)) / np.cosh(k * h)
    n_steps = int(round(2 * np.pi / om / dt))
    err_phi = err_uz = 0.0
    phi_amp = G * A / om * depth_fac
    uz_amp = G * A * k / om * uz_fac
    inner = (xp > 0.1) & (xp < L - 0.1)
    for n in range(n_steps + 1):
        t = n * dt
        p = 1000.0 * (G * d + G * A * depth_fac * np.cos(k * xp) * (-np.cos(om * t)))
        # p = -rho g z - rho phi_t on z = -d (phi_t = g a depth_fac cos kx cos wt)
        # ke = |u|^2/2 is second order in a: zero for the linear wave
        data = Interface(pts, nrm, {"p": p, "z": pts[:, 1].copy(), "x": xp.copy(),
                                    "ke": np.zeros(xp.size)}, time=t)
        target = bem.get_interface("matching")
        for op in ops_up:
            data = op.apply(data, target, t)
        xb = target.points[:, 0]
        phi_ex = phi_amp * np.cos(k * xb) * np.sin(om * t) + c * d * t
        err_phi = max(err_phi, float(np.abs(data["phi"] - phi_ex).max()) / phi_amp)
        bem.set_interface("matching", data)
        bem.advance(dt)
        back = bem.get_interface("matching")
        mine = Interface(pts, nrm, {}, time=t)
        for op in ops_lo:
            back = op.apply(back, mine, t)
        uz_ex = uz_amp * np.cos(k * xp) * np.sin(om * t)
        err_uz = max(err_uz, float(np.abs(back["u_z"] - uz_ex)[inner].max()) / uz_amp)
    assert err_phi < 0.01, f"phi on z = -d: max error {100 * err_phi:.2f} % of the amplitude"
    assert err_uz < 0.01, f"u_z to the particles: max error {100 * err_uz:.2f} % of the amplitude"
