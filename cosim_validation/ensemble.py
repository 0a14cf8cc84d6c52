"""Ensemble of the coarse hybrid channel against the fully nonlinear BEM at t = 3 s.

A particle run of this channel is chaotic: nudging the fluid's start by 1e-6 dp moves the
free-surface RMS difference at t = 3 s by 1.5-1.7 points of the wave height. So
one run is one draw, and two settings can only be told apart by the means of several. This
runs ``cases/wave_channel/demo_mps.toml`` (MPS above z = -0.15 m, dp 20 mm, linear BEM below;
``--full-depth``: MPS over the whole depth, as ``hybrid_speed.py``) with the MPS's ``jitter`` and
``seed`` 1..N, and prints each run's RMS difference from the reference over x in [0.5, 1.5] m
(as tests/verification/test_hybrid_mps_channel.py measures it, in % of the reference's wave
height there), then the mean, its standard error and the range.

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python -m cosim_validation.ensemble --seeds 8
    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python -m cosim_validation.ensemble --seeds 8 \\
        --set '{"shifting": 0.05, "shifting_scale": "displacement"}'
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

import numpy as np

from cosim.case import case_from_dict
from cosim.errors import CosimError
from cosim.validate import Outcome
from cosim_validation import CASES, run_case
from cosim_validation.hybrid_speed import full_depth_variant
from cosim_validation.wave_channel import fnbem_profile

T_END = 3.0
XS = np.arange(0.5, 1.5, 0.01)


def reference_profile() -> np.ndarray:
    """The fully nonlinear BEM channel's free surface at T_END over XS."""
    data = tomllib.loads((CASES / "fnbem_channel" / "case.toml").read_text())
    data["case"]["t_end"] = T_END
    cpl = run_case(data, "fnbem_channel")
    return fnbem_profile(cpl.solvers["reference"].snapshot(), XS)


def merge(table: dict, settings: dict) -> None:
    """Put ``settings`` into a solver table, key by key into its sub-tables (so that
    '{"matching": {"near_row_shifting": true}}' keeps the case's other matching keys)."""
    for key, value in settings.items():
        if isinstance(value, dict) and isinstance(table.get(key), dict):
            merge(table[key], value)
        else:
            table[key] = value


def member_case(seed: int, jitter: float, settings: dict, full_depth: bool) -> dict:
    """The case (a dict) of one ensemble member."""
    data = tomllib.loads((CASES / "wave_channel" / "demo_mps.toml").read_text())
    data["case"]["t_end"] = T_END
    if full_depth:
        data = full_depth_variant(data)
    merge(data["solvers"]["upper"], {**settings, "jitter": jitter, "seed": seed})
    return data


def member(seed: int, jitter: float, settings: dict, full_depth: bool, ref: np.ndarray) -> float:
    """RMS difference (fraction of the reference's wave height) of one ensemble member."""
    up = run_case(member_case(seed, jitter, settings, full_depth), f"seed {seed}").solvers["upper"]
    eta = np.array([up.surface_elevation(x) for x in XS])
    ok = np.isfinite(eta)
    return float(np.sqrt(np.mean((eta[ok] - ref[ok]) ** 2)) / (ref.max() - ref.min()))


def check(quick: bool, plots: Path) -> Outcome:
    """Six seeds of the hybrid and of the MPS over the full depth (about 7 min each
    ensemble); the hybrid's mean within 3 points of the full-depth mean."""
    ref = reference_profile()
    means = {}
    out = {}
    for full in (False, True):
        r = 100 * np.array([member(s, 1e-6, {}, full, ref) for s in range(1, 7)])
        means[full] = r.mean()
        out[f"{'MPS over the full depth' if full else 'hybrid'}: mean +- standard error; "
            "range"] = (f"{r.mean():.2f} +- {r.std(ddof=1) / np.sqrt(r.size):.2f} %; "
                        f"{r.min():.2f}-{r.max():.2f} %")
    return Outcome(out, abs(means[False] - means[True]) <= 3.0,
                   note="demo_mps.toml, 6 seeds of jitter 1e-6 dp, RMS at t = 3 s")

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8, help="members, seeds 1..N (>= 2)")
    ap.add_argument("--jitter", type=float, default=1e-6, help="start displacement / dp")
    ap.add_argument("--full-depth", action="store_true", help="MPS over the whole depth")
    ap.add_argument("--set", default="{}", help="MPS settings as JSON, e.g. "
                    "'{\"shifting\": 0.05}'")
    a = ap.parse_args(argv)
    if a.seeds < 2:
        ap.error(f"--seeds {a.seeds}: at least 2 members for a standard error")
    try:
        settings = json.loads(a.set)
    except json.JSONDecodeError as exc:
        ap.error(f"--set: not JSON ({exc})")
    try:   # a bad --set key or value: say which, before any run, no traceback
        case_from_dict(member_case(1, a.jitter, settings, a.full_depth), "ensemble").build()
    except CosimError as exc:
        print(f"cosim_validation.ensemble: --set {a.set}: {exc}", file=sys.stderr)
        return 2
    ref = reference_profile()
    rms = []
    for seed in range(1, a.seeds + 1):
        rms.append(100 * member(seed, a.jitter, settings, a.full_depth, ref))
        print(f"seed {seed}: RMS {rms[-1]:.2f} % of {1e3 * (ref.max() - ref.min()):.1f} mm",
              flush=True)
    r = np.array(rms)
    print(f"{'full depth' if a.full_depth else 'hybrid'} {a.set}: {r.mean():.2f} +- "
          f"{r.std(ddof=1) / np.sqrt(r.size):.2f} % (standard error; standard deviation "
          f"{r.std(ddof=1):.2f}, range {r.min():.2f}-{r.max():.2f}, {r.size} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
