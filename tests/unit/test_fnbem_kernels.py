"""fnbem: compiled kernel against its numpy twin; the mixed system against the shared
MixedBVP; the surface velocity of a known harmonic field converges at second order."""

import numpy as np
import pytest

from cosim.config import build_settings
from solvers.bem.kernel import MixedBVP, influence_matrices
from solvers.fnbem import Settings
from solvers.fnbem._kernels import mixed_system, mixed_system_inplace
from solvers.fnbem.bvp import LinearSolver, solve, surface_velocity, system
from solvers.fnbem.geometry import Tank


def plunger_boundary(n=30):
    tk = Tank(build_settings(Settings, {"length": 2.0, "depth": 0.5, "wavemaker": {
        "kind": "plunger", "amplitude": 0.02, "width": 0.2, "draft": 0.08},
        "mesh": {"free_surface": n, "bottom": n // 2, "walls": n // 3, "body": 6}}))
    x = np.linspace(0.2, 2.0, n + 1)
    z = 0.02 * np.cos(2 * x)
    return tk.boundary(0.3, x, z)


def test_mixed_system_kernel_matches_numpy_twin_and_shared_mixed_bvp():
    b = plunger_boundary()
    G, H = influence_matrices(b.nodes, b.elements)
    rng = np.random.default_rng(1)
    phi_d, q_n = rng.normal(size=len(b.nodes)), rng.normal(size=len(b.nodes))
    A1, r1 = mixed_system(G, H, b.dirichlet, phi_d, q_n, b.pairs)
    A2, r2 = system(b, G, H, phi_d, q_n)
    assert np.array_equal(A1, A2)
    assert np.allclose(r1, r2, rtol=1e-13, atol=1e-13)
    H3 = H.copy()
    r3 = mixed_system_inplace(G, H3, b.dirichlet, phi_d, q_n, b.pairs)
    assert np.array_equal(H3, A1) and np.array_equal(r3, r1)
    shared = MixedBVP(b.nodes, b.elements, b.dirichlet, G=G, H=H)
    assert np.array_equal(A1, shared.A)
    phi, q = shared.solve(phi_d, q_n)
    assert np.allclose(np.linalg.solve(A1, r1), np.where(b.dirichlet, q, phi), rtol=1e-10,
                       atol=1e-10)


@pytest.mark.parametrize("mode", ["direct", "reuse"])
def test_surface_velocity_of_harmonic_field(mode):
    """phi = cosh k(z+h) cos kx (+ x^2 - z^2) on a tank with a wavy surface: the velocity of
    the free-surface nodes converges like h^2 away from the corners, more slowly at them."""
    k, h = 2.0, 0.5

    def field(x, z):
        phi = np.cosh(k * (z + h)) * np.cos(k * x) + 0.3 * (x * x - z * z)
        u = -k * np.cosh(k * (z + h)) * np.sin(k * x) + 0.6 * x
        w = k * np.sinh(k * (z + h)) * np.cos(k * x) - 0.6 * z
        return phi, u, w

    errs, ns = [], np.array([20, 40, 80])
    for n in ns:
        tk = Tank(build_settings(Settings, {"length": 2.0, "depth": h, "mesh": {
            "free_surface": int(n), "bottom": int(n), "walls": int(n) // 2}}))
        x = np.linspace(0, 2.0, n + 1)
        z = 0.03 * np.cos(1.7 * x)
        b = tk.boundary(0.0, x, z)
        phi_ex, u_ex, w_ex = field(b.nodes[:, 0], b.nodes[:, 1])
        # exact Neumann data from each side's normal
        qn = np.zeros(len(b.nodes))
        for seg in b.segments:
            i = seg.index
            qn[i] = u_ex[i] * seg.normal[0] + w_ex[i] * seg.normal[1]
        lin = LinearSolver(mode)
        phi, q, _, _ = solve(b, phi_ex, qn, lin, fresh=True)
        if mode == "reuse":  # second solve on the same matrix by refinement
            phi, q, _, _ = solve(b, phi_ex, qn, lin, fresh=False)
        vel = surface_velocity(b, phi, q)
        fs = b.fs.index[::-1]
        err = np.hypot(vel[0] - u_ex[fs], vel[1] - w_ex[fs]) / np.max(np.hypot(u_ex, w_ex))
        errs.append((np.max(err[3:-3]), max(err[0], err[-1])))
    errs = np.array(errs)
    inner = -np.polyfit(np.log(ns), np.log(errs[:, 0]), 1)[0]
    assert errs[-1, 0] < 1e-3
    assert inner > 1.8, (errs, inner)
    # The wall-corner nodes take grad phi from the two fluxes of the double node; the
    # surface-side flux at a Dirichlet-Neumann corner does not converge with linear elements
    # (docs/references.md, Linear BEM), so their error stays near 1e-3 of the largest
    # velocity (measured 6.8e-4, 1.2e-3, 9.1e-4 at 20, 40, 80 elements). Extrapolating along
    # the wall from the surface nodes converges (h^1.5) but makes sloshing runs unstable.
    assert np.all(errs[:, 1] < 2e-3), errs
