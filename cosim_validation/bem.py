"""The linear BEM's convergence study (``solvers.bem.validate``) as a report check: fitted
orders on the rectangle's Neumann sides and at the corners for the harmonic functions."""

from __future__ import annotations

from pathlib import Path

from cosim.validate import Outcome
from solvers.bem import validate as V


def check(quick: bool, plots: Path) -> Outcome:
    n = (20, 40, 80) if quick else (20, 40, 80, 160, 320)
    spacings = [V.LENGTH / k for k in n]
    figures, ok = {}, True
    for name, func in V.harmonic_functions().items():
        rows, orders = V.study(func, spacings, corner="continuity")
        sides = [k for k in orders if k not in ("corner max", "top rms", "interior phi",
                                                "interior u")]
        if name == "linear":
            worst = max(max(r[k] for k in orders) for r in rows)
            figures["linear field: largest error"] = f"{worst:.1e}"
            ok &= worst < 1e-11
            continue
        side = [orders[k] for k in sides]
        figures[f"{name}: orders on the sides (mid 80 %); at the corners"] = (
            f"{min(side):.2f}-{max(side):.2f}; {orders['corner max']:.2f}")
        ok &= all(1.8 <= o <= 2.3 for o in side)
    return Outcome(figures, ok, note=f"spacing 1/{n[0]} ... 1/{n[-1]}, corner = 'continuity'")
