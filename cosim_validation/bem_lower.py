"""The lower region of ``cases/bem_lower/case.toml`` driven by exact Dirichlet data: errors.

phi = cos(k x) on the matching line with k = m pi / L (m = 1..8) is an exact mode of the region
(walls and bottom impermeable): u_z = k tanh(k (h - d)) cos(k x), u_x = -k sin(k x) on z = -d.
The mode with the shared channel's wavelength (T = 1 s, h = 0.5 m: 1.42 m, m ~ 7) is included.

    python -m cosim_validation.bem_lower

It drives the solver itself rather than run a case file through ``cosim.run.Runner``: it sets
exact Dirichlet data on the matching line before each step, which a case file cannot state.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cosim import Interface
from cosim.config import build_settings, read_toml
from cosim.validate import Outcome
from cosim_validation import CASES
from solvers.bem import BEMSolver

MODES = (1, 2, 4, 7, 8)


def errors(modes: tuple[int, ...] = MODES) -> tuple[dict, list[dict]]:
    """The region's facts (``nodes``, ``line``, ``init`` seconds, ``length``) and per mode m
    the wavelength, the largest u_z error in the middle 80 % (absolute and relative to the
    amplitude), over the whole line, the largest u_x error and the step's time."""
    table = dict(read_toml(CASES / "bem_lower" / "case.toml")["solvers"]["lower"])
    table.pop("type")
    s = build_settings(BEMSolver.Settings, table)
    solver = BEMSolver(s, "lower")
    t = time.perf_counter()
    solver.initialize(0.0)
    t_init = time.perf_counter() - t
    it = solver.get_interface("matching")
    x = it.points[:, 0]
    h, d, L = s.depth, s.matching_depth, s.length
    mid = (x >= 0.1 * L) & (x <= 0.9 * L)
    rows = []
    for m in modes:
        k = m * np.pi / L
        solver.set_interface("matching", Interface(it.points, it.normals, {"phi": np.cos(k * x)}))
        t = time.perf_counter()
        solver.advance(0.01)
        t_step = time.perf_counter() - t
        out = solver.get_interface("matching")
        uz = k * np.tanh(k * (h - d)) * np.cos(k * x)
        ux = -k * np.sin(k * x)
        e_mid = float(np.abs(out["u_z"] - uz)[mid].max())
        rows.append({"m": m, "wavelength": 2 * L / m, "uz_mid": e_mid,
                     "uz_mid_rel": e_mid / float(np.abs(uz).max()),
                     "uz_all": float(np.abs(out["u_z"] - uz).max()),
                     "ux": float(np.abs(out["u_x"] - ux).max()), "step": t_step})
    facts = {"nodes": len(solver.mesh.nodes), "line": len(x), "init": t_init, "length": L,
             "depth": h, "matching_depth": d}
    return facts, rows


def check(quick: bool, plots: Path) -> Outcome:
    facts, rows = errors()
    r7 = next(r for r in rows if r["m"] == 7)
    figures = {f"m = {r['m']} ({r['wavelength']:.3f} m): u_z error mid 80 % / of amplitude; "
               "u_x error": f"{r['uz_mid']:.2e} m/s / {r['uz_mid_rel']:.1e}; {r['ux']:.1e} m/s"
               for r in rows}
    return Outcome(figures, r7["uz_mid_rel"] < 1e-3,
                   note=f"{facts['nodes']} nodes, {facts['line']} on the matching line")


def main() -> None:
    f, rows = errors()
    print(f"lower region [0, {f['length']}] x [-{f['depth']}, -{f['matching_depth']}] m: "
          f"{f['nodes']} nodes, {f['line']} on the matching line; initialize {f['init']:.3f} s")
    print(f"{'m':>3s} {'wavelength':>10s} {'max|u_z err| mid':>17s} {'rel':>9s} "
          f"{'max|u_z err| all':>17s} {'max|u_x err|':>13s} {'step [ms]':>9s}")
    for r in rows:
        print(f"{r['m']:3d} {r['wavelength']:10.3f} {r['uz_mid']:17.3e} {r['uz_mid_rel']:9.1e} "
              f"{r['uz_all']:17.3e} {r['ux']:13.3e} {1e3 * r['step']:9.3f}")


if __name__ == "__main__":
    main()
