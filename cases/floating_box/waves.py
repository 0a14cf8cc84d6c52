"""The floating box in the seed paper's plunger waves, MPS only (the hybrid
case without the lower region): the upper table of ``case_paper_coarse.toml`` (or
``case_paper.toml`` with ``--full``) with a fixed bottom at z = -d instead of the matching
row (d rounded down to a multiple of dp: 0.24 m at dp = 20 mm).

Prints, over the last ``--periods`` wave periods: the amplitude and period of sway, heave and
roll (the period from the mean spacing of zero up-crossings about the mean), the largest
number of fluid particles on deck, the largest number inside the body at any output, and the
number of fluid particles and the fluid volume (count x dp^2) at the start and the end.

    OMP_NUM_THREADS=1 python cases/floating_box/waves.py --t-end 8
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from common import OUT, run, save, table


def upcross_period(t: np.ndarray, y: np.ndarray) -> float:
    y = y - y.mean()
    k = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    if len(k) < 2:
        return float("nan")
    tz = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    return float(np.mean(np.diff(tz)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=8.0)
    ap.add_argument("--periods", type=float, default=3.0)
    ap.add_argument("--full", action="store_true", help="dp = 5 mm (case_paper.toml)")
    ap.add_argument("--png", default="", help="write a snapshot around the body at the end")
    a = ap.parse_args()
    case = "case_paper.toml" if a.full else "case_paper_coarse.toml"
    tab = table(case, "upper", tank={"bottom": "wall"})
    tab.pop("matching", None)
    dp = tab["dp"]
    # a wall bottom puts the fluid rows at z = -depth + (k + 1/2) dp: keep the top row at
    # -dp/2 (as the matching row's lattice does) with a depth that is a multiple of dp
    tab["tank"]["depth"] = math.floor(tab["tank"]["depth"] / dp + 1e-9) * dp
    fb = max(v[1] for v in tab["body"]["polygon"])
    half_b = max(v[0] for v in tab["body"]["polygon"])
    res = run(tab, a.t_end, every=0.02, verbose=True)
    m = res["solver"]
    t = res["t"]
    T = tab["wavemaker"]["period"]
    last = t >= t[-1] - a.periods * T
    print(f"{case} with a wall at z = -{tab['tank']['depth']} m, dp = {dp} m, "
          f"{res['n_particles']} particles, {res['steps']} steps in {res['wall']:.0f} s")
    for k, scale, unit in (("body_sway", 1e3, "mm"), ("body_heave", 1e3, "mm"),
                           ("body_roll", 180 / math.pi, "deg")):
        y = res[k][last]
        print(f"  {k[5:]:5s}: mean {scale * y.mean():+7.2f} {unit}, amplitude (half range) "
              f"{scale * np.ptp(y) / 2:6.2f} {unit}, period {upcross_period(t[last], y):.3f} s "
              f"(wave period {T} s)")
    print(f"  fluid particles inside the body: max {int(res['body_fluid_inside'].max())} over "
          f"{len(t)} outputs (at {int(np.count_nonzero(res['body_fluid_inside']))} outputs), "
          f"deepest {res['body_fluid_depth'].max() / dp:.2f} dp inside the boundary (the wall "
          f"particles stand at 0.5 dp)")
    print(f"  fluid particles: {int(res['n_fluid'][0])} at the start, {int(res['n_fluid'][-1])} "
          f"at the end; volume {res['volume'][0]:.5f} -> {res['volume'][-1]:.5f} m^2/m")
    # water on deck at the end: fluid above the deck within the box's footprint (body frame)
    b = m.body
    c, sn = math.cos(b.theta), math.sin(b.theta)
    rel = m.pos[m.kind == 0] - b.xg
    xb = c * rel[:, 0] + sn * rel[:, 1] + b.qg[0]
    zb = -sn * rel[:, 0] + c * rel[:, 1] + b.qg[1]
    print(f"  fluid particles on deck at the end: "
          f"{int(np.count_nonzero((np.abs(xb) < half_b) & (zb > fb)))}")
    save(OUT / f"waves_dp{dp:g}.npz", res)
    if a.png:
        snapshot_png(m, a.png, fb)


def snapshot_png(m, path: str, fb: float) -> None:
    """Particles around the body at the end of the run: fluid (blue; on deck: dark blue), body
    (red), walls (grey)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    snap = m.snapshot()
    x, z = snap["points"].T
    xc = m.body.xg[0]
    near = np.abs(x - xc) < 0.6
    fig, ax = plt.subplots(figsize=(10, 4))
    fl = near & (snap["kind"] == 0)
    bd = near & (snap["body"] > 0)
    wl = near & (snap["kind"] > 0) & (snap["body"] == 0)
    ax.scatter(x[wl], z[wl], s=2, c="0.6")
    ax.scatter(x[fl], z[fl], s=3, c="tab:blue")
    ax.scatter(x[bd], z[bd], s=3, c="tab:red")
    v = m.body.vertices_now()
    ax.plot(*np.vstack([v, v[:1]]).T, "k-", lw=0.8)
    ax.set_aspect("equal")
    ax.set_title(f"t = {m.time:.2f} s, roll {math.degrees(m.body.theta):+.1f} deg "
                 f"(freeboard {fb} m)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
