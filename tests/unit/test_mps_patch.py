"""MPS particle patch (tank.sides = "matching"): lattice, settings checks, motion of the
matching particles, and the matching interface along the polyline."""

import numpy as np
import pytest

from cosim import Interface, SettingsError
from cosim.config import build_settings
from solvers.mps import DUMMY, FLUID, WALL, MPSSolver
from solvers.mps.geometry import GROUP_MATCHING, tank, tank_counts

DP = 0.02


def patch(**tank_keys) -> MPSSolver:
    keys = {"length": 0.2, "depth": 0.09, "bottom": "matching", "sides": "matching",
            "wall_height": 0.04, **tank_keys}
    s = build_settings(MPSSolver.Settings, {"dp": DP, "tank": keys})
    m = MPSSolver(s)
    m.initialize(0.0)
    return m


def test_lattice_polyline_runs_down_the_right_side_along_the_bottom_and_up_the_left():
    lat = tank(DP, 0.2, -0.09, 0.04, (0.0, 0.2), 0.0, bottom="matching", sides="matching")
    assert tank_counts(DP, 0.2, -0.09, 0.04, (0.0, 0.2), 0.0, bottom="matching",
                       sides="matching") == (lat.n_fluid, lat.pos.shape[0])
    wall = np.flatnonzero(lat.kind == WALL)
    pts = lat.pos[wall[np.argsort(lat.column[wall])]]
    assert np.array_equal(np.sort(lat.column[wall]), np.arange(wall.size))   # each once
    top = -0.09 + 7 * DP   # the columns reach the tank's top, 0.04 m above the water
    n_side, n_bottom = 8, 9   # -0.09 .. 0.05 m in steps of dp; x = dp .. 0.18 m
    right, bottom, left = np.split(pts, [n_side, n_side + n_bottom])
    np.testing.assert_allclose(right, np.column_stack([np.full(8, 0.2),
                                                       top - DP * np.arange(8)]), atol=1e-12)
    np.testing.assert_allclose(bottom, np.column_stack([0.2 - DP * np.arange(1, 10),
                                                        np.full(9, -0.09)]), atol=1e-12)
    np.testing.assert_allclose(left, right[::-1] * [0.0, 1.0], atol=1e-12)
    fl = lat.pos[lat.kind == FLUID]
    # fluid columns x = dp .. length - dp, rows from one spacing above the row to -dp/2
    assert np.isclose(fl[:, 0].min(), DP) and np.isclose(fl[:, 0].max(), 0.2 - DP)
    assert np.isclose(fl[:, 1].min(), -0.09 + DP) and np.isclose(fl[:, 1].max(), -DP / 2)
    # three dummy layers outside every matching particle, each moving with the nearest one
    solid = lat.kind != FLUID
    assert np.all(lat.group[solid] == GROUP_MATCHING)
    dummy = lat.pos[lat.kind == DUMMY]
    assert np.isclose(dummy[:, 0].min(), -3 * DP) and np.isclose(dummy[:, 1].min(), -0.09 - 3 * DP)
    near = np.argmin(np.hypot(*(dummy[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)), 1)
    assert np.array_equal(near, lat.column[lat.kind == DUMMY])


def test_the_row_alone_keeps_its_lattice():
    """sides = 'wall' (the default) builds the lattice of the row as before: x at the cell
    centres, end walls in their own groups."""
    lat = tank(DP, 0.2, -0.09, 0.04, (0.0, 0.2), 0.0, bottom="matching")
    row = lat.kind == WALL
    assert np.isclose(lat.pos[lat.kind == FLUID, 0].min(), DP / 2)
    assert set(np.unique(lat.group[row]).tolist()) == {GROUP_MATCHING, 3, 4}


@pytest.mark.parametrize("keys, key", [
    ({"tank": {"sides": "matching", "depth": 0.5}}, "tank.sides"),
    ({"tank": {"sides": "matching", "bottom": "matching", "water_x0": 0.1}}, "tank.water_x0"),
    ({"tank": {"sides": "matching", "bottom": "matching"},
      "wavemaker": {"kind": "plunger"}}, "wavemaker.kind"),
    ({"tank": {"sides": "matching", "bottom": "matching"}, "sway": {"amplitude": 0.01}},
     "sway.amplitude"),
])
def test_patch_settings_errors_name_the_key(keys, key):
    keys = {"dp": DP, **keys}
    keys["tank"] = {"length": 1.0, "depth": 0.49, **keys["tank"]}
    with pytest.raises(SettingsError) as e:
        build_settings(MPSSolver.Settings, keys)
    assert e.value.key == key


def test_matching_particles_move_with_the_velocity_given_at_rest_and_dummies_follow():
    m = patch()
    itf = m.get_interface("matching")
    n = itf.size
    x, z = itf.points.T
    ux, uz = 0.01 * np.cos(5 * z), 0.02 * np.sin(7 * x)
    pos0 = m.pos.copy()
    for _ in range(3):
        m.set_interface("matching", Interface(itf.points, itf.normals,
                                              {"u_x": ux, "u_z": uz}))
        m.advance(0.004)
    col = m.column
    mem = np.flatnonzero(m.group == GROUP_MATCHING)
    shift = 0.012 * np.column_stack([ux, uz])[col[mem]]
    np.testing.assert_allclose(m.pos[mem], pos0[mem] + shift, rtol=0, atol=1e-13)
    np.testing.assert_allclose(m.vel[mem], np.column_stack([ux, uz])[col[mem]], atol=1e-15)
    assert n == m.match_idx.size
    with pytest.raises(ValueError, match="u_x"):
        m.set_interface("matching", Interface(itf.points, itf.normals, {"u_z": uz}))


def test_interface_normals_and_no_head_above_the_still_water():
    m = patch()
    itf = m.get_interface("matching")
    x, z = itf.points.T
    right, left = x > 0.2 - 1e-9, x < 1e-9
    np.testing.assert_array_equal(itf.normals[right], np.tile([1.0, 0.0], (right.sum(), 1)))
    np.testing.assert_array_equal(itf.normals[left], np.tile([-1.0, 0.0], (left.sum(), 1)))
    bottom = ~right & ~left
    np.testing.assert_array_equal(itf.normals[bottom], np.tile([0.0, -1.0], (bottom.sum(), 1)))
    dry = z > 0.0
    assert dry.sum() == 6   # z = dp/2, 3 dp/2, 5 dp/2 on each side (up to the top)
    assert np.all(np.isnan(itf["p"][dry])) and np.all(np.isfinite(itf["p"][~dry]))
    # still water: the hydrostatic head q = P/rho + g z = 0 at the start, then rho g dp/2
    # short as every MPS pressure (the zero-pressure top row)
    np.testing.assert_allclose(itf["p"][~dry] / 1000.0 + 9.81 * z[~dry], 0.0, atol=1e-12)
    zero = np.zeros(itf.size)
    m.set_interface("matching", Interface(itf.points, itf.normals, {"u_x": zero, "u_z": zero}))
    m.advance(0.1)
    itf = m.get_interface("matching")
    q = itf["p"][~dry] / 1000.0 + 9.81 * z[~dry]
    np.testing.assert_allclose(q, -9.81 * DP / 2, atol=0.3 * 9.81 * DP)


def test_head_with_the_sides_acceleration_from_the_verlet_list_equals_the_tree_search():
    """The compiled head (fast path) and the numpy fluid_head (k-d tree) agree in a patch,
    with a head gradient -a in both directions (the sides accelerate horizontally)."""
    m = patch()
    itf = m.get_interface("matching")
    x, z = itf.points.T
    m.set_interface("matching", Interface(itf.points, itf.normals, {
        "u_x": 0.03 * np.cos(9 * z), "u_z": 0.02 * np.sin(9 * x)}))
    m.advance(0.01)
    m.match_ax = 0.4 * np.cos(np.linspace(0.0, 5.0, itf.size))
    m.match_az = 0.3 * np.sin(np.linspace(0.0, 4.0, itf.size))
    q_fast, ke_fast = m._matching_head()
    m._nl, nl = None, m._nl
    q_tree, ke_tree = m._matching_head()
    m._nl = nl
    np.testing.assert_allclose(q_fast, q_tree, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ke_fast, ke_tree, rtol=0, atol=1e-14)
    m.match_ax[:] = 0.0
    q_no_x, _ = m._matching_head()
    assert np.abs(q_no_x - q_fast).max() > 1e-4   # the horizontal slope counts


def test_patch_restarts_bit_for_bit():
    m = patch()
    itf = m.get_interface("matching")
    x, z = itf.points.T
    drive = Interface(itf.points, itf.normals, {"u_x": 0.02 * np.cos(6 * z),
                                                "u_z": 0.01 * np.sin(6 * x)})
    m.set_interface("matching", drive)
    m.advance(0.008)
    st = m.save_state()
    m.advance(0.008)
    a = (m.pos.copy(), m.get_interface("matching")["p"])
    m.restore_state(st)
    m.set_interface("matching", drive)
    m.advance(0.008)
    np.testing.assert_array_equal(m.pos, a[0])
    np.testing.assert_array_equal(m.get_interface("matching")["p"], a[1])


def test_patch_starts_with_the_standing_wave_of_the_tank_it_is_cut_from():
    from cosim_validation.mps_patch import Wave

    s = build_settings(MPSSolver.Settings, {
        "dp": DP, "tank": {"length": 0.2, "depth": 0.09, "bottom": "matching",
                           "sides": "matching", "wall_height": 0.04},
        "initial": {"kind": "standing_flat", "amplitude": 0.01, "tank_length": 1.0,
                    "tank_depth": 0.5, "x_offset": 0.3}})
    m = MPSSolver(s)
    m.initialize(0.0)
    wave = Wave(1.0, 0.5, 0.01)
    fl = m.kind == FLUID
    ux, uz = wave.velocity(m.pos[fl, 0] + 0.3, m.pos[fl, 1], 0.0)
    np.testing.assert_allclose(m.vel[fl], np.column_stack([ux, uz]), atol=1e-15)
    # the matching particles' drive as if it had been on before the start (no impulse)
    r = m.pos[m.match_idx]
    ux, uz = wave.velocity(r[:, 0] + 0.3, r[:, 1], 0.0)
    for a, b in ((m.match_ux, ux), (m.match_ux_prev, ux), (m.match_uz_last, uz)):
        np.testing.assert_allclose(a, b, atol=1e-15)


@pytest.mark.parametrize("initial, key", [
    ({"kind": "standing_flat", "tank_length": 1.0, "x_offset": 0.9}, "initial.x_offset"),
    ({"kind": "standing_flat", "tank_depth": 0.05}, "initial.tank_depth"),
    ({"kind": "still", "tank_length": 1.0}, "initial.tank_length"),
])
def test_patch_wave_placement_errors_name_the_key(initial, key):
    with pytest.raises(SettingsError) as e:
        build_settings(MPSSolver.Settings, {
            "dp": DP, "tank": {"length": 0.2, "depth": 0.09, "bottom": "matching",
                               "sides": "matching"}, "initial": initial})
    assert e.value.key == key
