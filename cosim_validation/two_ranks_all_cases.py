"""Every shipped case file, one process against ``mpirun -n 2``: the same run file, bit for bit.

Each case runs ``--steps`` coupling steps (default 3, output every step) with ``cosim run``
and with ``mpirun -n 2 cosim run``; every dataset of the two run files (but the status) must be
equal to the last bit. A one-solver case leaves rank 1 without a solver, which must not change
the file either::

    python -m cosim_validation.two_ranks_all_cases [--steps 3] [CASE.toml ...]

Prints one line per case (exit statuses, equal or the first dataset that differs, seconds) and
exits with 1 if any case fails or differs.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import h5py
import numpy as np

from cosim_validation import CASES


def datasets(path: Path) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset)
                     else None)
    return out


def first_difference(a: Path, b: Path) -> str | None:
    """The first dataset (but /meta/status) that differs between two run files, or None."""
    da, db = datasets(a), datasets(b)
    if sorted(da) != sorted(db):
        return f"datasets {sorted(set(da) ^ set(db))[:3]}"
    for k in sorted(da):
        if k == "meta/status":
            continue
        x, y = da[k], db[k]
        nan = getattr(x, "dtype", None) is not None and x.dtype.kind == "f"
        if np.shape(x) != np.shape(y) or not np.array_equal(x, y, equal_nan=nan):
            return k
    return None


def compare(case: Path, steps: int, tmp: Path, mpirun: str) -> tuple[bool, str]:
    top = tomllib.loads(case.read_text())["case"]
    t_end = top.get("t_start", 0.0) + steps * top["dt"]
    args = ["run", str(case), "--t-end", repr(t_end), "--set", "output.interval=0", "-q",
            "--overwrite"]
    cosim = [sys.executable, "-m", "cosim"]
    one, two = tmp / f"{case.stem}.one.h5", tmp / f"{case.stem}.two.h5"
    r1 = subprocess.run([*cosim, *args, "-o", str(one)], capture_output=True, text=True)
    r2 = subprocess.run([mpirun, "-n", "2", *cosim, *args, "-o", str(two)], capture_output=True,
                        text=True)
    if r1.returncode or r2.returncode:
        err = (r1.stderr or r2.stderr).strip().splitlines()
        return False, f"exit {r1.returncode} / {r2.returncode}: {err[-1] if err else ''}"
    diff = first_difference(one, two)
    return diff is None, "equal" if diff is None else f"differs in {diff}"


QUICK = ("bem_lower/case.toml", "wave_channel/case_a_coarse.toml", "wave_channel/demo.toml",
         "wave_channel/demo_mps.toml")
"""The cases of ``--quick``: a lone BEM, a lone MPS (rank 1 idle) and both hybrids."""


def check(quick: bool, plots: Path):
    """The report's figure: how many case files give one process's bits under two ranks."""
    from cosim.validate import Outcome

    mpirun = shutil.which("mpirun") or shutil.which("mpiexec")
    if mpirun is None:
        return Outcome({"mpirun": "not found"}, None)
    cases = [CASES / c for c in QUICK] if quick else sorted(CASES.glob("*/*.toml"))
    figures, ok = {}, True
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            same, what = compare(case, 3, Path(tmp), mpirun)
            figures[str(case.relative_to(CASES))] = what
            ok &= same
    return Outcome(figures, ok, note=f"{len(cases)} case files, 3 coupling steps each")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", type=Path, help="case files (default: all shipped)")
    ap.add_argument("--steps", type=int, default=3, help="coupling steps of each case")
    args = ap.parse_args(argv)
    mpirun = shutil.which("mpirun") or shutil.which("mpiexec")
    if mpirun is None:
        print("two_ranks_all_cases: no mpirun on the PATH (pip install -e '.[mpi]')",
              file=sys.stderr)
        return 2
    cases = args.cases or sorted(CASES.glob("*/*.toml"))
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            start = time.perf_counter()
            ok, what = compare(case, args.steps, Path(tmp), mpirun)
            bad += not ok
            name = case.relative_to(CASES.parent) if case.is_relative_to(CASES.parent) else case
            print(f"{name}: {what} ({time.perf_counter() - start:.0f} s)", flush=True)
    print(f"{len(cases) - bad} of {len(cases)} cases equal under mpirun -n 2")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
