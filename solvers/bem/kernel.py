"""The shared 2D Laplace BEM kernel (used by the linear lower region and the fully nonlinear tank).

Boundary description (everything here works on plain arrays):

- ``nodes`` (N, 2) float, m: node positions (x, z).
- ``elements`` (M, 2) int: straight linear elements as node index pairs (A, B). The boundary is
  closed and traversed counter-clockwise, fluid on the left; the outward normal of A -> B is
  ``(tau_z, -tau_x)``.
- Corners carry *double nodes*: two nodes with equal coordinates, the first the end node of the
  elements of the side before the corner, the second the start node of the side after it. Each
  belongs only to the elements of its own side, so each side has its own normal and its own
  dphi/dn at the corner.

Boundary integral equation, collocated at every node P_i (Sueyoshi, Kihara & Kashiwagi 2007;
Brebbia & Dominguez, *Boundary Elements: An Introductory Course*, ch. 3)::

    c(P) phi(P) + int phi dG/dn ds = int G q ds,   G = -ln(r)/(2 pi),  q = dphi/dn (outward)

discretised as ``H @ phi = G @ q``. ``c(P)`` comes from the rigid mode (phi = 1, q = 0 solves
Laplace, so every row of H sums to zero): c(P_i) = -sum_k Hraw[i, k], which is 1/2 on straight
parts and alpha/(2 pi) at a corner of interior angle alpha (1/4 at 90 degrees). It is placed on
the diagonal, so ``np.diag(H)`` is c(P).

Public API (kept stable; the FNBEM uses it):

- :func:`influence_matrices` -> (G, H)
- :class:`MixedBVP` (assemble once, LU-factor once, solve many right-hand sides) and the one-shot
  :func:`solve_mixed`
- :func:`double_node_pairs`, :func:`tangential_stencil`, :func:`tangential_derivative`,
  :func:`tangential_derivative_matrix`, :func:`boundary_gradient` (grad phi on the boundary)
- :func:`field_operators` / :func:`evaluate_field`: potential and velocity at interior points
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.linalg

from . import _kernels, _reference

Backend = Literal["numba", "numpy"]


def _as_arrays(nodes, elements) -> tuple[np.ndarray, np.ndarray]:
    nodes = np.ascontiguousarray(nodes, dtype=float)
    elements = np.ascontiguousarray(elements, dtype=np.int64)
    if nodes.ndim != 2 or nodes.shape[1] != 2:
        raise ValueError(f"nodes must have shape (N, 2), got {nodes.shape}")
    if elements.ndim != 2 or elements.shape[1] != 2:
        raise ValueError(f"elements must have shape (M, 2), got {elements.shape}")
    if elements.size and (elements.min() < 0 or elements.max() >= nodes.shape[0]):
        raise ValueError("elements refer to node indices outside 0..N-1")
    return nodes, elements


def influence_matrices(nodes, elements, *, backend: Backend = "numba"):
    """Single- and double-layer influence matrices with c(P) on the diagonal of H.

    Parameters
    ----------
    nodes : (N, 2) float, m. Collocation point i is ``nodes[i]``.
    elements : (M, 2) int, counter-clockwise closed boundary, double nodes at corners.
    backend : ``"numba"`` (compiled, :mod:`._kernels`) or ``"numpy"`` (reference twin).

    Returns
    -------
    G : (N, N) float, m. ``G[i, k] = int G(P_i, Q) N_k(Q) ds_Q`` (closed form).
    H : (N, N) float. ``H[i, k] = int dG/dn_Q N_k ds_Q + c(P_i) delta_ik``, so that
        ``H @ phi = G @ q`` with q = dphi/dn (outward) at every node.
    """
    nodes, elements = _as_arrays(nodes, elements)
    if backend == "numba":
        G, H = _kernels.assemble_gh(nodes, elements)
    elif backend == "numpy":
        G, H = _reference.assemble_gh(nodes, elements)
    else:
        raise ValueError(f"unknown backend {backend!r}; allowed: 'numba', 'numpy'")
    c = -H.sum(axis=1)
    H[np.diag_indices_from(H)] += c
    return G, H


def geometric_coefficients(H: np.ndarray) -> np.ndarray:
    """c(P_i) of :func:`influence_matrices` (its diagonal: own and twin nodes contribute 0)."""
    return np.diag(H).copy()


def double_node_pairs(nodes, elements) -> np.ndarray:
    """Corner double nodes as (K, 2) int pairs ``(i, j)``.

    ``i`` ends an element (last node of the side before the corner), ``j`` starts one (first node
    of the side after it), and the two have equal coordinates (to 1e-12 of the element size).
    """
    nodes, elements = _as_arrays(nodes, elements)
    n = nodes.shape[0]
    incoming = np.full(n, -1)
    outgoing = np.full(n, -1)
    incoming[elements[:, 1]] = np.arange(len(elements))
    outgoing[elements[:, 0]] = np.arange(len(elements))
    ends = np.flatnonzero((incoming >= 0) & (outgoing < 0))
    starts = np.flatnonzero((outgoing >= 0) & (incoming < 0))
    if len(ends) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    length = np.hypot(*(nodes[elements[:, 1]] - nodes[elements[:, 0]]).T)
    tol = 1e-12 * max(float(length.max()), 1.0)
    pairs = []
    for i in ends:
        dist = np.hypot(*(nodes[starts] - nodes[i]).T) if len(starts) else np.array([])
        hit = np.flatnonzero(dist <= tol)
        if len(hit) != 1:
            raise ValueError(
                f"node {i} at {tuple(nodes[i])} ends a side but no single node starts the next "
                "side there: the boundary is open")
        pairs.append((i, starts[hit[0]]))
    return np.array(pairs, dtype=np.int64)


def _chains(elements: np.ndarray, n: int):
    prev = np.full(n, -1)
    nxt = np.full(n, -1)
    prev[elements[:, 1]] = elements[:, 0]
    nxt[elements[:, 0]] = elements[:, 1]
    return prev, nxt


def tangential_stencil(nodes, elements) -> tuple[np.ndarray, np.ndarray]:
    """Three-point stencils for df/ds at the nodes, s the arc length along the elements'
    direction (counter-clockwise): ``df/ds[k] = sum_j weights[k, j] f[index[k, j]]``.

    Second order on non-uniform spacing: central where a node has an element on each side,
    one-sided (the node and the next two along its own side) at a double node or the end of a
    chain (two-point if the side has a single element). A single (not doubled) node at a sharp
    corner gets the central formula, which mixes the two sides: put double nodes at corners.

    Returns
    -------
    index : (N, 3) int.
    weights : (N, 3) float, 1/m.
    """
    nodes, elements = _as_arrays(nodes, elements)
    n = nodes.shape[0]
    prev, nxt = _chains(elements, n)
    k = np.arange(n)
    index = np.column_stack([k, k, k])
    weights = np.zeros((n, 3))

    def dist(i, j):
        return np.hypot(*(nodes[j] - nodes[i]).T)

    central = (prev >= 0) & (nxt >= 0)
    c = k[central]
    p, q = prev[c], nxt[c]
    hm, hp = dist(p, c), dist(c, q)
    index[c] = np.column_stack([p, c, q])
    weights[c] = np.column_stack([-hp / (hm * (hm + hp)), (hp - hm) / (hm * hp),
                                  hm / (hp * (hm + hp))])
    for first, step, sign in ((nxt >= 0) & (prev < 0), nxt, 1.0), \
                             ((prev >= 0) & (nxt < 0), prev, -1.0):
        c = k[first]
        a = step[c]
        b = np.where(a >= 0, step[np.maximum(a, 0)], -1)
        h1 = dist(c, a)
        three = b >= 0
        h2 = np.where(three, dist(a, np.where(three, b, a)), 1.0)
        w0 = np.where(three, -(2 * h1 + h2) / (h1 * (h1 + h2)), -1.0 / h1)
        w1 = np.where(three, (h1 + h2) / (h1 * h2), 1.0 / h1)
        w2 = np.where(three, -h1 / (h2 * (h1 + h2)), 0.0)
        index[c] = np.column_stack([c, a, np.where(three, b, c)])
        weights[c] = sign * np.column_stack([w0, w1, w2])
    return index, weights


def tangential_derivative_matrix(nodes, elements) -> np.ndarray:
    """Dense (N, N) matrix D with ``D @ f`` = df/ds at the nodes (:func:`tangential_stencil`)."""
    index, weights = tangential_stencil(nodes, elements)
    n = index.shape[0]
    D = np.zeros((n, n))
    np.add.at(D, (np.repeat(np.arange(n), 3), index.ravel()), weights.ravel())
    return D


def tangential_derivative(nodes, elements, f) -> np.ndarray:
    """df/ds at the nodes (see :func:`tangential_stencil`); f may be (N,) or (N, k).

    O(N): no matrix is formed (fine to call at every time step of the FNBEM)."""
    index, weights = tangential_stencil(nodes, elements)
    f = np.asarray(f, dtype=float)
    if f.ndim == 1:
        return np.sum(weights * f[index], axis=1)
    return np.einsum("kj,kjc->kc", weights, f[index])


def boundary_gradient(nodes, elements, phi, q) -> np.ndarray:
    """grad phi at the boundary nodes, (N, 2) global components (u_x, u_z):
    ``q n + (dphi/ds) tau`` with the node's own frame (:func:`node_frames`) and dphi/ds from
    :func:`tangential_derivative`. At a double node each node uses its own side (e.g. the FNBEM's
    free-surface node at a wall uses the free-surface tangent and its own dphi/dn)."""
    tangent, normal = node_frames(nodes, elements)
    dphi_ds = tangential_derivative(nodes, elements, phi)
    q = np.asarray(q, dtype=float)
    return q[:, None] * normal + dphi_ds[:, None] * tangent


def node_frames(nodes, elements) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent and outward normal per node, (N, 2) each: the mean of its elements' (the
    node's own side's element at a double node)."""
    nodes, elements = _as_arrays(nodes, elements)
    _, tangent, _ = _reference.element_geometry(nodes, elements)
    acc = np.zeros_like(nodes)
    np.add.at(acc, elements[:, 0], tangent)
    np.add.at(acc, elements[:, 1], tangent)
    acc /= np.hypot(acc[:, 0], acc[:, 1])[:, None]
    normal = np.column_stack([acc[:, 1], -acc[:, 0]])
    return acc, normal


class MixedBVP:
    """A mixed Dirichlet/Neumann Laplace problem on a fixed boundary: assemble once, LU-factor
    once (:func:`scipy.linalg.lu_factor`), solve any number of right-hand sides.

    Unknowns: q = dphi/dn at Dirichlet nodes, phi at Neumann nodes. Rows: the BIE
    ``H @ phi = G @ q`` at every node, except that at each corner double node pair (i, j)
    (i ends the side before the corner, j starts the one after) one row is replaced by a
    compatibility condition, because with phi_i = phi_j the two BIE rows coincide:

    ====================  ============================================================
    corner (i, j)         rows
    ====================  ============================================================
    Dirichlet-Neumann     BIE at i (gives q_i); row j: phi_j = phi_i
    Neumann-Dirichlet     BIE at j (gives q_j); row i: phi_i = phi_j
    Neumann-Neumann       BIE at i; row j: phi_j - phi_i = 0
    Dirichlet-Dirichlet   BIE at i; row j: the gradient is single-valued at the corner,
                          q_j - (n_i . n_j) q_i = (tau_i . n_j) dphi/ds_i, dphi/ds_i from
                          the Dirichlet data of side i (one-sided, second order)
    ====================  ============================================================

    (Grilli & Svendsen 1990, Eng. Anal. Bound. Elem. 7:178, for the corner conditions.)
    Dirichlet data at the two nodes of a corner should agree; the solution returns them as given.

    ``corner="extrapolate"`` changes the Dirichlet-Neumann corners only: the BIE row at the
    Dirichlet node is replaced by a linear extrapolation of q along its own side,
    ``q_c = q_1 + (q_1 - q_2) h_1 / h_2`` (h_1, h_2 the first two element lengths), and phi
    continuity stays. The collocation at the corner itself is what spoils q there; measured on
    the lower-region rectangle (``solvers/bem/README.md``), this cuts the maximum flux error at
    the corner by a factor ~10 at the same resolution (both remain below second order).

    A fully nonlinear tank: free surface Dirichlet (phi known), walls, bottom and wavemaker
    Neumann (q known: the wall's normal velocity), double nodes where the free surface meets a
    wall (Dirichlet-Neumann corners) and at the bottom corners (Neumann-Neumann). A pure
    Neumann problem (no Dirichlet node) is singular (phi up to a constant) and is refused.

    Parameters
    ----------
    nodes, elements : the boundary (see the module docstring).
    dirichlet_mask : (N,) bool, True where phi is known.
    G, H : the influence matrices if already assembled (else assembled with ``backend``).
    backend : ``"numba"`` or ``"numpy"``.
    corner : ``"continuity"`` (default) or ``"extrapolate"`` (see above).

    Examples
    --------
    >>> bvp = MixedBVP(nodes, elements, dirichlet_mask)        # doctest: +SKIP
    >>> phi, q = bvp.solve(phi_known, q_known)                 # full-length arrays
    """

    def __init__(self, nodes, elements, dirichlet_mask, *, G=None, H=None,
                 backend: Backend = "numba",
                 corner: Literal["continuity", "extrapolate"] = "continuity") -> None:
        nodes, elements = _as_arrays(nodes, elements)
        if corner not in ("continuity", "extrapolate"):
            raise ValueError(f"unknown corner treatment {corner!r}; allowed: 'continuity', "
                             "'extrapolate'")
        n = nodes.shape[0]
        mask = np.asarray(dirichlet_mask, dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"dirichlet_mask must have shape ({n},), got {mask.shape}")
        if not mask.any():
            raise ValueError("no Dirichlet node: a pure Neumann problem fixes phi only up to a "
                             "constant (mark at least one side Dirichlet)")
        if G is None or H is None:
            G, H = influence_matrices(nodes, elements, backend=backend)
        self.nodes, self.elements, self.dirichlet = nodes, elements, mask
        self.G, self.H = G, H
        self.pairs = double_node_pairs(nodes, elements)
        self.n = n
        D = mask
        # A x = Rphi @ phi + Rq @ q, x = q on Dirichlet nodes, phi on Neumann nodes
        A = np.where(D[None, :], -G, H)
        Rphi = np.where(D[None, :], -H, 0.0)
        Rq = np.where(D[None, :], 0.0, G)
        if len(self.pairs):
            tangent, normal = node_frames(nodes, elements)
            prev, nxt = _chains(elements, n)
            Dmat = None
            for i, j in self.pairs:
                if corner == "extrapolate" and D[i] != D[j]:
                    c = i if D[i] else j
                    step = prev if D[i] else nxt
                    n1 = step[c]
                    n2 = step[n1] if n1 >= 0 else -1
                    if n2 >= 0 and D[n1] and D[n2]:
                        h1 = float(np.hypot(*(nodes[n1] - nodes[c])))
                        h2 = float(np.hypot(*(nodes[n2] - nodes[n1])))
                        A[c] = 0.0
                        A[c, c] = 1.0
                        A[c, n1] = -(1.0 + h1 / h2)
                        A[c, n2] = h1 / h2
                        Rphi[c] = 0.0
                        Rq[c] = 0.0
                if D[i] and not D[j]:
                    r, other = j, i
                    A[r] = 0.0
                    A[r, r] = 1.0
                    Rphi[r] = 0.0
                    Rphi[r, other] = 1.0
                    Rq[r] = 0.0
                elif D[j] and not D[i]:
                    r, other = i, j
                    A[r] = 0.0
                    A[r, r] = 1.0
                    Rphi[r] = 0.0
                    Rphi[r, other] = 1.0
                    Rq[r] = 0.0
                elif not D[i] and not D[j]:
                    A[j] = 0.0
                    A[j, j] = 1.0
                    A[j, i] = -1.0
                    Rphi[j] = 0.0
                    Rq[j] = 0.0
                else:
                    if Dmat is None:
                        Dmat = tangential_derivative_matrix(nodes, elements)
                    A[j] = 0.0
                    A[j, j] = 1.0
                    A[j, i] = -float(normal[i] @ normal[j])
                    Rphi[j] = float(tangent[i] @ normal[j]) * Dmat[i]
                    Rq[j] = 0.0
        self.A, self.Rphi, self.Rq = A, Rphi, Rq
        self.lu = scipy.linalg.lu_factor(A, check_finite=False)

    def solve(self, phi_known, q_known):
        """Solve for the missing half of the boundary data.

        Parameters
        ----------
        phi_known : (N,) or (N, k) float; read at Dirichlet nodes only.
        q_known : (N,) or (N, k) float, dphi/dn outward; read at Neumann nodes only.

        Returns
        -------
        phi, q : arrays of the same shape, complete on every node.
        """
        phi_known = np.asarray(phi_known, dtype=float)
        q_known = np.asarray(q_known, dtype=float)
        D = self.dirichlet if phi_known.ndim == 1 else self.dirichlet[:, None]
        phi_in = np.where(D, phi_known, 0.0)
        q_in = np.where(D, 0.0, q_known)
        rhs = self.Rphi @ phi_in + self.Rq @ q_in
        x = scipy.linalg.lu_solve(self.lu, rhs, check_finite=False)
        phi = np.where(D, phi_known, x)
        q = np.where(D, x, q_known)
        return phi, q

    def dirichlet_to_unknowns(self, columns) -> np.ndarray:
        """The dense (N, len(columns)) map from phi at the Dirichlet nodes ``columns`` (with zero
        Neumann data) to the unknown vector x (q at Dirichlet nodes, phi at Neumann nodes)."""
        return scipy.linalg.lu_solve(self.lu, self.Rphi[:, columns], check_finite=False)


def solve_mixed(G, H, dirichlet_mask, phi_known, q_known, *, nodes, elements,
                corner: Literal["continuity", "extrapolate"] = "continuity"):
    """One-shot :class:`MixedBVP` solve (factorises each call; keep a MixedBVP to reuse).

    Returns (phi, q) complete on every node; double-node pairs are found from ``nodes`` and
    ``elements`` (:func:`double_node_pairs`)."""
    bvp = MixedBVP(nodes, elements, dirichlet_mask, G=G, H=H, corner=corner)
    return bvp.solve(phi_known, q_known)


def field_operators(points, nodes, elements, *, backend: Backend = "numba"):
    """Rows of Green's representation at interior points (c = 1).

    Returns (G, H, Gx, Gz, Hx, Hz), each (P, N), with ``phi = G q - H phi_b`` and
    ``u_x = Gx q - Hx phi_b``, ``u_z = Gz q - Hz phi_b`` (exact derivatives of the closed-form
    element integrals). Points must be strictly inside (accuracy degrades within about one
    element length of the boundary, as for any BEM representation).
    """
    nodes, elements = _as_arrays(nodes, elements)
    points = np.ascontiguousarray(np.atleast_2d(points), dtype=float)
    if backend == "numba":
        return _kernels.field_rows(points, nodes, elements)
    if backend == "numpy":
        return _reference.field_rows(points, nodes, elements)
    raise ValueError(f"unknown backend {backend!r}; allowed: 'numba', 'numpy'")


def evaluate_field(points, nodes, elements, phi, q, *, backend: Backend = "numba"):
    """phi, u_x, u_z at interior points from the complete boundary data (phi, q)."""
    G, H, Gx, Gz, Hx, Hz = field_operators(points, nodes, elements, backend=backend)
    return G @ q - H @ phi, Gx @ q - Hx @ phi, Gz @ q - Hz @ phi
