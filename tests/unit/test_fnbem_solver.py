"""fnbem solver: state round trip, instability stops, outputs, the hybrid 'matching' bottom."""

import math

import numpy as np
import pytest

from cosim import Interface, SolverDiverged
from cosim.config import build_settings
from cosim.waves import sloshing_frequency
from solvers.fnbem import FNBEMSolver, Settings


def standing(ka=0.01, nf=20, **extra):
    k = math.pi
    table = {"length": 1.0, "depth": 0.5,
             "mesh": {"free_surface": nf, "bottom": nf // 2, "walls": nf // 4},
             "initial": {"kind": "standing", "mode": 1, "amplitude": ka / k}}
    table.update(extra)
    sv = FNBEMSolver(build_settings(Settings, table), "tank")
    sv.initialize(0.0)
    return sv


def test_save_restore_continues_bit_for_bit():
    sv = standing()
    dt = 0.02
    for _ in range(3):
        sv.advance(dt)
    state = sv.save_state()
    for _ in range(2):
        sv.advance(dt)
    ref = (sv.time, sv.x.copy(), sv.z.copy(), sv.phi.copy(), sv.series()["energy"])
    sv.advance(dt)  # change the state, then go back
    sv.restore_state(state)
    for _ in range(2):
        sv.advance(dt)
    assert sv.time == ref[0]
    assert np.array_equal(sv.x, ref[1]) and np.array_equal(sv.z, ref[2])
    assert np.array_equal(sv.phi, ref[3]) and sv.series()["energy"] == ref[4]
    # a fresh solver continues from the saved state too
    other = FNBEMSolver(sv.settings, "copy")
    other.restore_state(state)
    for _ in range(2):
        other.advance(dt)
    assert np.array_equal(other.z, ref[2])


def test_breaking_stops_with_when_and_where_and_keeps_last_state():
    sv = standing(ka=0.3, max_slope=0.35)
    T = 2 * math.pi / sloshing_frequency(1, 1.0, 0.5)
    with pytest.raises(SolverDiverged) as err:
        for _ in range(200):
            good = (sv.time, sv.z.copy())
            sv.advance(T / 40)
    msg = str(err.value)
    assert "wave breaking" in msg and "x = " in msg and "t = " in msg
    assert err.value.time > good[0]
    # the state (and so the output) stays at the last good step
    assert sv.time == good[0] and np.array_equal(sv.z, good[1])
    assert sv.snapshot()["points"].shape[1] == 2


def test_crowding_stops_when_regridding_is_off():
    sv = standing(ka=0.1, min_spacing=0.995, regrid_ratio=0.0)
    with pytest.raises(SolverDiverged, match="crowding at x = "):
        for _ in range(50):
            sv.advance(0.02)


def test_regridding_evens_out_the_nodes():
    sv = standing(ka=0.1, regrid_interval=1)
    for _ in range(5):
        sv.advance(0.02)
    assert np.allclose(np.diff(sv.x), np.diff(sv.x)[0], rtol=1e-12)


def test_outputs_have_fixed_shapes_and_units():
    sv = standing(output={"gauges": [0.0, 0.5, 1.0], "line_x": [0.25, 0.5], "line_depth": 0.1})
    se = sv.series()
    assert se["eta"].shape == (3,) and se["eta"][0] == pytest.approx(sv.z[0])
    assert se["line_phi"].shape == (2,)
    assert se["volume"] == pytest.approx(0.5, rel=1e-6)
    snap = sv.snapshot()
    n = snap["points"].shape[0]
    assert all(v.shape == (n,) for k, v in snap.items() if k != "points")
    assert sv.max_stable_dt() > 0
    assert sv.boundaries() == {}


def matching_tank(nb=20):
    s = build_settings(Settings, {
        "length": 2.0, "depth": 0.5, "bottom": "matching", "matching_depth": 0.15,
        "mesh": {"free_surface": 40, "bottom": nb, "walls": 8}})
    sv = FNBEMSolver(s, "upper")
    sv.initialize(0.0)
    return sv


def test_matching_bottom_interface():
    sv = matching_tank()
    b = sv.boundaries()["matching"]
    assert b.provides == ("phi", "u_x", "u_z") and b.accepts == ("u_z",)
    itf = sv.get_interface("matching")
    assert itf.size == 21 and np.allclose(itf.points[:, 1], -0.15)
    assert np.allclose(itf.normals, [0.0, -1.0])
    with pytest.raises(ValueError, match="expects u_z at its 21 nodes"):
        sv.set_interface("matching", Interface(np.zeros((3, 2)), np.zeros((3, 2)),
                                               {"u_z": np.zeros(3)}))
    # a uniform upward velocity through the matching line fills the region at u_z * L
    uz = 1e-3
    sv.set_interface("matching", itf.replace(fields={"u_z": np.full(21, uz)}))
    v0 = sv.series()["volume"]
    dt = 0.01
    for _ in range(5):
        sv.advance(dt)
    assert sv.series()["volume"] - v0 == pytest.approx(uz * 2.0 * 5 * dt, rel=1e-3)
    out = sv.get_interface("matching")
    assert np.allclose(out["u_z"], uz)
    # the inflow lifts the water: phi decreases at the bottom as the surface rises
    # (linear: phi_t = -g eta), the same everywhere to within 2 %
    assert np.all(out["phi"] < 0)
    assert np.ptp(out["phi"]) < 0.02 * abs(out["phi"].mean())


def test_max_stable_dt_is_the_rk4_limit_of_the_shortest_wave():
    """With courant = 1 the bound is RK4's |omega dt| < 2.8 for the shortest wave the mesh
    carries: 0.9 of it runs 10 s, 1.3 of it blows up within a second and stops with a message
    (measured: node crossing at t = 0.62 s)."""
    for factor, stable in ((0.9, True), (1.3, False)):
        sv = standing(nf=40, courant=1.0)
        dt = factor * sv.max_stable_dt()
        if stable:
            for _ in range(int(10 / dt)):
                sv.advance(dt)
            assert np.max(np.abs(sv.z)) < 0.01
        else:
            with pytest.raises(SolverDiverged, match="t = "):
                for _ in range(int(10 / dt)):
                    sv.advance(dt)
            assert sv.time < 5.0


def test_non_finite_state_stops_with_a_message():
    sv = standing()
    state = sv.save_state()
    state["phi"][7] = np.nan
    sv.restore_state(state)
    with pytest.raises(SolverDiverged, match="non-finite"):
        sv.advance(0.01)


def test_smoothing_leaves_a_resolved_wave_alone():
    """Five-point smoothing every 5 steps on a resolved standing wave (40 elements per half
    wavelength) over one period: surface within 1e-3 a of the unsmoothed run (measured
    2.6e-4 a), energy within 2e-4 (measured 6e-5). (That it removes the sawtooth mode is
    the unit test of lhc_smooth.)"""
    plain = standing(nf=40)
    smooth = standing(nf=40, smoothing_interval=5)
    e0 = plain.series()["energy"]
    for _ in range(40):
        plain.advance(1.18 / 40)
        smooth.advance(1.18 / 40)
    a = 0.01 / math.pi
    assert np.max(np.abs(smooth.z - plain.z)) < 1e-3 * a
    assert abs(smooth.series()["energy"] / e0 - 1) < 2e-4


@pytest.mark.parametrize("in_time, share", [("hold", 1.0), ("linear", 0.5)])
def test_matching_velocity_in_time(in_time, share):
    """u_z set before a step from rest: 'hold' applies it over the whole step (inflow u L dt),
    'linear' ramps to it from the value at the step's start, 0 (inflow u L dt / 2); the
    state and the interface afterwards carry the set value."""
    s = build_settings(Settings, {
        "length": 2.0, "depth": 0.5, "bottom": "matching", "matching_in_time": in_time,
        "mesh": {"free_surface": 40, "bottom": 20, "walls": 8}})
    sv = FNBEMSolver(s, "upper")
    sv.initialize(0.0)
    itf = sv.get_interface("matching")
    uz, dt = 1e-3, 0.01
    sv.set_interface("matching", itf.replace(fields={"u_z": np.full(21, uz)}))
    v0 = sv.series()["volume"]
    state = sv.save_state()
    sv.advance(dt)
    assert sv.series()["volume"] - v0 == pytest.approx(share * uz * 2.0 * dt, rel=1e-3)
    assert np.allclose(sv.get_interface("matching")["u_z"], uz)
    after = sv.z.copy()
    sv.restore_state(state)
    sv.advance(dt)
    assert np.array_equal(sv.z, after)


def test_courant_control_substeps_a_long_step():
    """time_step = 'courant': an advance 3.5 times the stable step is taken as 4 RK4 steps
    (and stays stable, where a single fixed step of that size blows up: see
    test_max_stable_dt_is_the_rk4_limit_of_the_shortest_wave), and lands exactly on t."""
    sv = standing(nf=40, time_step="courant")
    dt = 3.5 * sv.max_stable_dt()
    for _ in range(10):
        sv.advance(dt)
    assert sv.steps == 40
    assert sv.time == pytest.approx(10 * dt, rel=1e-14)
    ref = standing(nf=40)
    for _ in range(40):
        ref.advance(dt / 4)
    assert np.max(np.abs(sv.z - ref.z)) < 1e-3 * np.max(np.abs(ref.z))


def test_line_values_on_the_matching_line_come_from_its_nodes():
    """With bottom = 'matching' the sampling line z = -d is the boundary itself: phi, u_x,
    u_z there are interpolated from the matching nodes (the interior representation is not
    valid on the boundary) and agree with get_interface."""
    s = build_settings(Settings, {
        "length": 1.0, "depth": 0.5, "bottom": "matching", "matching_depth": 0.15,
        "mesh": {"free_surface": 40, "bottom": 40, "walls": 8},
        "initial": {"kind": "standing", "mode": 1, "amplitude": 0.003},
        "output": {"line_x": [0.25, 0.5], "line_depth": 0.15}})
    sv = FNBEMSolver(s)
    sv.initialize(0.0)
    itf = sv.get_interface("matching")
    uz = 1e-3 * np.cos(np.pi * itf.points[:, 0])
    sv.set_interface("matching", itf.replace(fields={"u_z": uz}))
    sv.advance(0.02)
    out = sv.get_interface("matching")
    se = sv.series()
    xb = out.points[:, 0]
    for key, f in (("line_phi", "phi"), ("line_u_x", "u_x"), ("line_u_z", "u_z")):
        assert np.allclose(se[key], np.interp([0.25, 0.5], xb, out[f]))
    assert np.allclose(out["u_z"], 1e-3 * np.cos(np.pi * xb))


def test_surface_below_the_plunger_edge_stops():
    s = build_settings(Settings, {
        "length": 2.0, "depth": 0.5, "max_slope": 50.0,
        "mesh": {"free_surface": 40, "bottom": 20, "walls": 8, "body": 4},
        "wavemaker": {"kind": "plunger", "amplitude": 0.01, "draft": 0.05, "width": 0.2}})
    sv = FNBEMSolver(s)
    sv.initialize(0.0)
    state = sv.save_state()
    state["z"][:3] = [-0.06, -0.03, -0.01]  # below the box bottom at z = -0.05
    sv.restore_state(state)
    with pytest.raises(SolverDiverged, match="lower edge z = -0.05"):
        sv.advance(0.001)


def test_a_sampling_line_on_a_wall_bottom_is_refused_with_its_key():
    """A line at the bottom's depth lies on the boundary, where the interior representation is
    singular (it ended a run with ZeroDivisionError): refused before the run."""
    from cosim import SettingsError

    base = {"length": 2.0, "depth": 0.15, "output": {"line_x": [0.5, 1.0]}}
    with pytest.raises(SettingsError, match="line_depth") as err:
        build_settings(Settings, {**base, "output": {"line_x": [0.5], "line_depth": 0.15}})
    assert "above the region's bottom" in str(err.value)
    s = build_settings(Settings, {**base, "output": {"line_x": [0.5], "line_depth": 0.1}})
    assert s.output.line_depth == 0.1
