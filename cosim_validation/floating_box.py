"""Shared helpers of the floating-box validations: read a case file's MPS table, run the
solver directly from Python and collect the body's series.

The runs step the MPS solver here rather than through :class:`cosim.run.Runner`: they read
the free-surface level at chosen columns after every output interval (``level_x``), which
the run file does not record."""

from __future__ import annotations

import copy
import time
import tomllib

import numpy as np

from cosim.config import build_settings
from cosim_validation import CASES
from solvers.mps import MPSSolver, Settings

HERE = CASES / "floating_box"

RHO, G = 1000.0, 9.81


def table(case: str = "case_tank.toml", solver: str = "tank", **over) -> dict:
    """The ``[solvers.<solver>]`` table of a case file (minus type/rank), with nested
    overrides: ``table(dp=0.01, body={"angle": 0.1})`` merges into the sub-tables."""
    with open(HERE / case, "rb") as f:
        tab = tomllib.load(f)["solvers"][solver]
    tab = {k: v for k, v in tab.items() if k not in ("type", "rank")}
    tab = copy.deepcopy(tab)
    for k, v in over.items():
        if isinstance(v, dict):
            tab.setdefault(k, {}).update(v)
        else:
            tab[k] = v
    return tab


def box_dims(tab: dict) -> tuple[float, float, float]:
    """Beam, draft below the body-frame origin and freeboard of a rectangular body polygon."""
    v = np.array(tab["body"]["polygon"], dtype=float)
    return float(np.ptp(v[:, 0])), float(-v[:, 1].min()), float(v[:, 1].max())


def run(tab: dict, t_end: float, every: float = 0.02, verbose: bool = False,
        snapshots: tuple[float, ...] = (), level_x: np.ndarray | None = None) -> dict:
    """Run the MPS solver with a body; return arrays of the series at every ``every`` s (plus
    ``t``, ``wall`` seconds, ``steps``, and ``snap_<t>`` snapshots at the requested times).
    With ``level_x``, also ``level``: the mean free-surface elevation over those x (m, from
    the solver's ``surface_elevation``: the top fluid particle of each column + dp/2)."""
    m = MPSSolver(build_settings(Settings, tab))
    m.initialize(0.0)
    rows = {"t": [0.0]}

    def level() -> float:
        return float(np.mean([m.surface_elevation(x) for x in level_x]))

    for k, v in m.series().items():
        rows[k] = [v]
    if level_x is not None:
        rows["level"] = [level()]
    out: dict = {}
    t0 = time.perf_counter()
    n_out = int(round(t_end / every))
    for i in range(n_out):
        m.advance(every)
        s = m.series()
        rows["t"].append(m.time)
        for k, v in s.items():
            rows.setdefault(k, []).append(v)
        if level_x is not None:
            rows["level"].append(level())
        if any(abs(m.time - ts) < 0.5 * every for ts in snapshots):
            out[f"snap_{m.time:.2f}"] = m.snapshot()
        if verbose and (i + 1) % max(1, int(round(0.5 / every))) == 0:
            print(f"  t = {m.time:5.2f} s  keel {s['body_keel']:+.4f} m  roll "
                  f"{np.degrees(s['body_roll']):+7.3f} deg  sway {s['body_sway']:+.4f} m  "
                  f"inside {int(s['body_fluid_inside'])}  ({time.perf_counter() - t0:.0f} s)",
                  flush=True)
    out.update({k: np.array(v) for k, v in rows.items()})
    out["wall"] = time.perf_counter() - t0
    out["steps"] = m.step_count
    out["n_particles"] = int(np.count_nonzero(m.kind != 3))
    out["mass"] = m.body.mass
    out["inertia"] = m.body.inertia
    out["solver"] = m
    return out
