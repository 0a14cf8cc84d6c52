"""Solution of the MPS pressure Poisson system: conjugate gradients preconditioned by a
smoothed-aggregation algebraic multigrid hierarchy (pyamg's set-up) that is reused over several
steps.

Two engines: ``"numba"`` (default) runs CG and the V-cycle in compiled code
(:func:`_kernels.amg_pcg`, the hierarchy packed into flat arrays by :func:`pack_hierarchy`),
smoothing on the current matrix; ``"scipy"`` is the reference: ``scipy.sparse.linalg.cg``
with pyamg's own V-cycle (which smooths with the matrix the hierarchy was built from). Both
stop at the same relative residual, so their pressures agree to the solver tolerance.

The system has one row per fluid or wall particle in a fixed order (free-surface rows are
identity rows), so its size only changes when particles are added or removed and an old
hierarchy remains a valid symmetric positive definite preconditioner for the new matrix: the
neighbour graph changes slowly (docs/references.md, MPS). Warm start from the last pressure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyamg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import _kernels as K


def pack_hierarchy(ml) -> tuple:
    """The levels of a pyamg multilevel solver as the flat arrays of
    :func:`solvers.mps._kernels.amg_vcycle` (operators of levels >= 1, their inverse
    diagonals, the prolongations, the pseudo-inverse of the coarsest operator)."""
    levels = ml.levels
    nl = len(levels)
    lev = np.zeros((nl, 4), np.int64)
    a_ip, a_ix, a_dat, invd, p_ip, p_ix, p_dat = [], [], [], [], [], [], []
    vo = ao = po = anz = pnz = 0
    for k, lv in enumerate(levels):
        n = lv.A.shape[0]
        lev[k, :] = (n, vo, ao, po)
        vo += n
        if k > 0:
            a = sp.csr_matrix(lv.A)
            a.sort_indices()
            a_ip.append(a.indptr.astype(np.int64) + anz)
            a_ix.append(a.indices)
            a_dat.append(a.data.astype(float))
            d = a.diagonal()
            # a zero diagonal (an aggregate that sees no coupling) leaves its row alone in the
            # Gauss-Seidel sweep, as pyamg's smoother does
            invd.append(np.divide(1.0, d, out=np.zeros_like(d), where=d != 0))
            anz += a.nnz
            ao += n + 1
        else:
            invd.append(np.zeros(n))
        if k < nl - 1:
            pm = sp.csr_matrix(lv.P)
            p_ip.append(pm.indptr.astype(np.int64) + pnz)
            p_ix.append(pm.indices)
            p_dat.append(pm.data.astype(float))
            pnz += pm.nnz
            po += n + 1

    def cat(xs, dt):
        return np.ascontiguousarray(np.concatenate(xs).astype(dt)) if xs else np.zeros(0, dt)

    cinv = np.ascontiguousarray(np.linalg.pinv(levels[-1].A.toarray()))
    return (lev, cat(a_ip, np.uint32), cat(a_ix, np.uint32), cat(a_dat, float),
            cat(invd, float), cat(p_ip, np.uint32), cat(p_ix, np.uint32), cat(p_dat, float),
            cinv)


@dataclass
class SolveInfo:
    iterations: int
    residual: float
    converged: bool
    rebuilt: bool


class PressureSolver:
    """PCG with a reused AMG preconditioner.

    Parameters
    ----------
    rtol : relative residual |b - A x| / |b| at which CG stops.
    maxiter : CG iteration limit; not converged by then is reported (``converged = False``).
    reuse_steps : rebuild the hierarchy after this many solves (or when the iteration count
        doubles relative to the solve right after the last rebuild).
    theta : strength-of-connection threshold of the aggregation (pyamg's ``'symmetric'``
        measure, ``|a_ij| >= theta sqrt(a_ii a_jj)``); 0 aggregates over every connection.
    engine : ``"numba"`` or ``"scipy"`` (the reference), see the module docstring.
    blocks : the finest level's Gauss-Seidel sweep in this many blocks of rows (numba engine):
        Gauss-Seidel within a block, Jacobi between blocks, so that the blocks and the rest of
        the cycle on that level run on as many threads (:func:`_kernels.split_blocks`; the
        blocks are consecutive runs of a breadth-first order of the matrix graph, fixed at each
        rebuild of the hierarchy). The result depends on ``blocks``, never on the number of
        threads; 1 is the plain sweep.
    """

    def __init__(self, rtol: float = 1e-8, maxiter: int = 500, reuse_steps: int = 20,
                 theta: float = 0.0, engine: str = "numba", blocks: int = 1) -> None:
        if engine not in ("numba", "scipy"):
            raise ValueError(f"engine must be 'numba' or 'scipy', got {engine!r}")
        if int(blocks) < 1:
            raise ValueError(f"blocks must be >= 1, got {blocks!r}")
        self.blocks = int(blocks)
        self._blk = None
        self.rtol = rtol
        self.maxiter = maxiter
        self.reuse_steps = reuse_steps
        self.theta = theta
        self.engine = engine
        self.rebuilds = 0
        self._packed = None
        self._ml = None
        self._M = None
        self._age = 0
        self._size = -1
        self._base_iters = None
        self._basis = None

    def reset(self) -> None:
        self._ml = None
        self._M = None
        self._packed = None
        self._basis = None
        self._blk = None

    def state(self) -> dict:
        """What is needed to rebuild the same preconditioner (for bit-for-bit restarts): the
        matrix the hierarchy was built from, its age and the reference iteration count."""
        if self._basis is None:
            return {"amg_age": -1}
        ip, ix, dat = self._basis
        # the basis arrays are read-only (never changed after a rebuild, which makes new
        # ones), so they are handed out without a copy: saving the state every advance costs
        # no 12 B per matrix entry
        return {"amg_age": self._age, "amg_base_iters": -1 if self._base_iters is None
                else self._base_iters, "amg_indptr": ip, "amg_indices": ix, "amg_data": dat}

    def set_state(self, st: dict) -> None:
        if int(st.get("amg_age", -1)) < 0:
            self.reset()
            return
        b = int(st["amg_base_iters"])
        if self._basis is not None and all(
                u is v for u, v in zip(self._basis, (st["amg_indptr"], st["amg_indices"],
                                                     st["amg_data"]), strict=True)):
            # the hierarchy in place was built from this very matrix (a roll-back within
            # a run): the same hierarchy, no set-up
            self._age = int(st["amg_age"])
            self._base_iters = None if b < 0 else b
            return
        a = sp.csr_matrix((np.array(st["amg_data"]), np.array(st["amg_indices"]),
                           np.array(st["amg_indptr"])))
        self._rebuild(a)
        self._age = int(st["amg_age"])
        self._base_iters = None if b < 0 else b

    def _amg_matrix(self) -> sp.csr_matrix:
        """The matrix the current hierarchy was built from."""
        ip, ix, dat = self._basis
        return sp.csr_matrix((dat.copy(), ix.copy(), ip.copy()), shape=(ip.size - 1,) * 2)

    def _rebuild(self, a: sp.csr_matrix) -> None:
        self.rebuilds += 1
        self._basis = (a.indptr.copy(), a.indices.copy(), a.data.copy())
        for arr in self._basis:
            arr.flags.writeable = False
        # pyamg estimates spectral radii from a random start vector drawn from numpy's global
        # generator: seed it for the set-up (and put the caller's state back), so that the same
        # matrix always gives the same hierarchy -- runs repeat bit for bit, and an MPI run
        # repeats a serial one.
        saved = np.random.get_state()  # noqa: NPY002 (pyamg uses the legacy generator)
        np.random.seed(20070805)  # noqa: NPY002
        try:
            self._ml = pyamg.smoothed_aggregation_solver(
                a, symmetry="symmetric", max_coarse=200,
                strength=("symmetric", {"theta": self.theta}))
        finally:
            np.random.set_state(saved)  # noqa: NPY002
        if self.engine == "numba":
            self._packed = pack_hierarchy(self._ml)
            self._M = self._packed
            self._blk = (K.block_partition(self._basis[0], self._basis[1], self.blocks)
                         if self.blocks > 1 else None)
        else:
            self._M = self._ml.aspreconditioner(cycle="V")
        self._age = 0
        self._size = a.shape[0]
        self._base_iters = None

    def solve(self, a: sp.csr_matrix, b: np.ndarray,
              x0: np.ndarray) -> tuple[np.ndarray, SolveInfo]:
        rebuilt = False
        if (self._M is None or self._size != a.shape[0] or self._age >= self.reuse_steps):
            self._rebuild(a)
            rebuilt = True
        bnorm = float(np.linalg.norm(b))
        if bnorm == 0.0:
            return np.zeros_like(b), SolveInfo(0, 0.0, True, rebuilt)
        if self.engine == "numba":
            return self._solve_numba(a, b, x0, rebuilt)
        count = [0]

        def cb(_xk):
            count[0] += 1

        x, info = spla.cg(a, b, x0=x0, rtol=self.rtol, atol=0.0, maxiter=self.maxiter,
                          M=self._M, callback=cb)
        if info != 0 and not rebuilt:
            self._rebuild(a)
            rebuilt = True
            count[0] = 0
            x, info = spla.cg(a, b, x0=x0, rtol=self.rtol, atol=0.0, maxiter=self.maxiter,
                              M=self._M, callback=cb)
        self._age += 1
        if rebuilt:
            self._base_iters = max(count[0], 1)
        elif self._base_iters is not None and count[0] > 2 * self._base_iters + 2:
            self._age = self.reuse_steps   # rebuild next time
        res = float(np.linalg.norm(b - a @ x)) / bnorm
        return x, SolveInfo(count[0], res, info == 0, rebuilt)

    def _part(self, ip, ix, dat) -> tuple:
        """The finest level's blocks of the current matrix (``blocks``)."""
        if self._blk is None or self._blk.size != ip.size - 1:
            return K.trivial_part(ip.size - 1)
        return K.split_blocks(ip, ix, dat, self._blk, self.blocks)

    def _solve_numba(self, a: sp.csr_matrix, b: np.ndarray, x0: np.ndarray,
                     rebuilt: bool) -> tuple[np.ndarray, SolveInfo]:
        # the CSR arrays viewed as unsigned (same bits; the kernels' gathers run faster)
        ip = a.indptr.astype(np.int32, copy=False).view(np.uint32)
        ix = a.indices.astype(np.int32, copy=False).view(np.uint32)
        dat = np.ascontiguousarray(a.data, dtype=float)
        b = np.ascontiguousarray(b, dtype=float)
        x0 = np.ascontiguousarray(x0, dtype=float)
        x, it, res, ok = K.amg_pcg(ip, ix, dat, b, x0, self.rtol, self.maxiter, self._packed,
                                   self._part(ip, ix, dat))
        if not ok and not rebuilt:
            self._rebuild(a)
            rebuilt = True
            x, it, res, ok = K.amg_pcg(ip, ix, dat, b, x0, self.rtol, self.maxiter,
                                       self._packed, self._part(ip, ix, dat))
        self._age += 1
        if rebuilt:
            self._base_iters = max(int(it), 1)
        elif self._base_iters is not None and it > 2 * self._base_iters + 2:
            self._age = self.reuse_steps   # rebuild next time
        return x, SolveInfo(int(it), float(res), bool(ok), rebuilt)
