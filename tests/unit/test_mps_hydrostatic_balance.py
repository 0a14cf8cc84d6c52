"""Discrete hydrostatic balance of the MPS pressure gradient (still water).

The exact hydrostatic pressure p = rho g (z_top - z), set by hand on fluid, wall and dummy
particles, must give ``-(1/rho) <grad p> = +g`` on every fluid particle that has a full
neighbourhood of fluid/wall/dummy particles, for the sum over ``p_j - p_hat_i`` (plain) and
over ``p_j - p_i`` (the corrected gradient's sum before its moment matrix), since the two
differ by a term times ``sum_j e_ij`` (zero on a full square lattice). The only truncated
neighbourhood is the top row: with p = 0 there (the Dirichlet row) it sees the lower half of
the lattice only and gets exactly half the support (measured: residual 0.500 g on the top row
for both; the second row, missing the particle 2 dp above it, keeps 0.76 % of g (plain) and
1.53 % (p_j - p_i)). A residual anywhere else is a
spurious force; with wall particles only (no dummies) the plain form leaves 3.4 % of g on the
bottom rows (dp = 20 mm), which is what this test would catch if the dummies lost their
pressure.
"""

import numpy as np
import pytest

from cosim.config import build_settings
from solvers.mps import MPSSolver, Settings
from solvers.mps import _kernels as K


def _tank(dp=0.02):
    s = build_settings(Settings, {"dp": dp, "tank": {"length": 0.3, "depth": 0.3,
                                                    "wall_height": 0.1}})
    m = MPSSolver(s)
    m.initialize(0.0)
    return m, s


def _residual(m, s, form, maxkind):
    dp = s.dp
    ztop = m.pos[m.kind == K.FLUID, 1].max()          # Dirichlet row: p = 0 there
    p = np.maximum(s.rho * s.g * (ztop - m.pos[:, 1]), 0.0)
    phat = K.neighbourhood_minimum(m.pos, p, m.kind, *m._nl, m.re_n) if form == "plain" else p
    g = K.pressure_gradient(m.pos, p, phat, m.kind, *m._nl, m.re_n, m.grad_coef, maxkind)
    fl = m.kind == K.FLUID
    acc = -g[fl] / s.rho
    acc[:, 1] -= s.g                                   # net acceleration incl. gravity
    top = m.pos[fl, 1] > ztop - 0.5 * dp
    second = (m.pos[fl, 1] > ztop - 1.5 * dp) & ~top
    return np.hypot(acc[:, 0], acc[:, 1]) / s.g, top, second


@pytest.mark.parametrize("form", ["plain", "pair"])
def test_exact_hydrostatic_pressure_is_in_balance_below_the_top_row(form):
    m, s = _tank()
    r, top, second = _residual(m, s, form, K.DUMMY)
    assert r[~top & ~second].max() < 1e-9   # walls and bottom corners included
    # second row: the particle 2 dp above it is missing (w = 0.05); measured 0.76 % of g
    # (plain), 1.53 % (p_j - p_i)
    assert r[second].max() < (1e-2 if form == "plain" else 2e-2)
    # the top row sees the lower half only: exactly half the support
    assert r[top] == pytest.approx(0.5, abs=1e-9)


def test_plain_gradient_without_dummies_leaves_a_wall_residual():
    m, s = _tank()
    r, top, second = _residual(m, s, "plain", K.WALL)
    assert 0.02 < r[~top & ~second].max() < 0.05     # measured 0.034 g on the bottom rows
