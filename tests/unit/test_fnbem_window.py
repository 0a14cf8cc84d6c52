"""fnbem with a window cut out of the fluid: settings checks, the boundary's layout, the
Dirichlet-Dirichlet corners (exact for a linear potential), the 'window' interface, end nodes
held on the window's sides, state round trip."""

import math
import re

import numpy as np
import pytest

from cosim import Interface, SettingsError
from cosim.config import build_settings
from solvers.fnbem import FNBEMSolver, Settings
from solvers.fnbem._bem import influence_matrices
from solvers.fnbem._kernels import mixed_system
from solvers.fnbem.bvp import LinearSolver, dirichlet_corners, solve, system
from solvers.fnbem.geometry import Tank
from tests.conftest import run_cosim

WINDOW = {"x0": 0.75, "x1": 1.25, "depth": 0.2, "sides": 6, "bottom": 8}


def tank(window=WINDOW, **extra):
    tab = {"length": 2.0, "depth": 0.5, "mesh": {"free_surface": 30, "bottom": 15, "walls": 6},
           "window": dict(window)}
    tab.update(extra)
    return build_settings(Settings, tab)


@pytest.mark.parametrize("change, key, words", [
    ({"x1": 0.7}, "window.x0", "0 < x0 < x1 < length"),
    ({"x1": 2.0}, "window.x0", "0 < x0 < x1 < length"),
    ({"x0": 0.0}, "window.x0", "0 < x0 < x1 < length"),
    ({"depth": 0.5}, "window.depth", "must lie in (0, depth"),
    ({"x0": 0.0, "x1": 0.0, "depth": 0.0, "sides": 3}, None, None),  # off: nothing checked
])
def test_window_settings_are_checked(change, key, words):
    w = {**WINDOW, **change}
    if key is None:
        assert not tank(w).window.on
        return
    with pytest.raises(SettingsError, match=re.escape(words)) as e:
        tank(w)
    assert e.value.key == key


def test_window_must_clear_the_wavemaker_the_beach_and_the_gauges():
    with pytest.raises(SettingsError, match="wavemaker, which reaches x = 0.8") as e:
        tank(wavemaker={"kind": "piston", "amplitude": 0.8})
    assert e.value.key == "window.x0"
    with pytest.raises(SettingsError, match="wavemaker, which reaches x = 0.8") as e:
        tank(wavemaker={"kind": "plunger", "width": 0.8, "draft": 0.05})
    with pytest.raises(SettingsError, match="before the beach") as e:
        tank(beach={"x_start": 1.2, "x_end": 2.0})
    assert e.value.key == "window.x1"
    with pytest.raises(SettingsError, match="inside the window") as e:
        tank(output={"gauges": [0.5, 1.0]})
    assert e.value.key == "output.gauges[1]"
    with pytest.raises(SettingsError, match="bottom = 'wall'") as e:
        tank(bottom="matching", matching_depth=0.3)
    assert e.value.key == "window"
    tank(wavemaker={"kind": "piston", "amplitude": 0.05}, beach={"x_start": 1.5, "x_end": 2.0},
         output={"gauges": [0.5, 1.5]})


def test_cli_reports_a_bad_window_in_one_line(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text("""
[case]
name = "w"
t_end = 0.1
dt = 0.05

[solvers.tank]
type = "fnbem"
length = 2.0
depth = 0.5

[solvers.tank.window]
x0 = 1.25
x1 = 0.75
depth = 0.2
""", encoding="utf-8")
    r = run_cosim("check", str(case))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert "key 'solvers.tank.window.x0'" in r.stderr and str(case) in r.stderr
    assert len(r.stderr.strip().splitlines()) <= 2


def rest_boundary(settings, amplitude=0.01):
    tk = Tank(settings)
    x = tk.rest_surface_x(0.0)
    z = amplitude * np.cos(math.pi * x / 2.0)
    return tk, x, z, tk.boundary(0.0, x, z)


def test_window_boundary_layout():
    tk, x, z, b = rest_boundary(tank())
    names = [s.name for s in b.segments]
    assert names == ["bottom", "right_wall", "free_surface_right", "window_right",
                     "window_bottom", "window_left", "free_surface_left", "left_wall"]
    # 30 free-surface elements shared 15 / 15 by length (0.75 m each side)
    assert tk.n_left == 16 and x.size == 32
    assert x[15] == 0.75 and x[16] == 1.25
    wr, wb, wl = (b.segment(n) for n in ("window_right", "window_bottom", "window_left"))
    assert np.allclose(b.nodes[wr.start], (1.25, z[16])) and np.allclose(wr.normal, (-1, 0))
    assert np.allclose(b.nodes[wb.start], (1.25, -0.2)) and np.allclose(wb.normal, (0, 1))
    assert np.allclose(b.nodes[wl.stop - 1], (0.75, z[15])) and np.allclose(wl.normal, (1, 0))
    assert b.dirichlet[b.window_nodes].all() and not b.free[b.window_nodes].any()
    assert np.array_equal(b.nodes[b.fs_nodes, 0], x)
    # the fluid is the tank minus the window's column below the (linear) surface chord
    from solvers.fnbem.monitors import volume

    under = np.trapezoid(z[:16], x[:16]) + np.trapezoid(z[16:], x[16:])
    assert volume(b) == pytest.approx(2.0 * 0.5 - 0.5 * 0.2 + under, abs=1e-14)


def linear_field(nodes):
    U, W, c = 0.3, -0.7, 0.1
    return c + U * nodes[:, 0] + W * nodes[:, 1], U, W


def test_dirichlet_corners_are_exact_for_a_linear_potential():
    """phi = c + U x + W z is reproduced exactly by linear elements on a polygon whose sides
    are straight (flat free surface), so every flux, the four window corners' double nodes
    included, is exact to rounding. Without the corner rows the two collocation rows of each
    Dirichlet-Dirichlet pair coincide and the matrix is singular."""
    _, _, _, b = rest_boundary(tank(), amplitude=0.0)
    phi_ex, U, W = linear_field(b.nodes)
    qn = np.zeros(len(b.nodes))
    for seg in b.segments:
        i = seg.index
        qn[i] = U * seg.normal[0] + W * seg.normal[1]
    phi, q, G, H = solve(b, phi_ex, qn, LinearSolver("direct"))
    for name in ("window_right", "window_bottom", "window_left", "free_surface_left",
                 "free_surface_right", "left_wall", "bottom"):
        i = b.segment(name).index
        assert np.allclose(q[i], qn[i], rtol=0, atol=1e-11), name
    A_no_corners, _ = mixed_system(G, H, b.dirichlet, phi_ex, qn, b.pairs)
    assert np.linalg.cond(A_no_corners) > 1e13
    # numpy twin = kernel + corner rows
    A1, r1 = mixed_system(G, H, b.dirichlet, phi_ex, qn, b.pairs)
    dirichlet_corners(b, A1, r1, phi_ex)
    A2, r2 = system(b, *influence_matrices(b.nodes, b.elements), phi_ex, qn)
    assert np.array_equal(A1, A2) and np.allclose(r1, r2, rtol=1e-13, atol=1e-13)


def started(mode=1, **extra):
    sv = FNBEMSolver(tank(initial={"kind": "standing", "amplitude": 0.005, "mode": mode},
                          **extra))
    sv.initialize(0.0)
    return sv


def exact_window_phi(sv, t, mode=1):
    """The linear standing wave's potential (a mode of the tank, amplitude 0.005 m) at the
    window's nodes at time t."""
    from cosim.waves import sloshing_frequency

    k, h, a = mode * math.pi / 2.0, 0.5, 0.005
    w = sloshing_frequency(mode, 2.0, h)
    itf = sv.get_interface("window")
    x, z = itf.points.T
    phi = -a * 9.81 / w * np.cosh(k * (z + h)) / math.cosh(k * h) * np.cos(k * x) * math.sin(w * t)
    return itf.replace(fields={"phi": phi})


def test_window_interface_fields_and_sizes():
    sv = started()
    b = sv.boundaries()["window"]
    assert b.accepts == ("phi",) and set(b.provides) == {"phi", "u_n", "u_t", "u_x", "u_z"}
    itf = sv.get_interface("window")
    assert itf.size == 2 * 7 + 9
    assert np.allclose(itf.normals[:7], (-1, 0)) and np.allclose(itf.normals[7:16], (0, 1))
    assert np.allclose(itf.normals[16:], (1, 0))
    with pytest.raises(ValueError, match="expects phi at its 23 nodes"):
        sv.set_interface("window", Interface(itf.points[:5], itf.normals[:5],
                                             {"phi": np.zeros(5)}))
    # the set phi comes back; the velocity's components agree with u_n and u_t
    given = linear_field(itf.points)[0]
    sv.set_interface("window", itf.replace(fields={"phi": given}))
    got = sv.get_interface("window")
    assert np.array_equal(got["phi"], given)
    n = got.normals
    assert np.allclose(got["u_n"], got["u_x"] * n[:, 0] + got["u_z"] * n[:, 1], atol=1e-13)
    assert np.allclose(got["u_t"], -got["u_x"] * n[:, 1] + got["u_z"] * n[:, 0], atol=1e-13)
    assert np.max(np.abs(got["u_n"])) > 0.1
    # the free-surface end nodes take the window's phi at the sides' top nodes
    k = sv.tank.n_left
    st = sv._current()
    assert st.phi[st.bnd.fs_nodes[k]] == got["phi"][0]
    assert st.phi[st.bnd.fs_nodes[k - 1]] == got["phi"][-1]


@pytest.mark.parametrize("in_time", ["hold", "linear"])
def test_window_phi_in_time(in_time):
    """'hold' keeps the phi set over the advance; 'linear' goes from the phi in effect at the
    start to the phi set, which is in effect once the advance is done."""
    sv = started(window={**WINDOW, "in_time": in_time})
    itf = sv.get_interface("window")
    one = itf.replace(fields={"phi": np.full(itf.size, 1e-4)})
    sv.set_interface("window", one)
    bnd = sv._current().bnd
    sv._step, sv._in_advance = (0.0, 0.1), True
    mid = sv._window_on(bnd, 0.05)
    sv._in_advance = False
    assert np.allclose(mid, 1e-4 if in_time == "hold" else 0.5e-4, rtol=1e-14)
    sv.advance(0.02)
    assert np.array_equal(sv.get_interface("window")["phi"][1:-1], one["phi"][1:-1])


def test_end_nodes_stay_on_the_window_sides_and_the_volume_balance_closes():
    """Mode 2, whose crest lies in the window, so that water flows out of the window and the
    fluid's volume grows: with the window's phi set each step the end nodes keep x = x0 and
    x1 exactly while their z moves, and volume_change + window_outflow stays a small
    fraction of volume_change: the discrete flux error, closed boundary integral of q, of
    linear elements (measured 2.9e-3 at 30 surface elements, second order under refinement:
    tests/verification/test_fnbem_window.py)."""
    sv = started(mode=2)
    z0 = sv.z.copy()
    for _ in range(10):
        sv.set_interface("window", exact_window_phi(sv, sv.time + 0.02, mode=2))
        sv.advance(0.02)
    k = sv.tank.n_left
    assert sv.x[k - 1] == 0.75 and sv.x[k] == 1.25
    assert abs(sv.z[k - 1] - z0[k - 1]) > 1e-5 and abs(sv.z[k] - z0[k]) > 1e-5
    se = sv.series()
    assert abs(se["volume_change"]) > 1e-4
    assert abs(se["volume_balance"]) < 5e-3 * abs(se["volume_change"])
    assert se["window_outflow"] == pytest.approx(-se["volume_change"], rel=5e-3)


def test_window_state_round_trip_is_bit_for_bit():
    sv = started(window={**WINDOW, "in_time": "linear"})
    for _ in range(3):
        sv.set_interface("window", exact_window_phi(sv, sv.time + 0.02))
        sv.advance(0.02)
    state = sv.save_state()
    twin = FNBEMSolver(sv.settings)
    twin.initialize(0.0)
    twin.restore_state(state)
    for s in (sv, twin):
        for _ in range(2):
            s.set_interface("window", exact_window_phi(s, s.time + 0.02))
            s.advance(0.02)
    assert np.array_equal(sv.z, twin.z) and np.array_equal(sv.phi, twin.phi)
    assert sv.series()["window_outflow"] == twin.series()["window_outflow"]


def test_regrid_and_smoothing_keep_each_piece_apart():
    sv = started(regrid_interval=1, smoothing_interval=1)
    for _ in range(3):
        sv.set_interface("window", exact_window_phi(sv, sv.time + 0.02))
        sv.advance(0.02)
    k = sv.tank.n_left
    assert np.allclose(np.diff(sv.x[:k]), 0.05, rtol=1e-12)
    assert np.allclose(np.diff(sv.x[k:]), 0.05, rtol=1e-12)
    assert sv.x[k - 1] == 0.75 and sv.x[k] == 1.25


def test_window_phi_follows_the_points_it_was_given_at():
    """A side's nodes move with the free surface's end node: phi given at some heights is
    taken onto the nodes' heights (linear in z, extrapolated above the highest point), so a
    phi linear in z reaches the nodes exactly wherever they are."""
    from solvers.fnbem.solver import along_side

    zg = np.array([-0.2, -0.1, 0.0])
    assert np.allclose(along_side(zg, 3.0 + 2.0 * zg, np.array([-0.15, 0.01, -0.2])),
                       3.0 + 2.0 * np.array([-0.15, 0.01, -0.2]), rtol=0, atol=1e-15)
    sv = started(mode=2)
    itf = sv.get_interface("window")
    lifted = itf.points.copy()
    n = sv.settings.window.sides + 1
    lifted[:n, 1] = np.linspace(lifted[0, 1] + 0.004, -0.2, n)  # the right side, 4 mm higher
    sv.set_interface("window", itf.replace(points=lifted,
                                           fields={"phi": 1e-3 * (1.0 + lifted[:, 1])}))
    got = sv.get_interface("window")
    assert not np.allclose(got.points[1:n - 1, 1], lifted[1:n - 1, 1])
    assert np.allclose(got["phi"], 1e-3 * (1.0 + got.points[:, 1]), rtol=0, atol=1e-17)


def test_smoothing_leaves_the_ends_of_each_piece_alone():
    """Five-point smoothing on each piece: the two nodes at the window's side of each piece
    keep their values (smoothing across the window would mix the two pieces)."""
    sv = started(smoothing_interval=1)
    k = sv.tank.n_left
    saw = (-1.0) ** np.arange(sv.x.size)
    from solvers.fnbem.solver import lhc_smooth

    out = sv._piecewise(lhc_smooth, saw)
    assert np.array_equal(out[k - 2:k + 2], saw[k - 2:k + 2])
    assert np.abs(out[2:k - 2]).max() < 0.5 and np.abs(out[k + 2:-2]).max() < 0.5
