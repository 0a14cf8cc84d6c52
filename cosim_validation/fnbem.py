"""The fully nonlinear BEM's checks (``solvers.fnbem.validate``) as a report check: sloshing
period error and its order, volume and energy drift over 10 periods, plunger wavelength."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.validate import Outcome
from solvers.fnbem import validate as V


def check(quick: bool, plots: Path) -> Outcome:
    sizes = (20, 40, 80) if quick else (20, 40, 80, 160)
    errs = [V.sloshing(1, nf, periods=3)["period_error"] for nf in sizes]
    order = V.convergence_order(1.0 / np.array(sizes), np.array(errs))
    long = V.sloshing(1, 40 if quick else 80, ka=0.01, periods=10, steps_per_period=50)
    pl = V.plunger(free_surface=100 if quick else 150)
    figures = {
        f"sloshing mode 1 period error, {'/'.join(map(str, sizes))} elements": " / ".join(
            f"{e:+.1e}" for e in errs),
        "fitted order": f"{order:.2f}",
        "10 periods, ka = 0.01: volume drift / (a L); energy drift": (
            f"{long['volume_drift']:.1e}; {long['energy_drift']:.1e}"),
        "plunger T = 1 s: wavelength against linear": (
            f"{pl['wavelength']:.3f} m ({100 * pl['error']:+.2f} %), "
            f"H = {100 * pl['height']:.1f} cm"),
    }
    ok = (abs(errs[-1]) < 1e-3 and order > 1.5 and long["volume_drift"] < 2e-5
          and long["energy_drift"] < 1e-4 and abs(pl["error"]) < 0.02)
    return Outcome(figures, ok, note=("coarse: " if quick else "") + f"{sizes[-1]} surface "
                   f"elements finest; plunger {100 if quick else 150} surface elements")
