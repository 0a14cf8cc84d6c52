"""Plot the floating box's sway, heave, roll, force and moment from the runs of
still_water.py / free_decay.py (their .npz files under out/), and a snapshot of the particles
with the body marked when one was stored.

    python cases/floating_box/plot.py cases/floating_box/out/decay_roll_dp0.02.npz --png roll.png
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--png", default="floating_box.png")
    a = ap.parse_args()
    fig, ax = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
    for f in a.files:
        d = np.load(f)
        t = d["t"]
        lab = f.rsplit("/", 1)[-1].removesuffix(".npz")
        ax[0].plot(t, 1e3 * d["body_sway"], label=lab)
        ax[1].plot(t, 1e3 * d["body_heave"])
        ax[2].plot(t, np.degrees(d["body_roll"]))
        ax[3].plot(t, d["body_force"][:, 0], label=f"{lab} F_x")
        ax[3].plot(t, d["body_force"][:, 1], "--", label=f"{lab} F_z")
        ax[4].plot(t, d["body_moment"])
    for x, y in zip(ax, ("sway (mm)", "heave (mm)", "roll (deg)", "force (N/m)",
                         "moment about G (N m/m)"), strict=True):
        x.set_ylabel(y)
        x.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    ax[3].legend(fontsize=7)
    ax[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(a.png, dpi=90)
    print(f"wrote {a.png}")


if __name__ == "__main__":
    main()
