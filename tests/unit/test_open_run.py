"""Units and descriptions on every dataset of a run file, and cosim.open_run."""

import os
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

import cosim
from cosim.case import load_case
from cosim.config import build_settings
from cosim.run import Runner
from tests.conftest import cosim_cmd, ode_case


def _datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: out.__setitem__(n, dict(o.attrs))
                     if isinstance(o, h5py.Dataset) else None)
    return out


def test_every_dataset_of_a_run_file_has_units_and_a_description(write_case, tmp_path):
    case = write_case(ode_case(t_end=0.3, interval=0.1, scheme="implicit"))
    out = tmp_path / "run.h5"
    Runner(load_case(case), out).run()
    attrs = _datasets(out)
    assert len(attrs) == 25
    for name, a in attrs.items():
        assert "units" in a and "description" in a, name
        if not name.startswith("meta/"):   # the two text datasets have no units
            assert a["units"] not in ("", "unknown") and a["description"], (name, a)
    assert attrs["a/series/time"]["units"] == "s"
    assert attrs["b/snapshots/points"]["units"] == "m"
    assert attrs["coupling/a.link->b.link/x"]["description"].startswith(
        "x delivered to b.link: ")


def test_an_undeclared_output_is_recorded_as_unknown(tmp_path):
    from cosim.io.hdf5 import RunFileWriter

    w = RunFileWriter(tmp_path / "run.h5", "", {"a": 0}, "now",
                      info={"a/series": {"x": ("m", "a length")}})
    w.record(0.0, {"a": {"series": {"x": 1.0, "y": 2.0}}}, {})
    attrs = _datasets(tmp_path / "run.h5")
    assert (attrs["a/series/x"]["units"], attrs["a/series/x"]["description"]) == ("m",
                                                                                  "a length")
    assert (attrs["a/series/y"]["units"], attrs["a/series/y"]["description"]) == ("unknown", "")


# -- every shipped solver declares everything it writes ---------------------------------------
def _mps():
    from solvers.mps import MPSSolver, Settings

    tab = {"dp": 0.025, "tank": {"length": 0.5, "depth": 0.2, "wall_height": 0.1},
           "gauges": [0.1, 0.3], "probes": [[0.25, -0.1]],
           "body": {"polygon": [[-0.05, -0.05], [0.05, -0.05], [0.05, 0.03], [-0.05, 0.03]],
                    "position": [0.25, 0.0], "mass": 5.0}}
    m = MPSSolver(build_settings(Settings, tab), "tank")
    m.initialize(0.0)
    return m


def _mps_matching():
    from solvers.mps import MPSSolver, Settings

    tab = {"dp": 0.025, "tank": {"length": 0.25, "depth": 0.2125, "wall_height": 0.05,
                                 "bottom": "matching"}}
    m = MPSSolver(build_settings(Settings, tab), "upper")
    m.initialize(0.0)
    return m


def _bem():
    from solvers.bem import BEMSolver

    tab = {"length": 1.0, "depth": 0.5, "matching_depth": 0.15, "spacing": 0.05}
    s = BEMSolver(build_settings(BEMSolver.Settings, tab), "lower")
    s.initialize(0.0)
    return s


def _fnbem():
    from solvers.fnbem import FNBEMSolver, Settings

    tab = {"length": 1.0, "depth": 0.5, "mesh": {"free_surface": 20, "bottom": 10, "walls": 5},
           "wavemaker": {"kind": "piston", "amplitude": 0.01},
           "output": {"gauges": [0.2, 0.5], "line_x": [0.25, 0.5], "line_depth": 0.1}}
    s = FNBEMSolver(build_settings(Settings, tab), "tank")
    s.initialize(0.0)
    return s


def _fnbem_matching():
    from solvers.fnbem import FNBEMSolver, Settings

    tab = {"length": 2.0, "depth": 0.5, "bottom": "matching", "matching_depth": 0.15,
           "mesh": {"free_surface": 40, "bottom": 20, "walls": 8}}
    s = FNBEMSolver(build_settings(Settings, tab), "upper")
    s.initialize(0.0)
    return s


def _ode():
    from solvers.ode import ODESettings, ODESolver

    s = ODESolver(build_settings(ODESettings, {"matrix": [[-1.0, 0.0], [0.0, -1.0]],
                                               "x0": [1.0, 2.0], "own": [0]}), "a")
    s.initialize(0.0)
    return s


@pytest.mark.parametrize("make", [_mps, _mps_matching, _bem, _fnbem, _fnbem_matching, _ode])
def test_a_shipped_solver_declares_units_of_everything_it_outputs(make):
    solver = make()
    names = {*solver.snapshot(), *solver.series()} - {"points"}
    for b in solver.boundaries().values():
        names |= {*b.provides, *b.accepts}
    assert len(names) > 1
    info = solver.field_info()
    missing = sorted(names - set(info))
    assert not missing, f"{type(solver).__name__} does not declare {missing}"
    for name in names:
        units, desc = info[name]
        assert units and units != "unknown" and desc, (name, units, desc)


# -- open_run -----------------------------------------------------------------------------------
def test_open_run_gives_labelled_series_snapshots_and_exchanges(write_case, tmp_path):
    case = write_case(ode_case(t_end=0.5, interval=0.1))
    out = tmp_path / "run.h5"
    Runner(load_case(case), out).run()
    run = cosim.open_run(out)
    assert run.status == "finished" and run.case["case"]["t_end"] == 0.5
    assert sorted(run.solvers) == ["a", "b"]
    x = run["b"].series["x"]
    np.testing.assert_allclose(x.time, np.linspace(0.0, 0.5, 6), atol=1e-12)
    assert x.values.shape == (6, 2) and (x.units, x.name) == ("1", "x")
    assert "owns" in x.description
    snaps = run["b"].snapshots
    assert len(snaps) == 6 and snaps.info["points"][0] == "m"
    with h5py.File(out, "r") as f:
        raw = {k: f[k][:] for k in ("b/series/x", "b/snapshots/x", "b/snapshots/points",
                                    "coupling/a.link->b.link/x")}
    np.testing.assert_array_equal(np.asarray(x), raw["b/series/x"])
    np.testing.assert_array_equal(snaps[2]["x"], raw["b/snapshots/x"][4:6])
    np.testing.assert_array_equal(snaps[-1].points, raw["b/snapshots/points"][10:12])
    ex = run.coupling["a.link->b.link"]
    np.testing.assert_array_equal(ex["x"].values, raw["coupling/a.link->b.link/x"])
    assert snaps[2].time == pytest.approx(0.2)
    assert [s.time for s in snaps[1:3]] == [snaps[1].time, snaps[2].time]
    assert ex["points"].values.shape == (6, 1, 2) and ex["points"].units == "m"
    assert run.steps["iterations"].values.shape == (50,)
    assert run.steps["time"].units == "s"


def test_open_run_reads_a_run_that_is_still_going(write_case, tmp_path):
    case = write_case(ode_case(t_end=100.0, dt=0.01, interval=0.01, b_extra="sleep = 0.002"))
    out = tmp_path / "live.h5"
    proc = subprocess.Popen([*cosim_cmd(), "run", str(case), "-o", str(out), "-q"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        seen = []
        while len(seen) < 5 and time.monotonic() < deadline:
            try:
                run = cosim.open_run(out)
            except (FileNotFoundError, OSError, KeyError):
                time.sleep(0.02)
                continue
            if "b" not in run.solvers:
                continue
            b = run["b"]
            n = len(b.series["x"])
            assert run.status == "running"
            assert len(b.series["norm"]) == n and b.series["x"].values.shape == (n, 2)
            assert len(b.snapshots) in (n - 1, n, n + 1)   # each group to its last whole one
            if len(b.snapshots):
                assert b.snapshots[-1]["x"].shape == (2,)
            seen.append(n)
            time.sleep(0.05)
        assert len(seen) == 5 and seen[-1] > seen[0]
    finally:
        os.kill(proc.pid, signal.SIGTERM)
        proc.wait(timeout=60)


def test_open_run_of_a_missing_file_or_another_hdf5_file_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such run file"):
        cosim.open_run(tmp_path / "missing.h5")
    with h5py.File(tmp_path / "other.h5", "w", libver="latest") as f:
        f["x"] = 1.0
    with pytest.raises(ValueError, match="not a cosim run file"):
        cosim.open_run(tmp_path / "other.h5")
