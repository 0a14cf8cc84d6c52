"""The floating box in the hybrid MPS–BEM channel's waves, coarse.

``cases/floating_box/case_paper_coarse.toml`` (dp = 20 mm, matching line at d = 0.25 m, plunger
T = 1.0 s), cut to a 2.6 m channel (damping zone on [1.9, 2.6] m) with the box at x = 1.2 m so
that the first waves reach it within the 2 s of the test. Checked at every coupling step:

* no fluid particle *through* the body's wall layer: a fluid centre inside the polygon less
  than dp/2 deep is one pressed against the wall layer (which stands dp/2 inside the
  boundary; the full coarse run had one, 0.02 dp deep, at 2 of 376 outputs); deeper is a
  particle that went through the body's boundary, which must never happen;
* the number of fluid particles never changes (a particle carried out of the MPS domain, e.g.
  through a deforming matching row, ends a hybrid run);
* the body answers the waves: the roll range over the run exceeds 1 deg and the heave range
  exceeds 3 mm (measured: see the assertion message; at rest both are ~0 — a body the waves
  do not load, or a broken load, fails here).

The full runs and their figures: cases/floating_box/README.md, docs/validation.md
("Floating body").
"""

import tomllib
from pathlib import Path

import numpy as np

from cosim.case import case_from_dict

CASE = Path(__file__).resolve().parents[2] / "cases" / "floating_box" / "case_paper_coarse.toml"


def test_floating_box_in_hybrid_waves_coarse():
    data = tomllib.loads(CASE.read_text())
    up, lo = data["solvers"]["upper"], data["solvers"]["lower"]
    up["tank"]["length"] = lo["length"] = 2.6
    up["damping"] = {"x_start": 1.9, "x_end": 2.6, "strength": 10.0}
    up["body"]["position"] = [1.2, 0.0]
    up["gauges"] = [1.0]
    data["case"]["t_end"] = 2.0
    case = case_from_dict(data, "floating box, hybrid, coarse")
    cpl = case.build()
    cpl.initialize(0.0)
    mps = cpl.solvers["upper"]
    dp = mps.settings.dp
    n0 = int(mps.series()["n_fluid"])
    depth_max, n_inside_max, n_min, n_max = 0.0, 0, n0, n0
    heave, roll = [], []
    for _ in range(case.case.n_steps):
        cpl.advance(case.case.dt)
        s = mps.series()
        depth_max = max(depth_max, s["body_fluid_depth"])
        n_inside_max = max(n_inside_max, int(s["body_fluid_inside"]))
        n_min, n_max = min(n_min, int(s["n_fluid"])), max(n_max, int(s["n_fluid"]))
        heave.append(s["body_heave"])
        roll.append(s["body_roll"])
    msg = (f"fluid {n0} at the start, {n_min}..{n_max}; inside the polygon at most "
           f"{n_inside_max}, deepest {depth_max / dp:.2f} dp; heave range "
           f"{1e3 * np.ptp(heave):.1f} mm, roll range {np.degrees(np.ptp(roll)):.2f} deg")
    print(msg)
    assert n_min == n0 == n_max, msg
    assert depth_max < 0.5 * dp, msg
    assert np.ptp(heave) > 0.003, msg
    assert np.degrees(np.ptp(roll)) > 1.0, msg
