"""Wall time of one case run three ways: one process, two MPI ranks with the serial scheme,
two ranks with the parallel scheme.

    python benchmarks/two_ranks.py [CASE.toml] [--repeat 2] [--t-end T]

Prints the wall time of each (best and median of ``--repeat`` interleaved rounds), the
ratio to the single process, and whether the two-rank serial run wrote the same numbers as
the single process. Every run uses one numba/BLAS thread per rank (``--threads 1``):
bit-for-bit equality needs equal thread counts (threaded BLAS reductions may add in another
order), and two ranks on 2 cores then do not oversubscribe.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "cases" / "wave_channel" / "demo.toml"


def mpirun() -> str:
    here = Path(sys.executable).parent / "mpirun"
    return str(here) if here.exists() else "mpirun"


def run(cmd: list[str]) -> float:
    start = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{r.stderr}")
    return wall


def with_scheme(case: Path, scheme: str, tmp: Path, t_end: float | None = None) -> Path:
    text = case.read_text()
    if t_end is not None:
        text = re.sub(r"^t_end\s*=.*$", f"t_end = {t_end}", text, count=1, flags=re.M)
    if re.search(r"^\s*scheme\s*=", text, re.M):
        text = re.sub(r'^(\s*scheme\s*=\s*)"[a-z]+"', rf'\1"{scheme}"', text, flags=re.M)
    else:
        text = text.replace("[coupling]", f'[coupling]\nscheme = "{scheme}"', 1)
    out = tmp / f"{case.stem}_{scheme}.toml"
    out.write_text(text)
    return out


def same(a: Path, b: Path) -> bool:
    def data(p: Path) -> dict:
        d: dict = {}
        with h5py.File(p, "r") as f:
            f.visititems(lambda n, o: d.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset)
                         and not n.startswith("meta") else None)
        return d

    da, db = data(a), data(b)
    def eq(a, b) -> bool:  # NaN marks probes a record did not have
        nan = getattr(a, "dtype", None) is not None and a.dtype.kind == "f"
        return np.array_equal(a, b, equal_nan=nan)

    return sorted(da) == sorted(db) and all(eq(da[k], db[k]) for k in da)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", nargs="?", default=str(DEFAULT))
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--t-end", type=float, help="cut the case to this simulated time (s)")
    args = ap.parse_args()
    case = Path(args.case)
    cosim = [sys.executable, "-m", "cosim", "run", "-q", "--threads", "1", "--overwrite"]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        serial_case = with_scheme(case, "serial", tmp, args.t_end)
        parallel_case = with_scheme(case, "parallel", tmp, args.t_end)
        runs = {
            "1 process, serial scheme": [*cosim, str(serial_case), "-o", str(tmp / "one.h5")],
            "2 ranks, serial scheme": [mpirun(), "-n", "2", *cosim, str(serial_case), "-o",
                                       str(tmp / "two.h5")],
            "2 ranks, parallel scheme": [mpirun(), "-n", "2", *cosim, str(parallel_case), "-o",
                                         str(tmp / "par.h5")],
        }
        # Interleave the repeats (one of each kind per round) so that a slow spell on a shared
        # machine falls on every kind alike rather than on one of them.
        walls: dict[str, list[float]] = {k: [] for k in runs}
        for _ in range(args.repeat):
            for k, c in runs.items():
                walls[k].append(run(c))
        best = {k: min(w) for k, w in walls.items()}
        median = {k: float(np.median(w)) for k, w in walls.items()}
        key = "1 process, serial scheme"
        print(f"case: {case}   ({args.repeat} interleaved rounds)")
        for k in runs:
            print(f"  {k:26s} best {best[k]:8.2f} s  ratio {best[k] / best[key]:5.3f}   "
                  f"median {median[k]:8.2f} s  ratio {median[k] / median[key]:5.3f}")
        ratios = [w / o for w, o in zip(walls["2 ranks, serial scheme"], walls[key], strict=True)]
        print("  per-round ratio, 2 ranks serial / 1 process: "
              + " ".join(f"{r:.3f}" for r in ratios))
        print(f"  two-rank serial output identical to one process: "
              f"{same(tmp / 'one.h5', tmp / 'two.h5')}")


if __name__ == "__main__":
    main()
