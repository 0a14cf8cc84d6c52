"""Dense factorisations on one BLAS thread, so that a run's numbers do not depend on the thread
count.

OpenBLAS splits an LU factorisation (``getrf``) or an SVD between its threads in a way that
changes the last bits of the factors with the number of threads, and so does a thin matrix
product (a few dozen inner terms) such as the low-pass filter's, or a triangular solve with
many right-hand sides; matrix-vector products, triangular solves of one right-hand side and
dot products of vectors of a few thousand entries do not. The solvers and
transfers factorise rarely (the linear BEM once, the nonlinear BEM when its kept LU is renewed,
the MPS multigrid hierarchy every few steps, the low-pass filter once per set of points), so
they do it inside :func:`one_blas_thread` and keep the threads for everything else. One
process, ``--threads N`` for any N, and ``mpirun -n 2`` then give the same numbers to the last
bit.
"""

from __future__ import annotations

from typing import Any

_controller: Any = None


def one_blas_thread() -> Any:
    """A context manager under which BLAS and LAPACK run on one thread."""
    global _controller
    if _controller is None:
        # created at first use: by then numpy's and scipy's BLAS libraries are both loaded
        from threadpoolctl import ThreadpoolController

        _controller = ThreadpoolController()
    return _controller.limit(limits=1, user_api="blas")
