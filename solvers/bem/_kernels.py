"""Compiled kernels of the 2D Laplace BEM: closed-form integrals over straight linear elements.

Every function here takes arrays and scalars only (no settings, no I/O) and has a numpy
reference twin in :mod:`solvers.bem._reference`; ``tests/unit/test_bem_kernels.py`` checks that
the two agree.

Discretised equation (direct formulation, collocation at the nodes, linear elements)::

    c(P) phi(P) + sum_e int_e phi dG/dn ds = sum_e int_e G dphi/dn ds,   G = -ln(r) / (2 pi)

with n the outward normal of a counter-clockwise boundary. On an element from A to B (length L,
tangent tau = (B - A)/L, normal n = (tau_z, -tau_x)), for a point P put t = (P - A).tau,
d = (P - A).n, u = s - t, r^2 = u^2 + d^2 and u1 = -t, u2 = L - t. Then (exact, no quadrature)::

    I0 = int ln r ds   = L ln r2 + u1 (ln r2 - ln r1) - L + d J0
    Is = int s ln r ds = (dw ln r2 + w1 (ln r2 - ln r1)) / 2 - dw / 4 + t I0
    J0 = int d / r^2 ds   = atan2(d L, w1 + u1 L)          (0 if d = 0)
    Js = int s d / r^2 ds = d (ln r2 - ln r1) + t J0

with w1 = r1^2 and dw = r2^2 - r1^2 = L (u1 + u2). These are the standard antiderivatives of
ln r and d / r^2 over a straight element (docs/references.md, Linear BEM), rearranged so
that an element at distance R loses only ~eps * R / L, not eps * (R / L)^2, to cancellation.
Shape functions N1 = 1 - s/L, N2 = s/L give::

    g2 = -Is / (2 pi L),  g1 = -I0 / (2 pi) - g2,   h2 = Js / (2 pi L),  h1 = J0 / (2 pi) - h2.

A point on the element's line (|d| <= 1e-12 L, which includes the element's own nodes and
double nodes) gets d = 0 exactly: J0 = Js = 0 and ``u ln|u| -> 0`` at u = 0.
"""

from __future__ import annotations

import math

import numba
import numpy as np

TWO_PI = 2.0 * math.pi
ON_LINE = 1.0e-12
"""|d| / L below which a point counts as lying on the element's line."""


@numba.njit(cache=True)
def element_geometry(nodes, elements):
    """Length, unit tangent and outward unit normal of each straight element.

    Parameters
    ----------
    nodes : (N, 2) float, m.
    elements : (M, 2) int, node indices (A, B) of each element.

    Returns
    -------
    length : (M,) float, m.
    tangent : (M, 2) float, (B - A) / L.
    normal : (M, 2) float, (tau_z, -tau_x): outward for a counter-clockwise boundary.
    """
    m = elements.shape[0]
    length = np.empty(m)
    tangent = np.empty((m, 2))
    normal = np.empty((m, 2))
    for e in range(m):
        a = elements[e, 0]
        b = elements[e, 1]
        dx = nodes[b, 0] - nodes[a, 0]
        dz = nodes[b, 1] - nodes[a, 1]
        L = math.sqrt(dx * dx + dz * dz)
        length[e] = L
        tangent[e, 0] = dx / L
        tangent[e, 1] = dz / L
        normal[e, 0] = dz / L
        normal[e, 1] = -dx / L
    return length, tangent, normal


@numba.njit(cache=True)
def _row(px, pz, nodes, elements, length, tangent, normal, grow, hrow, lnr, w):
    """Accumulate the single- and double-layer coefficients of one collocation point P into
    ``grow`` and ``hrow`` (length N, zeroed by the caller); ``lnr``, ``w`` are work arrays."""
    n = nodes.shape[0]
    for k in range(n):
        dx = nodes[k, 0] - px
        dz = nodes[k, 1] - pz
        wk = dx * dx + dz * dz
        w[k] = wk
        lnr[k] = 0.5 * math.log(wk) if wk > 0.0 else 0.0
    for e in range(elements.shape[0]):
        a = elements[e, 0]
        b = elements[e, 1]
        L = length[e]
        tx = tangent[e, 0]
        tz = tangent[e, 1]
        ax = px - nodes[a, 0]
        az = pz - nodes[a, 1]
        t = ax * tx + az * tz
        d = ax * normal[e, 0] + az * normal[e, 1]
        u1 = -t
        w1 = w[a]
        w2 = w[b]
        tol = ON_LINE * L
        if abs(d) <= tol or w1 <= tol * tol or w2 <= tol * tol:
            d = 0.0
        ln1 = lnr[a]
        ln2 = lnr[b]
        dln = ln2 - ln1
        if d != 0.0:
            j0 = math.atan2(d * L, w1 + u1 * L)
        else:
            j0 = 0.0
        # u ln r -> 0 at r = 0 is built in: ln r of a coincident node is stored as 0
        if w1 == 0.0:
            i0 = L * ln2 - L
        elif w2 == 0.0:
            i0 = -u1 * ln1 - L
        else:
            i0 = L * ln2 + u1 * dln - L + d * j0
        dw = L * (2.0 * u1 + L)
        if w1 == 0.0:
            isu = 0.5 * w2 * ln2 - 0.25 * dw
        elif w2 == 0.0:
            isu = -0.5 * w1 * ln1 - 0.25 * dw
        else:
            isu = 0.5 * (dw * ln2 + w1 * dln) - 0.25 * dw
        i_s = isu + t * i0
        if d != 0.0:
            j_s = d * dln + t * j0
        else:
            j_s = 0.0
        g2 = -i_s / (TWO_PI * L)
        g1 = -i0 / TWO_PI - g2
        h2 = j_s / (TWO_PI * L)
        h1 = j0 / TWO_PI - h2
        grow[a] += g1
        grow[b] += g2
        hrow[a] += h1
        hrow[b] += h2


@numba.njit(cache=True, parallel=True)
def assemble_gh(nodes, elements):
    """Single-layer G and double-layer H (without c(P)) for collocation at every node.

    ``G[i, k] = sum_e int_e G(P_i, Q) N_k(Q) ds``, ``H[i, k] = sum_e int_e dG/dn N_k ds``.

    Parameters
    ----------
    nodes : (N, 2) float, m.
    elements : (M, 2) int.

    Returns
    -------
    G, H : (N, N) float.
    """
    n = nodes.shape[0]
    length, tangent, normal = element_geometry(nodes, elements)
    G = np.zeros((n, n))
    H = np.zeros((n, n))
    # rows are independent: threads share them out, each row is summed in the same order
    # whatever the thread count, so the result is bit for bit the same on 1 or 2 threads
    for i in numba.prange(n):
        lnr = np.empty(n)
        w = np.empty(n)
        _row(nodes[i, 0], nodes[i, 1], nodes, elements, length, tangent, normal,
             G[i], H[i], lnr, w)
    return G, H


@numba.njit(cache=True)
def field_rows(points, nodes, elements):
    """Coefficient rows of Green's representation at arbitrary points (c = 1 inside)::

        phi(P) = sum_k G[p, k] q_k - sum_k H[p, k] phi_k,
        grad phi(P) = sum_k Gx/Gz[p, k] q_k - sum_k Hx/Hz[p, k] phi_k.

    The gradients are the exact derivatives of the closed-form integrals with respect to P
    (in the element frame d/dt along tau, d/dd along n)::

        dI0/dt = -(ln r2 - ln r1)              dI0/dd = J0
        dIs/dt = -(L - d J0) - t (ln r2 - ln r1)    dIs/dd = Js
        dJ0/dt = d (1/r1^2 - 1/r2^2)          dJ0/dd = u1/r1^2 - u2/r2^2
        dJs/dt = J0 - d (u2/r2^2 - u1/r1^2) + t dJ0/dt
        dJs/dd = (ln r2 - ln r1) + d^2 (1/r2^2 - 1/r1^2) + t dJ0/dd

    Parameters
    ----------
    points : (P, 2) float, m, strictly inside the domain (not on the boundary).
    nodes, elements : the boundary.

    Returns
    -------
    G, H, Gx, Gz, Hx, Hz : (P, N) float.
    """
    n = nodes.shape[0]
    npts = points.shape[0]
    length, tangent, normal = element_geometry(nodes, elements)
    G = np.zeros((npts, n))
    H = np.zeros((npts, n))
    Gx = np.zeros((npts, n))
    Gz = np.zeros((npts, n))
    Hx = np.zeros((npts, n))
    Hz = np.zeros((npts, n))
    for p in range(npts):
        px = points[p, 0]
        pz = points[p, 1]
        for e in range(elements.shape[0]):
            a = elements[e, 0]
            b = elements[e, 1]
            L = length[e]
            tx = tangent[e, 0]
            tz = tangent[e, 1]
            nx = normal[e, 0]
            nz = normal[e, 1]
            ax = px - nodes[a, 0]
            az = pz - nodes[a, 1]
            t = ax * tx + az * tz
            d = ax * nx + az * nz
            u1 = -t
            u2 = L - t
            w1 = u1 * u1 + d * d
            w2 = u2 * u2 + d * d
            ln1 = 0.5 * math.log(w1)
            ln2 = 0.5 * math.log(w2)
            dln = ln2 - ln1
            j0 = math.atan2(d * L, w1 + u1 * L)
            i0 = L * ln2 + u1 * dln - L + d * j0
            dw = L * (2.0 * u1 + L)
            i_s = 0.5 * (dw * ln2 + w1 * dln) - 0.25 * dw + t * i0
            j_s = d * dln + t * j0
            # derivatives with respect to P in the element frame
            i0_t = -dln
            i0_d = j0
            is_t = -(L - d * j0) - t * dln
            is_d = j_s
            j0_t = d * (1.0 / w1 - 1.0 / w2)
            j0_d = u1 / w1 - u2 / w2
            js_t = j0 - d * (u2 / w2 - u1 / w1) + t * j0_t
            js_d = dln + d * d * (1.0 / w2 - 1.0 / w1) + t * j0_d
            g2 = -i_s / (TWO_PI * L)
            g1 = -i0 / TWO_PI - g2
            h2 = j_s / (TWO_PI * L)
            h1 = j0 / TWO_PI - h2
            g2t = -is_t / (TWO_PI * L)
            g1t = -i0_t / TWO_PI - g2t
            g2d = -is_d / (TWO_PI * L)
            g1d = -i0_d / TWO_PI - g2d
            h2t = js_t / (TWO_PI * L)
            h1t = j0_t / TWO_PI - h2t
            h2d = js_d / (TWO_PI * L)
            h1d = j0_d / TWO_PI - h2d
            G[p, a] += g1
            G[p, b] += g2
            H[p, a] += h1
            H[p, b] += h2
            Gx[p, a] += g1t * tx + g1d * nx
            Gz[p, a] += g1t * tz + g1d * nz
            Gx[p, b] += g2t * tx + g2d * nx
            Gz[p, b] += g2t * tz + g2d * nz
            Hx[p, a] += h1t * tx + h1d * nx
            Hz[p, a] += h1t * tz + h1d * nz
            Hx[p, b] += h2t * tx + h2d * nx
            Hz[p, b] += h2t * tz + h2d * nz
    return G, H, Gx, Gz, Hx, Hz
