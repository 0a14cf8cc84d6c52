"""Matching boundary of the hybrid MPS–BEM: the pressure handed to the lower region.

The seed paper (Sueyoshi, Kihara & Kashiwagi 2007, eq. 13) takes the velocity potential on the
matching line from the time integral of the matching particles' dynamic pressure head
``q = P/rho + g z``. The PPE pressure of the matching (wall) particles themselves is a poor
estimate of it: a wall particle has fluid only on one side, so its PPE row makes its pressure a
one-sided weighted mean of its fluid neighbours' pressures, and when its column is raised the
weights of the (lower-pressure) particles above grow, and the pressure can drop by more than
the hydrostatic ``rho g dz`` (one measurement: -0.13 m^2/s^2 in q for a rise of 0.2 dp at
dp = 20 mm, against the ideal 0; repeats are dominated by the MPS region's still-water
noise). Such an anti-restoring response closes an exponential loop with the
Dirichlet-to-Neumann map of the lower region.

``pressure = "fluid"`` (the default) instead gives each matching particle the kernel-weighted
mean of the dynamic head of the fluid particles within ``radius`` of it,

    q_i = sum_j w_ij (p_j / rho + g z_j) / sum_j w_ij,   w_ij = radius / r_ij - 1,

i.e. the fluid pressure extrapolated hydrostatically down to the particle, and reports
``P_i = rho (q_i - g z_i)`` so that the coupling's ``P/rho + g z`` gives back ``q_i``. The
dynamic part of the vertical pressure gradient over the ~1.5 dp between the fluid and the row
is neglected (relative error ~ k dp for a wave of wavenumber k).

``pressure = "fit"`` fits, per matching particle, the plane ``q = a + b (x_j - x_i) + c (z_j -
z_i)`` to the same neighbours by weighted least squares and reports ``a``, the dynamic head
extrapolated linearly to the particle's own height: exact for any field linear in x and z, so
the vertical decay of the wave's dynamic pressure over the ~1.5-2.5 dp between the row and its
fluid neighbours (cosh k (z + h): +10 % at 2.5 dp above the row for the 1.51 m wave of case
(b) at dp = 20 mm) does not bias q; falls back to the weighted mean where the fit is
ill-conditioned (fewer than three neighbours or all at one height).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial import cKDTree

from cosim.config import param, settings_class


@settings_class
class MatchingSettings:
    """What the matching row reports as its pressure ``p`` (only with tank.bottom = 'matching')."""

    pressure: Literal["fluid", "fit", "wall"] = param(
        "fluid", doc="'fluid': kernel-weighted mean of P/rho + g z of the fluid near each "
        "matching particle; 'fit': a weighted least-squares plane of it, evaluated there; "
        "'wall': the matching particles' own PPE pressure")
    radius: float = param(3.1, doc="radius of the fluid average, in dp", gt=1, le=6)
    head_slope: Literal["acceleration", "none"] = param(
        "acceleration", doc="'acceleration': each fluid particle's head carried down to the "
        "row with dq/dz = -a, a the row's vertical acceleration; 'none': as it is (only with "
        "pressure = 'fluid')")
    head_level: Literal["row", "line"] = param(
        "row", doc="where the head is reported: 'row' at each matching particle's current "
        "height -depth + zeta; 'line' on the fixed line z = -depth (q + a zeta), where the "
        "lower region's phi lives")
    row_velocity: Literal["hold", "ramp", "extrapolate"] = param(
        "hold", doc="the row's velocity over a coupling step: 'hold' the u_z handed to it "
        "(an impulse at the step's start); 'ramp' linear from the previous value (one step "
        "late); 'extrapolate' linear with the slope of the last two values")
    near_row_density: float = param(
        1.0, doc="factor on the mixed source's density term on the PPE rows whose number "
        "density counts the matching row or its dummies (their rigid columns do not share "
        "the fluid's strain); 1: as everywhere else", ge=0, le=1)
    near_row_shifting: bool = param(
        False, doc="particle shifting also on the fluid whose number density counts the "
        "matching row or its dummies (the rows near_row_density scales); false: no shift "
        "there")
    sample: Literal["mean", "end"] = param(
        "mean", doc="'mean': p and ke averaged over the sub-steps of each coupling step (the "
        "added-mass impulse of the first sub-step included); 'end': their values after the "
        "last sub-step")


@dataclass
class _Pairs:
    row: np.ndarray
    col: np.ndarray
    data: np.ndarray


def fluid_head(points: np.ndarray, fluid_pos: np.ndarray, fluid_p: np.ndarray, rho: float,
               g: float, radius: float, fallback: np.ndarray, fit: bool = False,
               slope: np.ndarray | None = None,
               pairs: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Kernel-weighted mean ``q_i`` of ``p_j/rho + g z_j`` over the fluid particles j within
    ``radius`` of each point i (weight ``radius/r - 1``); ``fallback[i]`` where none is near.

    Parameters
    ----------
    points : (n, 2) matching particle positions, m.
    fluid_pos : (m, 2), fluid_p : (m,) fluid positions (m) and pressures (Pa).
    fallback : (n,) value of q where no fluid particle lies within the radius.
    fit : evaluate the weighted least-squares plane q = a + b dx + c dz at the point (``a``)
        instead of the weighted mean (where the 3x3 normal equations are well conditioned).
    slope : (n,) a known vertical gradient dq/dz at each point, or (n, 2) a known gradient
        (dq/dx, dq/dz): the mean is then of ``q_j - slope_i . (r_j - r_i)`` (the head carried
        to the point along it); not with ``fit``.
    pairs : (point index, fluid index) candidate pairs, a superset of those within ``radius``
        (e.g. from the solver's Verlet list) instead of a k-d tree search.
    """
    n = points.shape[0]
    if fluid_pos.shape[0] == 0 or n == 0:
        return np.array(fallback, dtype=float)
    q = fluid_p / rho + g * fluid_pos[:, 1]
    if pairs is None:
        dist = cKDTree(points).sparse_distance_matrix(cKDTree(fluid_pos), radius,
                                                      output_type="coo_matrix")
    else:
        pi, fj = pairs
        rr = np.hypot(*(fluid_pos[fj] - points[pi]).T)
        near = (rr < radius) & (rr > 0)
        dist = _Pairs(pi[near], fj[near], rr[near])
    r = np.maximum(dist.data, 1e-12 * radius)
    w = radius / r - 1.0
    qj = q[dist.col]
    if slope is not None and not fit:
        slope = np.asarray(slope)
        sz = slope[:, 1] if slope.ndim == 2 else slope
        qj = qj - sz[dist.row] * (fluid_pos[dist.col, 1] - points[dist.row, 1])
        if slope.ndim == 2:
            qj = qj - slope[dist.row, 0] * (fluid_pos[dist.col, 0] - points[dist.row, 0])
    num = np.bincount(dist.row, weights=w * qj, minlength=n)
    den = np.bincount(dist.row, weights=w, minlength=n)
    out = np.array(fallback, dtype=float)
    ok = den > 0
    out[ok] = num[ok] / den[ok]
    if not fit:
        return out
    # weighted normal equations of the plane, per point: M (a, b, c) = r
    dx = fluid_pos[dist.col, 0] - points[dist.row, 0]
    dz = fluid_pos[dist.col, 1] - points[dist.row, 1]
    basis = (np.ones_like(dx), dx, dz)
    M = np.zeros((n, 3, 3))
    r = np.zeros((n, 3))
    for a in range(3):
        r[:, a] = np.bincount(dist.row, weights=w * basis[a] * q[dist.col], minlength=n)
        for b in range(a, 3):
            M[:, a, b] = M[:, b, a] = np.bincount(dist.row, weights=w * basis[a] * basis[b],
                                                  minlength=n)
    good = ok & (np.linalg.cond(np.where(ok[:, None, None], M, np.eye(3))) < 1e8)
    if np.any(good):
        out[good] = np.linalg.solve(M[good], r[good][..., None])[:, 0, 0]
    return out
