"""Roll stiffness of the decay box in MPS water: the box held at a roll angle (all degrees of
freedom fixed), mean moment of the water about G over [t_from, t_end] against the exact
hydrostatic righting moment (buoyancy of the submerged polygon about G). Separates stiffness
from inertia when the decay periods differ between resolutions.

    OMP_NUM_THREADS=1 python cases/floating_box/roll_stiffness.py --dp 0.02 0.01 --angle 0.05
"""

from __future__ import annotations

import argparse

from common import RHO, G, run, table

from solvers.mps import polygon as P


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, nargs="+", default=[0.02, 0.01])
    ap.add_argument("--angle", type=float, default=0.05, help="rad")
    ap.add_argument("--t-end", type=float, default=0.6)
    ap.add_argument("--t-from", type=float, default=0.3)
    a = ap.parse_args()
    for dp in a.dp:
        tab = table(dp=dp, body={"angle": a.angle, "free_sway": False, "free_heave": False,
                                 "free_roll": False})
        res = run(tab, a.t_end, every=0.01)
        b = res["solver"].body
        sub = P.clip_below(b.vertices_now(), 0.0)
        area, c, _ = P.area_properties(sub)
        exact = (c[0] - b.xg[0]) * RHO * G * area
        sel = res["t"] >= a.t_from
        mom = res["body_moment"][sel]
        fz = res["body_force"][sel, 1]
        print(f"dp = {dp}: angle {a.angle} rad, moment {mom.mean():.4f} +- {mom.std():.4f} "
              f"N m/m (exact hydrostatic {exact:.4f}, ratio {mom.mean() / exact:.3f}); "
              f"F_z / (rho g A_sub) {fz.mean() / (RHO * G * area):.4f}; fluid inside "
              f"{int(res['body_fluid_inside'].max())}", flush=True)


if __name__ == "__main__":
    main()
