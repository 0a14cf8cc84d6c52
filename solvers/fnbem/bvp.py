"""The mixed boundary-value problem of one stage and what follows from its solution.

Green's identity discretised with the shared kernel (``solvers.bem``, one kernel for the
linear and the nonlinear BEM): ``H phi = G q`` with q = dphi/dn outward. phi is known on the
free surface (Dirichlet) and q on every other side (Neumann). Column j of the system matrix is
``-G[:, j]`` where q_j is unknown and ``H[:, j]`` where phi_j is unknown. At double nodes the
two collocation rows coincide; the row of the second node is replaced by a compatibility
condition (Grilli & Svendsen 1990): continuity of phi, ``phi_N = phi_D`` at a
Dirichlet-Neumann corner (phi_D known) and ``phi_b - phi_a = 0`` at a Neumann-Neumann corner.
At a Dirichlet-Dirichlet corner (a window's corners) both fluxes are unknown and differ; one
row stays the collocation, the other states that grad phi is one vector at the corner: with
the tangential derivative phi_s along the window side that starts at the corner (along the
left side, which ends there, at its top corner)::

    q_o = (n_d . n_o) q_d + (tau_d . n_o) phi_s,d

(d the data side, o the other one; n outward normals, tau = (-n_z, n_x)).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from . import _bem, _kernels
from .geometry import FREE, WINDOW, Boundary, d_ds, d_dt


class SolveFailed(RuntimeError):
    """The linear system of a stage could not be solved."""


def system(bnd: Boundary, G: np.ndarray, H: np.ndarray, phi_d: np.ndarray,
           q_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """System matrix and right-hand side of the mixed problem (numpy twin of
    :func:`solvers.fnbem._kernels.mixed_system`).

    Parameters
    ----------
    bnd : the boundary (``bnd.dirichlet`` marks nodes with known phi).
    G, H : (N, N) influence matrices, H with c(P) on its diagonal.
    phi_d : (N,) phi on Dirichlet nodes (other entries ignored).
    q_n : (N,) q on Neumann nodes (other entries ignored).
    """
    D = bnd.dirichlet
    A = np.where(D[None, :], -G, H)
    rhs = G[:, ~D] @ q_n[~D] - H[:, D] @ phi_d[D]
    for a, b in bnd.pairs:
        if D[a] and not D[b]:
            A[b] = 0.0
            A[b, b] = 1.0
            rhs[b] = phi_d[a]
        elif D[b] and not D[a]:
            A[a] = 0.0
            A[a, a] = 1.0
            rhs[a] = phi_d[b]
        elif not D[a] and not D[b]:
            A[b] = 0.0
            A[b, b] = 1.0
            A[b, a] = -1.0
            rhs[b] = 0.0
    dirichlet_corners(bnd, A, rhs, phi_d)
    return A, rhs


def dirichlet_corners(bnd: Boundary, A: np.ndarray, rhs: np.ndarray,
                      phi_d: np.ndarray) -> None:
    """Replace one row of each Dirichlet-Dirichlet double node by the corner condition of the
    module docstring (in place; nothing to do without such corners). The coefficients of A
    depend on the geometry only, the right-hand side on phi_d (three-point one-sided
    phi_s along the window side)."""
    D = bnd.dirichlet
    for a, b in bnd.pairs:
        if not (D[a] and D[b]):
            continue
        sa, sb = _segment_of(bnd, a), _segment_of(bnd, b)
        after, before = sb.index[:3], sa.index[-3:][::-1]  # nodes away from the corner
        if sb.motion == WINDOW:  # data from the start of the window side after the corner
            data, node, row, other = after, b, a, before
        else:  # data from the end of the window side before it (the left top corner)
            data, node, row, other = before, a, b, after
        td, nd, ps = _corner_frame(bnd, data, data is after, phi_d)
        _, no, _ = _corner_frame(bnd, other, other is after, phi_d)
        A[row] = 0.0
        A[row, row] = 1.0
        A[row, node] = -float(nd @ no)
        rhs[row] = float(td @ no) * ps


def _corner_frame(bnd: Boundary, nodes: np.ndarray, after: bool, phi: np.ndarray):
    """At the corner node ``nodes[0]`` of a side (``nodes`` its first three nodes away from
    the corner): the unit tangent pointing away from the corner, the outward normal and
    dphi/ds along that tangent (three-point one-sided differences, as the free surface's
    end nodes use). ``after``: the side starts at the corner (else it ends there)."""
    xs, zs = bnd.nodes[nodes, 0], bnd.nodes[nodes, 1]
    s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(xs), np.diff(zs)))))
    tx, tz, ps = d_dt(s, np.vstack((xs, zs, phi[nodes])))[:, 0]
    nrm = np.hypot(tx, tz)
    t = np.array([tx, tz]) / nrm
    # outward normal: the boundary direction turned clockwise; the boundary runs away from
    # the corner on the side after it and towards it on the side before it
    n = np.array([t[1], -t[0]]) if after else np.array([-t[1], t[0]])
    return t, n, ps


def unpack(bnd: Boundary, x: np.ndarray, phi_d: np.ndarray,
           q_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Full nodal (phi, q) from the unknown vector."""
    D = bnd.dirichlet
    phi = np.where(D, phi_d, x)
    q = np.where(D, x, q_n)
    return phi, q


class LinearSolver:
    """Direct LU solves, or iterative refinement with the LU of an earlier (nearby) matrix.

    Between RK4 stages, and between nearby steps, the geometry changes by O(dt |u|); the LU of
    an earlier matrix is then an excellent preconditioner and the iteration converges in a few
    steps to ``rtol`` (each a matrix-vector product and a triangular solve, O(N^2),
    against O(N^3) for a new LU). With ``mode = "reuse"`` the LU is renewed at the start of a
    step once a solve needed more than ``refactor_iterations`` iterations. The renewal
    depends only on the state (the nodes of the factored matrix are kept, ``lu_nodes``), so
    a restored run repeats the same factorisations bit for bit.
    """

    def __init__(self, mode: str = "reuse", rtol: float = 1e-12,
                 refactor_iterations: int = 8) -> None:
        self.mode = mode
        self.rtol = rtol
        self.refactor_iterations = refactor_iterations
        self.lu = None
        self.lu_nodes: np.ndarray | None = None
        self.stale = True
        self.iterations = 0
        self.factorizations = 0

    def factor(self, A: np.ndarray, nodes: np.ndarray | None = None) -> None:
        try:
            self.lu = sla.lu_factor(A, check_finite=False)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise SolveFailed(f"LU factorisation failed: {exc}") from None
        self.lu_nodes = None if nodes is None else np.array(nodes, dtype=float)
        self.stale = False
        self.factorizations += 1

    def _refine(self, A, b, maxiter: int = 25):
        """Iterative refinement preconditioned by the kept LU (a Richardson iteration on
        (LU)^-1 A, close to the identity for a nearby geometry): x += (LU)^-1 (b - A x) until
        |b - A x| <= rtol |b|. Cheaper in Python overhead than scipy's GMRES at these sizes
        and as fast to converge when the LU is recent; a slow or failed convergence renews
        the LU (see solve)."""
        lu = self.lu
        x = sla.lu_solve(lu, b, check_finite=False)
        target = self.rtol * float(np.linalg.norm(b))
        prev = np.inf
        for it in range(1, maxiter + 1):
            r = b - A @ x
            nr = float(np.linalg.norm(r))
            if nr <= target:
                return x, it - 1, True
            if not nr < prev:  # stagnation or divergence
                return x, it, False
            prev = nr
            x += sla.lu_solve(lu, r, check_finite=False)
        return x, maxiter, False

    def solve(self, A: np.ndarray, b: np.ndarray, fresh: bool,
              nodes: np.ndarray | None = None) -> np.ndarray:
        """Solve A x = b. ``fresh``: first stage of a step, where a stale LU is renewed;
        ``nodes``: the boundary nodes A was built from (kept with a new LU)."""
        # b = G q - H phi touches every column of G or H, so a NaN in the data or in the
        # geometry shows up here (a scan of A itself costs an N^2 temporary per stage)
        if not np.all(np.isfinite(b)):
            raise SolveFailed("non-finite boundary data or geometry (NaN or inf)")
        if self.mode == "direct" or self.lu is None or (fresh and self.stale):
            self.factor(A, nodes)
            x = sla.lu_solve(self.lu, b, check_finite=False)
        else:
            x, its, ok = self._refine(A, b)
            self.iterations += its
            if not ok:
                x = sla.solve(A, b)
                self.stale = True
            elif its > self.refactor_iterations:
                self.stale = True
        if not np.all(np.isfinite(x)):
            raise SolveFailed("the boundary-value problem produced non-finite values")
        return x

    def side_solve(self, A: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A solve that leaves the solver's state alone (outputs must not change the run)."""
        if self.mode == "reuse" and self.lu is not None:
            x, _, ok = self._refine(A, b)
            if ok:
                return x
        return sla.solve(A, b)


def solve(bnd: Boundary, phi_d: np.ndarray, q_n: np.ndarray, lin: LinearSolver,
          fresh: bool = True, GH: tuple[np.ndarray, np.ndarray] | None = None,
          keep: bool = True):
    """Assemble and solve one mixed problem; returns (phi, q, G, H). ``keep = False``
    builds the system over H (G, H are then returned as None)."""
    G, H = GH if GH is not None else _bem.influence_matrices(bnd.nodes, bnd.elements)
    if keep:
        A, rhs = _kernels.mixed_system(G, H, bnd.dirichlet, phi_d, q_n, bnd.pairs)
    else:
        rhs = _kernels.mixed_system_inplace(G, H, bnd.dirichlet, phi_d, q_n, bnd.pairs)
        A, G, H = H, None, None
    dirichlet_corners(bnd, A, rhs, phi_d)
    x = lin.solve(A, rhs, fresh, bnd.nodes)
    phi, q = unpack(bnd, x, phi_d, q_n)
    return phi, q, G, H


def surface_velocity(bnd: Boundary, phi: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Fluid velocity (u, w) at the free-surface nodes, LEFT TO RIGHT, shape (2, n).

    Interior nodes: ``u = q n + phi_s tau`` with tau, phi_s from three-point differences along
    the surface. End nodes (double nodes with a wall or a window side): the two normal
    derivatives, q of the surface side along the surface normal and q of the other side along
    its normal, give grad phi from a 2x2 system -- so an end node on a wall moves exactly with
    the wall's normal velocity and stays on it. Beside a window, each piece of the free
    surface on its own.
    """
    pieces = [s for s in bnd.segments if s.motion == FREE][::-1]  # left to right
    return np.hstack([_piece_velocity(bnd, fs, phi, q) for fs in pieces])


def _piece_velocity(bnd: Boundary, fs, phi: np.ndarray, q: np.ndarray) -> np.ndarray:
    idx = fs.index[::-1]  # left to right
    x, z = bnd.nodes[idx, 0], bnd.nodes[idx, 1]
    ds = d_ds(x, z, np.vstack((x, z, phi[idx])))
    tx, tz, ps = ds
    nrm = np.hypot(tx, tz)
    tx, tz, ps = tx / nrm, tz / nrm, ps
    nx, nz = -tz, tx  # outward (upward) normal for a surface traversed left to right
    qs = q[idx]
    u = qs * nx + ps * tx
    w = qs * nz + ps * tz
    # end nodes: pair (fs.stop-1 -> next segment start) is the left end,
    # (previous segment end -> fs.start) the right end
    for end, fs_node in ((0, fs.stop - 1), (-1, fs.start)):
        partner = _partner(bnd, fs_node)
        wall = _segment_of(bnd, partner)
        nw = wall.normal
        M = np.array([[nx[end], nz[end]], [nw[0], nw[1]]])
        rhs = np.array([q[fs_node], q[partner]])
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        if abs(det) > 1e-8:
            u[end], w[end] = np.linalg.solve(M, rhs)
    return np.vstack((u, w))


def _partner(bnd: Boundary, node: int) -> int:
    for a, b in bnd.pairs:
        if a == node:
            return int(b)
        if b == node:
            return int(a)
    raise KeyError(node)


def _segment_of(bnd: Boundary, node: int):
    for s in bnd.segments:
        if s.start <= node < s.stop:
            return s
    raise KeyError(node)


def segment_velocity(bnd: Boundary, seg, phi: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Velocity (2, n) at the nodes of a straight Neumann segment: q n + phi_s tau."""
    idx = seg.index
    x, z = bnd.nodes[idx, 0], bnd.nodes[idx, 1]
    ps = d_ds(x, z, phi[idx])
    n = seg.normal
    tau = np.array([-n[1], n[0]])
    return q[idx][None, :] * n[:, None] + ps[None, :] * tau[:, None]


def is_free(seg) -> bool:
    return seg.motion == FREE
