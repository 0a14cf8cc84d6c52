"""PNG plots of a run file: every solver's time series, its snapshots, the coupling fields.

matplotlib is imported here only (``cosim plot``); nothing else in cosim needs it. The file may
belong to a run that is still writing it: a record being written has grown some datasets of its
group and not yet the others, so every group is read up to its last complete record.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .errors import SettingsError


def _open(path: Path) -> h5py.File:
    if not path.exists():
        raise SettingsError("file not found", source=str(path))
    try:
        from .io.hdf5 import open_run_file

        return open_run_file(path, "r", attempts=3)
    except OSError as exc:
        raise SettingsError(f"not a readable HDF5 run file ({exc})", source=str(path)) from None


def plot_run(path: Path, outdir: Path | None = None, max_snapshots: int = 4) -> list[Path]:
    """Write PNGs for the run file ``path`` into ``outdir`` (default ``<stem>_plots``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = outdir or path.with_name(path.stem + "_plots")
    outdir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with _open(path) as f:
        if "meta" not in f:
            raise SettingsError("not a cosim run file (no /meta)", source=str(path))
        from .io.hdf5 import complete_lengths

        lengths = complete_lengths(f)

        def read(ds) -> np.ndarray:
            """A growable dataset up to its group's last complete record."""
            return ds[: lengths.get(ds.name.lstrip("/"), ds.shape[0])]

        for solver in f:
            if solver in ("meta", "coupling"):
                continue
            g = f[solver]
            if "series" in g:
                s = g["series"]
                t = read(s["time"])
                names = [k for k in s if k != "time"]
                if names and len(t):
                    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names)),
                                             sharex=True, squeeze=False)
                    for ax, k in zip(axes[:, 0], names, strict=True):
                        v = read(s[k])
                        ax.plot(t, v.reshape(len(t), -1))
                        ax.set_ylabel(k)
                        ax.grid(alpha=0.3)
                    axes[-1, 0].set_xlabel("t (s)")
                    fig.suptitle(f"{solver}: time series")
                    fig.tight_layout()
                    written.append(_save(fig, outdir / f"{solver}_series.png"))
            if "snapshots" in g:
                s = g["snapshots"]
                times, off = read(s["time"]), read(s["offset"])
                fields = [k for k in s if k not in ("time", "offset", "points")]
                colour = "p" if "p" in fields else (fields[0] if fields else None)
                if len(times) == 0:
                    continue
                picks = np.unique(np.linspace(0, len(times) - 1, min(max_snapshots, len(times)))
                                  .round().astype(int))
                fig, axes = plt.subplots(len(picks), 1, figsize=(10, 2.6 * len(picks)),
                                         squeeze=False)
                for ax, i in zip(axes[:, 0], picks, strict=True):
                    pts = s["points"][off[i]:off[i + 1]]
                    c = s[colour][off[i]:off[i + 1]] if colour else None
                    sc = ax.scatter(pts[:, 0], pts[:, 1], c=c, s=2, cmap="viridis")
                    if colour:
                        fig.colorbar(sc, ax=ax, label=colour)
                    ax.set_title(f"t = {times[i]:.3f} s", fontsize=9)
                    span = np.ptp(pts, axis=0) if len(pts) else np.ones(2)
                    if span[0] <= 4 * max(span[1], 1e-12):  # a long thin tank: let z stretch
                        ax.set_aspect("equal", adjustable="datalim")
                    ax.set_ylabel("z (m)")
                axes[-1, 0].set_xlabel("x (m)")
                fig.suptitle(f"{solver}: snapshots")
                fig.tight_layout()
                written.append(_save(fig, outdir / f"{solver}_snapshots.png"))
        if "coupling" in f:
            for label in f["coupling"]:
                if label == "steps":
                    continue
                g = f["coupling"][label]
                t = read(g["time"])
                pts = read(g["points"])
                fields = [k for k in g if k not in ("time", "points")]
                if not fields or len(t) == 0:
                    continue
                fig, axes = plt.subplots(len(fields), 2, figsize=(11, 2.4 * len(fields)),
                                         squeeze=False)
                for row, k in enumerate(fields):
                    v = read(g[k])
                    if v.ndim == 2:
                        axes[row, 0].plot(pts[-1][:, 0], v[-1])
                        axes[row, 0].set_xlabel("x (m) at the last record")
                        axes[row, 1].plot(t, v.mean(axis=1), label="mean")
                        axes[row, 1].plot(t, v[:, v.shape[1] // 2], label="middle point")
                        axes[row, 1].legend(fontsize=7)
                    else:
                        axes[row, 1].plot(t, v)
                        axes[row, 0].axis("off")
                    axes[row, 0].set_ylabel(k)
                    axes[row, 1].set_xlabel("t (s)")
                fig.suptitle(f"exchange {label.replace('|', '/')}")
                fig.tight_layout()
                safe = label.replace("|", "_").replace(">", "").replace(".", "_")
                written.append(_save(fig, outdir / f"coupling_{safe}.png"))
    return written


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
