"""cosim: hybrid simulation of waves and floating bodies.

A particle method (MPS) for the nonlinear flow near the free surface and bodies, a boundary
element method (BEM) for the linear flow below, coupled on a matching boundary
(Sueyoshi, Kihara & Kashiwagi 2007).
"""

import os as _os

# numba's threads and OpenBLAS's take turns on the same cores (the MPS kernels, then a BEM
# solve). After each call OpenBLAS's idle threads spin for 2^28 cycles (~0.1 s) by default and
# take the cores from numba: case (b) of the wave channel at dp 5 mm ran 208 instead of 70 ms
# per sub-step with numba and BLAS on 2 threads. 2^4 cycles: they sleep almost at once. Read
# when OpenBLAS loads, so this only acts if numpy is not imported yet (as under `cosim run`).
_os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")

from .errors import CosimError, CouplingError, RankLost, SettingsError, SolverDiverged, Stopped
from .interface import Interface
from .results import Run, Series, Snapshot, open_run
from .solver import Boundary, Solver, State

__version__ = "0.1.0"

__all__ = [
    "Boundary",
    "CosimError",
    "CouplingError",
    "Interface",
    "RankLost",
    "Run",
    "Series",
    "SettingsError",
    "Snapshot",
    "Solver",
    "SolverDiverged",
    "State",
    "Stopped",
    "__version__",
    "open_run",
]
