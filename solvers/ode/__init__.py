"""A small analytic test solver: one block of a linear ODE system ``dX/dt = A X``.

Two (or more) ``ode`` solvers each own some components of X and see the others' only through the
boundary "link". Coupled, they reproduce the monolithic system; its exact solution is
``X(t) = expm(A t) X0``. With ``method = "implicit_euler"`` each block solves
``(I - dt A_oo) x_o^{n+1} = x_o^n + dt A_oc x_c``; when the coupling iterates to convergence,
x_c is the other block's value at t^{n+1} and the pair reproduces the monolithic backward-Euler
step exactly. Used to verify the coupling schemes, the output, checkpoints and the MPI transport;
not physics.
"""

from __future__ import annotations

import math
import time as _time
from typing import Literal

import numpy as np

from cosim.config import param, settings_class
from cosim.errors import SettingsError, SolverDiverged
from cosim.interface import Interface
from cosim.solver import Boundary, Solver

__all__ = ["ODESolver", "ODESettings"]


@settings_class
class ODESettings:
    matrix: tuple[tuple[float, ...], ...] = param(doc="the full system matrix A (m x m), 1/s")
    x0: tuple[float, ...] = param(doc="initial value of the full state X (length m)")
    own: tuple[int, ...] = param(doc="indices of the components this solver owns", min_len=1)
    method: Literal["explicit_euler", "implicit_euler"] = param(
        "implicit_euler", doc="time discretisation of the own block"
    )
    fail_at: float = param(
        math.inf,
        doc="raise SolverDiverged when advancing past this time (s); "
        "a fault-injection hook for tests",
    )
    sleep: float = param(0.0, ge=0.0, unit="s", doc="wall time to sleep per step (for tests)")
    crash_at: float = param(math.inf, doc="raise a plain RuntimeError past this time (s) (tests)")

    def check(self) -> None:
        m = len(self.x0)
        if len(self.matrix) != m or any(len(row) != m for row in self.matrix):
            raise SettingsError(f"must be a {m} x {m} table of numbers (x0 has {m})", key="matrix")
        if len(set(self.own)) != len(self.own) or any(not 0 <= i < m for i in self.own):
            raise SettingsError(f"must be distinct indices in 0..{m - 1}", key="own")


class ODESolver(Solver):
    """One block of ``dX/dt = A X``; boundary "link" provides/accepts field ``x``."""

    Settings = ODESettings
    version = "1"

    def __init__(self, settings: ODESettings, name: str = "") -> None:
        super().__init__(settings, name)
        a = np.array(settings.matrix, dtype=float)
        m = a.shape[0]
        self._own = np.array(settings.own, dtype=int)
        self._other = np.array([i for i in range(m) if i not in set(settings.own)], dtype=int)
        self._a_oo = a[np.ix_(self._own, self._own)]
        self._a_oc = a[np.ix_(self._own, self._other)]
        self._x = np.zeros(self._own.size)
        self._xc = np.zeros(self._other.size)

    def initialize(self, t0: float) -> None:
        x0 = np.array(self.settings.x0, dtype=float)
        self._x = x0[self._own].copy()
        self._xc = x0[self._other].copy()
        self.time = t0

    def boundaries(self) -> dict[str, Boundary]:
        return {"link": Boundary("link", provides=("x",), accepts=("x",))}

    def get_interface(self, name: str) -> Interface:
        self._boundary(name)
        pts = np.column_stack([self._own.astype(float), np.zeros(self._own.size)])
        return Interface(pts, np.zeros_like(pts), {"x": self._x.copy()}, self.time)

    def set_interface(self, name: str, interface: Interface) -> None:
        self._boundary(name)
        x = interface["x"]
        if x.shape != self._xc.shape:
            raise ValueError(f"expected {self._xc.size} values, got {x.size}")
        self._xc = x.copy()

    def advance(self, dt: float) -> None:
        s = self.settings
        if self.time + dt > s.crash_at:
            raise RuntimeError(f"injected crash in solver '{self.name}' at t = {self.time + dt}")
        if self.time + dt > s.fail_at:
            raise SolverDiverged(
                "injected failure (fail_at)", solver=self.name, time=self.time + dt
            )
        if s.sleep:
            _time.sleep(s.sleep)
        rhs_c = self._a_oc @ self._xc
        if s.method == "explicit_euler":
            self._x = self._x + dt * (self._a_oo @ self._x + rhs_c)
        else:
            lhs = np.eye(self._own.size) - dt * self._a_oo
            self._x = np.linalg.solve(lhs, self._x + dt * rhs_c)
        self.time += dt
        if not np.all(np.isfinite(self._x)):
            raise SolverDiverged("state is not finite", solver=self.name, time=self.time)

    def save_state(self) -> dict:
        return {"time": self.time, "x": self._x.copy(), "xc": self._xc.copy()}

    def restore_state(self, state: dict) -> None:
        self.time = float(state["time"])
        self._x = np.array(state["x"], dtype=float)
        self._xc = np.array(state["xc"], dtype=float)

    def snapshot(self) -> dict[str, np.ndarray]:
        pts = np.column_stack([self._own.astype(float), self._x])
        return {"points": pts, "x": self._x.copy()}

    def series(self) -> dict[str, float | np.ndarray]:
        return {"x": self._x.copy(), "norm": float(np.linalg.norm(self._x))}

    def field_info(self) -> dict[str, tuple[str, str]]:
        return {"x": ("1", "the components of the state X this solver owns (dimensionless)"),
                "norm": ("1", "Euclidean norm of the owned components of X")}
