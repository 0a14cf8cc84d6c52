"""The coupling schemes on a linear ODE system split between two solvers (``solvers.ode``):
explicit serial and parallel coupling against the exact solution (fitted order in the coupling
step), implicit coupling against the monolithic backward-Euler step, Aitken against constant
relaxation. The same set-up as ``tests/verification/test_coupling_ode.py``.

    python -m cosim_validation.coupling
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.linalg

from cosim.coupling import Coupling, CouplingSettings, Exchange
from cosim.validate import Outcome
from solvers.ode import ODESettings, ODESolver

A = ((-1.0, 2.0, 0.0), (-2.0, -1.0, 1.0), (0.5, -1.0, -2.0))
X0 = (1.0, 0.0, 0.5)


def pair(method: str = "implicit_euler", **coupling) -> Coupling:
    """The system dx/dt = A x with x[0] in solver a and x[1:] in solver b, coupled."""
    a = ODESolver(ODESettings(matrix=A, x0=X0, own=(0,), method=method), "a")
    b = ODESolver(ODESettings(matrix=A, x0=X0, own=(1, 2), method=method), "b")
    ex = [Exchange(("a", "link"), ("b", "link")), Exchange(("b", "link"), ("a", "link"))]
    c = Coupling({"a": a, "b": b}, ex, CouplingSettings(**coupling))
    c.initialize(0.0)
    return c


def state(c: Coupling) -> np.ndarray:
    return np.r_[c.solvers["a"].save_state()["x"], c.solvers["b"].save_state()["x"]]


def explicit_order(scheme: str, method: str, t_end: float = 1.0,
                   steps: tuple[int, ...] = (25, 50, 100, 200)) -> float:
    """Fitted order of the error at t_end in the coupling step."""
    exact = scipy.linalg.expm(np.array(A) * t_end) @ np.array(X0)
    errors = []
    for n in steps:
        c = pair(method, scheme=scheme)
        for _ in range(n):
            c.advance(t_end / n)
        errors.append(np.linalg.norm(state(c) - exact))
    return float(-np.polyfit(np.log(steps), np.log(errors), 1)[0])


def implicit_against_monolithic(relaxation: str, dt: float = 0.05,
                                steps: int = 10) -> tuple[float, int]:
    """Largest difference from the monolithic backward-Euler steps, and the iterations of
    the first step (iterations to 1e-15)."""
    c = pair(scheme="implicit", relaxation=relaxation, omega=0.5, tolerance=1e-15,
             absolute_tolerance=0.0, max_iterations=300)
    x = np.array(X0)
    m = np.eye(3) - dt * np.array(A)
    worst, first = 0.0, 0
    for k in range(steps):
        c.advance(dt)
        x = np.linalg.solve(m, x)
        worst = max(worst, float(np.abs(state(c) - x).max()))
        if k == 0:
            first = c.last_report.iterations
    return worst, first


def check(quick: bool, plots: Path) -> Outcome:
    orders = {(s, m): explicit_order(s, m) for s in ("serial", "parallel")
              for m in ("explicit_euler", "implicit_euler")}
    diffs = {r: implicit_against_monolithic(r) for r in ("constant", "aitken")}
    figures = {f"explicit coupling order, {s}, {m}": f"{o:.3f}" for (s, m), o in orders.items()}
    for r, (d, it) in diffs.items():
        figures[f"implicit, {r} relaxation: max difference from monolithic; iterations"] = (
            f"{d:.1e}; {it}")
    ok = (all(0.9 <= o <= 1.1 for o in orders.values())
          and all(d <= 1e-10 for d, _ in diffs.values())
          and diffs["aitken"][1] < diffs["constant"][1] / 2)
    return Outcome(figures, ok, note="coupling steps 1/25 ... 1/200 to t = 1; 10 implicit "
                   "steps of 0.05")


def main() -> None:
    out = check(False, Path("."))
    for k, v in out.figures.items():
        print(f"{k}: {v}")
    print("PASS" if out.passed else "FAIL")


if __name__ == "__main__":
    main()
