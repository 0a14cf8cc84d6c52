"""2D MPS particle solver (Koshizuka & Oka 1996) with a low-noise pressure formulation.

Plugin ``mps`` = :class:`MPSSolver`; settings :class:`Settings`. See ``solvers/mps/README.md``.
"""

from ._kernels import DUMMY, FLUID, GHOST, WALL
from .settings import Settings
from .solver import MPSSolver

# FLUID, WALL, DUMMY, GHOST: the values of ``MPSSolver.kind`` (particle kinds).
__all__ = ["DUMMY", "FLUID", "GHOST", "WALL", "MPSSolver", "Settings"]
